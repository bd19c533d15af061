#pragma once
/// @file
/// The robot self-filter (paper, Section II; Vigil ray casts the robot's
/// meshes with Embree instead of the GPU Realtime URDF Filter).
///
/// For every ray of a frame it casts the same ray against the robot at the
/// frame's configuration and labels the measurement:
///  - kRobot:       the measurement lies within the padding of the robot's
///                  surface along the ray;
///  - kRobotShadow: the ray passes through the robot before its measured
///                  value (the robot hides what lies behind it);
///  - kObstacle:    any other return;
///  - kNoReturn:    no return (NaN, inf, 0, beyond max_range);
///  - kBlocked:     a reading nearer than min_range that the robot does not
///                  explain: the sensor may be covered, or something sits
///                  within its min range (the whole ray may be obstructed).
/// Padding along the ray is padding_m (per link, default for all) plus
/// padding_sigmas × the sensor's noise σ at the measured value; the model can
/// also be inflated per link with raycast::RobotSceneOptions::scale.
///
/// Robot rays are cast only where the robot can appear: camera tiles that
/// the projected bounding spheres of the links overlap. Every other ray is
/// obstacle or no-return directly. Then, for depth cameras, the edge test
/// (SelfFilterOptions::edge_margin_px) relabels the robot's mixed pixels.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "perception/frame.h"
#include "perception/sensor.h"
#include "raycast/robot_scene.h"
#include "robot/kinematics.h"

namespace vigil::perception {

enum class PixelLabel : std::uint8_t { kNoReturn = 0, kObstacle = 1, kRobot = 2, kRobotShadow = 3, kBlocked = 4 };

struct SelfFilterOptions {
  double padding_m = 0.02;                       ///< Along the ray, every link.
  std::map<std::string, double> link_padding_m;  ///< Overrides per link.
  double padding_sigmas = 3.0;                   ///< Plus this many noise σ.
  /// Also list the obstacle returns as world points (ListObstacleReturns).
  /// The monitoring itself does not need them; off, they stay empty.
  bool obstacle_points = true;
  /// Real edges (depth cameras): a return within this many pixels of a ray
  /// that meets the robot, not more than edge_front_m in front of the
  /// nearest robot surface on those rays, whose point lies inside the
  /// robot's sphere model, is labelled robot. These are the mixed pixels at
  /// the silhouette's edge (stereo and time-of-flight blend foreground and
  /// background there) and returns just in front of the mesh (calibration
  /// and noise). Only points inside the spheres are taken: the controller
  /// treats that volume as the robot anyway, and an obstacle touching the
  /// robot keeps every return outside it. 0 turns it off.
  int edge_margin_px = 6;
  double edge_front_m = 0.05;
};

/// One frame after the self-filter.
struct LabelledFrame {
  int sensor = -1;
  double stamp_s = 0.0;
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  int width = 0;
  int height = 0;
  std::vector<PixelLabel> labels;  ///< Per ray.
  /// Per ray: the value (depth or range) where the ray first meets the
  /// robot, NaN where it does not. Traced up to the return plus padding, or
  /// to max_range for rays without a return. Finite entries are the
  /// robot-shadow rays: beyond them space is occluded by the robot.
  std::vector<float> robot_values;
  /// Obstacle returns in the world frame, and the ray each came from,
  /// ascending (empty unless listed: ListObstacleReturns).
  std::vector<Eigen::Vector3f> obstacle_points_W;
  std::vector<int> obstacle_rays;
  int num_robot_rays_cast = 0;  ///< Rays traced against the robot.
  int num_edge_rays = 0;        ///< Returns labelled robot by the edge test.

  int Count(PixelLabel label) const;
};

class SelfFilter {
 public:
  /// @throws InputError for link_padding_m naming an unknown link or a
  /// negative padding.
  SelfFilter(const robot::Model& model, const SensorRig& rig, const SelfFilterOptions& options = {});

  /// Labels `frame` of sensor frame.sensor at pose X_WS. `robot` must be at
  /// the frame's configuration, with `data` its forward kinematics (link
  /// poses: the edge test places the sphere model with them). Reuses
  /// out's storage. Thread-safe: frames of different sensors can be filtered
  /// concurrently; each frame's tiles run in parallel on TBB.
  /// @throws InputError when the frame's size does not match its sensor.
  void Apply(const DepthFrame& frame, const Eigen::Isometry3d& X_WS,
             const raycast::RobotScene& robot, const robot::Data& data,
             LabelledFrame& out) const;

  /// Tiles of the camera `sensor` at X_WS where the robot can appear (1) or
  /// cannot (0), from the projected bounding spheres of the links. Lasers:
  /// every tile.
  std::vector<std::uint8_t> RobotTiles(int sensor, const Eigen::Isometry3d& X_WS,
                                       const raycast::RobotScene& robot,
                                       const robot::Data& data) const;

 private:
  // The edge test, after the rays are traced.
  void LabelEdges(const Sensor& sensor, const DepthFrame& frame, const robot::Data& data, LabelledFrame& out) const;

  const robot::Model& model_;
  const SensorRig& rig_;
  SelfFilterOptions options_;
  std::vector<float> link_padding_;  // per link
  float max_padding_ = 0.0f;
};

/// Lists the obstacle returns of `labelled` (a frame of `sensor` after the
/// self-filter) as world points o + value · R_WS · dir_S(i), with their
/// rays, ascending. SelfFilter::Apply calls it unless told not to.
void ListObstacleReturns(const Sensor& sensor, const DepthFrame& frame, LabelledFrame& labelled);

}  // namespace vigil::perception
