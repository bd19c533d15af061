#include "perception/sensor.h"

#include <cmath>

#include "robot/errors.h"

namespace vigil::perception {

std::string_view ToString(SensorType type) {
  return type == SensorType::kDepthCamera ? "depth_camera" : "laser_scanner";
}

int ScanGeometry::num_beams() const {
  if (!(angle_increment > 0)) return 0;
  return static_cast<int>(std::lround((angle_max - angle_min) / angle_increment)) + 1;
}

int Sensor::num_rays() const { return width() * height(); }

int Sensor::width() const {
  return type == SensorType::kDepthCamera ? camera.width : scan.num_beams();
}

int Sensor::height() const { return type == SensorType::kDepthCamera ? camera.height : 1; }

Eigen::Vector3d Sensor::RayDirection(int i) const {
  if (type == SensorType::kDepthCamera) {
    const int u = i % camera.width;
    const int v = i / camera.width;
    return {(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0};
  }
  const double angle = scan.angle_min + i * scan.angle_increment;
  return {std::cos(angle), std::sin(angle), 0.0};
}

Eigen::Isometry3d SensorPose(const Sensor& sensor, const robot::Data& data) {
  if (sensor.mount_link < 0) return sensor.X_MS;
  Eigen::Isometry3d X_WM = Eigen::Isometry3d::Identity();
  X_WM.linear() = data.R_WL[sensor.mount_link];
  X_WM.translation() = data.p_WL[sensor.mount_link];
  return X_WM * sensor.X_MS;
}

bool InFieldOfView(const Sensor& sensor, const Eigen::Isometry3d& X_WS,
                   const Eigen::Vector3d& p_W, double half_thickness) {
  const Eigen::Vector3d p_S = X_WS.inverse() * p_W;
  if (sensor.type == SensorType::kDepthCamera) {
    const double z = p_S.z();
    if (!(z >= sensor.min_range && z <= sensor.max_range)) return false;
    const double u = sensor.camera.fx * p_S.x() / z + sensor.camera.cx;
    const double v = sensor.camera.fy * p_S.y() / z + sensor.camera.cy;
    // Pixel centres are at integers: pixel u covers [u − ½, u + ½).
    return u >= -0.5 && u < sensor.camera.width - 0.5 && v >= -0.5 &&
           v < sensor.camera.height - 0.5;
  }
  if (std::abs(p_S.z()) > half_thickness) return false;
  const double range = p_S.head<2>().norm();
  if (!(range >= sensor.min_range && range <= sensor.max_range)) return false;
  const double angle = std::atan2(p_S.y(), p_S.x());
  const double half_beam = 0.5 * sensor.scan.angle_increment;
  return angle >= sensor.scan.angle_min - half_beam && angle <= sensor.scan.angle_max + half_beam;
}

int SensorRig::Find(std::string_view name) const {
  for (int i = 0; i < static_cast<int>(sensors.size()); ++i) {
    if (sensors[i].name == name) return i;
  }
  return -1;
}

Eigen::Matrix3d BodyToOptical() {
  Eigen::Matrix3d R_BO;
  // Columns: the optical axes in the body frame: x_O = −y_B, y_O = −z_B, z_O = x_B.
  R_BO << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return R_BO;
}

}  // namespace vigil::perception
