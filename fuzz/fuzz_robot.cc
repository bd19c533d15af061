// libFuzzer harness: the robot loader. The input is a robot YAML, then
// "\n--8<--\n", then the URDF it names (urdf: robot.urdf).

#include "fuzz/fuzz_common.h"
#include "robot/errors.h"
#include "robot/loader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  const auto [yaml, urdf] = vigil::fuzz::Split(data, size);
  const auto file = vigil::fuzz::WriteFile("robot.yaml", yaml);
  vigil::fuzz::WriteFile("robot.urdf", urdf);
  try {
    vigil::robot::RobotLoadOptions options;
    options.load_meshes = false;  // no mesh files beside the input
    (void)vigil::robot::LoadRobot(file, options);
  } catch (const vigil::InputError&) {
  }
  return 0;
}
