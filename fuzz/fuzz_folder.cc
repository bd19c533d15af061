// libFuzzer harness: a folder recording. The input is its manifest.yaml,
// then "\n--8<--\n", then the CSV its laser's frames: entry names
// (laser.csv) and its joint_states: entry (joints.csv) both read.

#include "fuzz/fuzz_common.h"
#include "perception/recording.h"
#include "robot/errors.h"
#include "robot/loader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  static const vigil::robot::Model model = [] {
    vigil::robot::RobotLoadOptions options;
    options.load_meshes = false;
    return vigil::robot::LoadRobot(VIGIL_DEFAULT_ROBOT, options);
  }();
  const auto [manifest, csv] = vigil::fuzz::Split(data, size);
  std::filesystem::create_directories(vigil::fuzz::Scratch() / "rec");
  vigil::fuzz::WriteFile("rec/manifest.yaml", manifest);
  vigil::fuzz::WriteFile("rec/laser.csv", csv);
  vigil::fuzz::WriteFile("rec/joints.csv", csv);
  try {
    const auto reader = vigil::perception::OpenRecording(vigil::fuzz::Scratch() / "rec", &model);
    vigil::perception::RecordedMessage message;
    for (int n = 0; n < 100000 && reader->Next(message); ++n) {
    }
  } catch (const vigil::InputError&) {
  }
  return 0;
}
