#pragma once
/// @file
/// The input most benchmarks share: the robot at home in a simulated world,
/// with one noisy frame of every sensor of a rig (one "frame set").

#include <filesystem>
#include <memory>
#include <vector>

#include "perception/frame.h"
#include "perception/sensor.h"
#include "perception/world.h"
#include "raycast/robot_scene.h"
#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::bench {

/// Where the frame set comes from (the defaults of `vigil bench`).
struct FrameSetSource {
  std::filesystem::path robot;  ///< Robot YAML.
  std::filesystem::path rig;    ///< Sensor rig YAML.
  std::filesystem::path world;  ///< World YAML the frames are simulated in.
  double time_s = 6.0;          ///< World time (the default: a person reaching in).
  int threads = 2;              ///< TBB threads for the benchmark.
};

/// Everything a frame set needs, kept alive together.
struct SimulatedFrameSet {
  explicit SimulatedFrameSet(const FrameSetSource& source);

  robot::Model model;
  perception::SensorRig rig;
  perception::World world;
  raycast::Device device;
  std::unique_ptr<raycast::RobotScene> robot;  ///< At home.
  std::unique_ptr<perception::WorldScene> scene;
  robot::Data data;
  std::vector<perception::DepthFrame> frames;  ///< Per sensor.
  std::vector<Eigen::Isometry3d> poses;        ///< X_WS per sensor.
  long rays = 0;                               ///< In the whole set.
};

}  // namespace vigil::bench
