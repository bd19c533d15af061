#include "perception/sensor.h"

#include <cmath>

#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::perception {

std::string_view ToString(SensorType type) {
  return type == SensorType::kDepthCamera ? "depth_camera" : "laser_scanner";
}

int ScanGeometry::num_beams() const {
  if (!(angle_increment > 0)) return 0;
  const double beams = (angle_max - angle_min) / angle_increment + 1;
  // ValidateSensor caps the count; an unchecked geometry gives 0, not an
  // overflowed int.
  if (!(beams >= 1 && beams < 1e9)) return 0;
  return static_cast<int>(std::lround(beams - 1)) + 1;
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

void ValidateSensor(const Sensor& sensor, const std::string& where) {
  if (sensor.name.empty()) throw InputError(where + ": a sensor needs a name");
  RequirePose(sensor.X_MS, where + ": mount pose");
  RequireNonNegative(sensor.min_range, where + ": min_range");
  RequireInRange(sensor.max_range, 1e-3, 1e4, where + ": max_range");
  if (!(sensor.min_range < sensor.max_range)) {
    throw InputError(where + ": min_range " + FormatNumber(sensor.min_range) + " must be below max_range " +
                     FormatNumber(sensor.max_range));
  }
  if (sensor.type == SensorType::kDepthCamera) {
    const PinholeIntrinsics& c = sensor.camera;
    if (c.width <= 0 || c.height <= 0) {
      throw InputError(where + ": the image size " + std::to_string(c.width) + " × " + std::to_string(c.height) +
                       " must be positive");
    }
    RequireWithinLimit(static_cast<double>(c.width) * c.height, Limits().image_pixels, "image_pixels", "pixels",
                       where);
    // Focal lengths of real cameras lie far inside [1, 10⁶] px and their
    // principal points near the image; beyond, ray directions lose all
    // precision (fx = 10¹⁰ crashed the ray caster).
    RequireInRange(c.fx, 1.0, 1e6, where + ": fx");
    RequireInRange(c.fy, 1.0, 1e6, where + ": fy");
    RequireInRange(c.cx, -10.0 * c.width, 11.0 * c.width, where + ": cx");
    RequireInRange(c.cy, -10.0 * c.height, 11.0 * c.height, where + ": cy");
    RequirePositive(c.depth_scale, where + ": depth_scale");
  } else {
    const ScanGeometry& s = sensor.scan;
    RequireFinite(s.angle_min, where + ": angle_min");
    RequireFinite(s.angle_max, where + ": angle_max");
    RequirePositive(s.angle_increment, where + ": angle_increment");
    if (!(s.angle_max >= s.angle_min)) throw InputError(where + ": angle_max must not be below angle_min");
    if (s.angle_max - s.angle_min > 2 * M_PI + s.angle_increment) {
      throw InputError(where + ": the scan spans " + FormatNumber((s.angle_max - s.angle_min) / (2 * M_PI)) +
                       " turns; at most one");
    }
    RequireWithinLimit((s.angle_max - s.angle_min) / s.angle_increment + 1, Limits().scan_beams, "scan_beams", "beams",
                       where);
    RequireInRange(sensor.beam_divergence_rad, 0.0, 3.0, where + ": beam_divergence");
  }
  RequireNonNegative(sensor.noise.sigma_base, where + ": noise.sigma_base");
  RequireNonNegative(sensor.noise.sigma_quadratic, where + ": noise.sigma_quadratic");
  RequireFinite(sensor.noise.sigma_offset, where + ": noise.sigma_offset");
  RequireInRange(sensor.noise.dropout, 0.0, 1.0, where + ": noise.dropout");
}

}  // namespace vigil::perception
