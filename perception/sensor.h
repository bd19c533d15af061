#pragma once
/// @file
/// Depth sensors (paper, Section II): pinhole depth cameras and planar laser
/// scanners, each mounted on a robot link or fixed in the world.
///
/// One ray model serves both. A sensor has `num_rays()` rays ("pixels");
/// ray i has a direction dir_S(i) in the sensor frame S such that a
/// measurement `value` along it is the point p_S = value · dir_S(i):
///  - camera: S is the optical frame (z forward, x right, y down); pixel
///    (u, v) is ray i = v·width + u with dir_S = ((u − cx)/fx, (v − cy)/fy, 1),
///    so the value is the depth z [m];
///  - laser: S has x forward and z up; beam i at angle
///    θ_i = angle_min + i·angle_increment about z has the unit dir_S =
///    (cos θ_i, sin θ_i, 0), so the value is the range [m].
/// A value that is NaN, inf, 0 or beyond max_range is "no return": it proves
/// nothing about the space along its ray. A positive value nearer than
/// min_range is "blocked": something (a cover, an object) sits within the
/// sensor's min range, so the whole ray may be obstructed.

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::perception {

enum class SensorType { kDepthCamera, kLaserScanner };

std::string_view ToString(SensorType type);

struct PinholeIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< [px]
  /// Raw image units to metres (0.001 for 16-bit millimetre images).
  double depth_scale = 0.001;
};

struct ScanGeometry {
  double angle_min = 0.0;        ///< [rad]
  double angle_max = 0.0;        ///< [rad]
  double angle_increment = 0.0;  ///< [rad], > 0
  int num_beams() const;
};

/// Depth noise of a sensor, for simulation and for the self-filter's padding.
struct NoiseModel {
  /// σ(value) = sigma_base + sigma_quadratic · (value − sigma_offset)²:
  /// a Kinect's axial noise (Nguyen et al., 2012) is 0.0012 + 0.0019 (z − 0.4)².
  double sigma_base = 0.0;
  double sigma_quadratic = 0.0;
  double sigma_offset = 0.0;
  double dropout = 0.0;  ///< Probability that a return is lost.
  double Sigma(double value) const {
    const double dz = value - sigma_offset;
    return sigma_base + sigma_quadratic * dz * dz;
  }
};

/// What a ray without a return says about the space along it.
enum class NoReturn {
  kUnknown,          ///< Nothing (the default; every depth camera).
  /// Free up to max_range: only for laser scanners, and meant for
  /// safety-rated ones, which report a return from any object in range.
  kFreeToMaxRange,
};

struct Sensor {
  std::string name;
  std::string topic;  ///< In ROS bags: the topic it publishes on (optional).
  SensorType type = SensorType::kDepthCamera;
  /// The robot link it is mounted on, or -1 for fixed in the world.
  int mount_link = -1;
  /// Pose of S in the mount frame M (a link or the world).
  Eigen::Isometry3d X_MS = Eigen::Isometry3d::Identity();
  PinholeIntrinsics camera;  ///< kDepthCamera only.
  ScanGeometry scan;         ///< kLaserScanner only.
  double min_range = 0.0;    ///< [m]
  double max_range = 0.0;    ///< [m]
  NoiseModel noise;
  NoReturn no_return = NoReturn::kUnknown;
  /// Lasers: the beam's vertical divergence, full angle [rad]. A beam frees
  /// a cell only where its vertical footprint (range · 2·tan(½·divergence))
  /// covers the cell's whole height: never for a 2D scanner (0) and 5 or
  /// 10 cm cells. Its obstacles and occlusion count regardless.
  double beam_divergence_rad = 0.0;

  int num_rays() const;
  /// Image width and height; a scan is num_beams × 1.
  int width() const;
  int height() const;
  /// Direction of ray i in S (see the file comment).
  Eigen::Vector3d RayDirection(int i) const;
  /// Is value a return (finite, within range)?
  bool IsReturn(float value) const {
    return value >= static_cast<float>(min_range) &&
           value <= static_cast<float>(max_range);  // false for NaN
  }
  /// Is value a reading nearer than min_range ("blocked")?
  bool IsBlocked(float value) const { return value > 0.0f && value < static_cast<float>(min_range); }
};

/// Pose of the sensor in the world: X_WS = X_WM · X_MS, with X_WM the mount
/// link's pose in `data` (or the identity).
Eigen::Isometry3d SensorPose(const Sensor& sensor, const robot::Data& data);

/// The checks every sensor passes, from a sensor YAML or discovered in a
/// recording (robot/checks.h): a name; a finite mount pose; 0 ≤ min_range
/// < max_range, finite; a camera's positive size within the image_pixels
/// cap, positive finite fx, fy and depth_scale, finite cx, cy; a scan's
/// finite angles, positive increment, at most one turn, beams within the
/// scan_beams cap; a finite, non-negative noise model; divergence in
/// [0, 3) rad. @throws InputError naming `where` and the field.
void ValidateSensor(const Sensor& sensor, const std::string& where);

/// Is the world point p_W inside sensor's field of view and range?
/// Camera: the point projects into the image with depth in range. Laser: its
/// range in the scan plane is within range, its bearing within the angles,
/// and it lies within ±half_thickness of the scan plane.
bool InFieldOfView(const Sensor& sensor, const Eigen::Isometry3d& X_WS,
                   const Eigen::Vector3d& p_W, double half_thickness = 0.05);

/// The sensors of a robot and its cell, built once and used const.
struct SensorRig {
  std::vector<Sensor> sensors;
  /// The floor plane z = floor_z_m (world) when the rig names one (−inf:
  /// none): returns within their noise margin of it are floor, not obstacle.
  double floor_z_m = -std::numeric_limits<double>::infinity();
  int Find(std::string_view name) const;  ///< Index, or -1.
};

/// The fixed rotation from a sensor's body frame (x forward, y left, z up,
/// as ROS's camera_link) to a camera's optical frame (z forward, x right,
/// y down).
Eigen::Matrix3d BodyToOptical();

}  // namespace vigil::perception
