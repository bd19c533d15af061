// libFuzzer harness: the scenario, world, sensor-rig and controller YAML
// readers. The input's first byte picks the reader; the rest is the file.

#include "control/controller_config.h"
#include "fuzz/fuzz_common.h"
#include "perception/sensor_yaml.h"
#include "perception/world.h"
#include "pipeline/sim.h"
#include "robot/errors.h"
#include "robot/loader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  static const vigil::robot::Model model = [] {
    vigil::robot::RobotLoadOptions options;
    options.load_meshes = false;
    return vigil::robot::LoadRobot(VIGIL_DEFAULT_ROBOT, options);
  }();
  if (size == 0) return 0;
  const auto file = vigil::fuzz::WriteFile("config.yaml", std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  try {
    switch (data[0] % 4) {
      case 0:
        (void)vigil::pipeline::LoadScenario(file);
        break;
      case 1:
        (void)vigil::perception::LoadWorld(file);
        break;
      case 2:
        (void)vigil::perception::LoadSensorRig(file, model);
        break;
      default:
        (void)vigil::control::LoadControllerConfig(file);
        break;
    }
  } catch (const vigil::InputError&) {
  }
  return 0;
}
