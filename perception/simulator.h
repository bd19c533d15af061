#pragma once
/// @file
/// Simulated depth sensors: what each sensor of a rig would measure in a
/// World with the robot at its current configuration, rendered with Embree,
/// with an optional seeded noise model (Kinect-like depth-dependent Gaussian
/// noise and dropouts, perception/sensor.h NoiseModel). Each frame comes
/// with per-ray ground truth.

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "perception/frame.h"
#include "perception/sensor.h"
#include "perception/world.h"
#include "raycast/robot_scene.h"

namespace vigil::perception {

/// What a simulated ray truly hit: a world object index (>= 0), or one of:
inline constexpr std::int32_t kTruthNothing = -1;
inline constexpr std::int32_t kTruthRobot = -2;

struct SimulatedFrame {
  DepthFrame frame;                 ///< What the sensor reports (noisy).
  std::vector<std::int32_t> truth;  ///< Per ray: what the ray hit first.
  std::vector<float> true_values;   ///< Per ray: the noise-free value, NaN if none in range.
};

struct SimulationOptions {
  bool noise = true;
  std::uint64_t seed = 1;
};

/// Renders sensor `s` of `rig` at pose X_WS. The robot scene must already be
/// at the frame's configuration and the world scene at its time. The same
/// seed, frame_index and sensor give the same noise on any number of threads.
SimulatedFrame SimulateFrame(const SensorRig& rig, int s, const Eigen::Isometry3d& X_WS,
                             const WorldScene& world, const raycast::RobotScene& robot,
                             double stamp_s, std::uint64_t frame_index,
                             const SimulationOptions& options = {});

}  // namespace vigil::perception
