#pragma once
/// @file
/// What sensors deliver: one depth image or laser scan, with its time.

#include <cmath>
#include <limits>
#include <vector>

namespace vigil::perception {

/// One measurement of one sensor, in the sensor's ray model
/// (perception/sensor.h): values[i] is ray i's depth [m] (camera, row-major)
/// or range [m] (laser). NaN means no return; readers map a sensor's own
/// "no return" codes (0, inf, beyond max_range) to NaN and count them. A
/// positive value nearer than min_range is kept: it blocks its ray.
struct DepthFrame {
  int sensor = -1;      ///< Index in the SensorRig.
  double stamp_s = 0.0;  ///< Acquisition time [s].
  int width = 0;
  int height = 0;
  std::vector<float> values;

  int num_rays() const { return width * height; }
};

inline constexpr float kNoReturn = std::numeric_limits<float>::quiet_NaN();

}  // namespace vigil::perception
