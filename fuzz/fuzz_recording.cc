// libFuzzer harness: the recording readers on one file. Built three times
// (fuzz/CMakeLists.txt) with VIGIL_FUZZ_EXTENSION ".bag" (the ROS 1 bag
// reader) or ".pcd" (the PCD reader), reading every message.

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
  const auto file = vigil::fuzz::WriteFile(std::string("input") + VIGIL_FUZZ_EXTENSION,
                                           std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    const auto reader = vigil::perception::OpenRecording(file, &model);
    vigil::perception::RecordedMessage message;
    for (int n = 0; n < 100000 && reader->Next(message); ++n) {
    }
  } catch (const vigil::InputError&) {
  }
  return 0;
}
