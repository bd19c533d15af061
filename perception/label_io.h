#pragma once
/// @file
/// What `vigil filter` writes per frame, as robot_body_filter and
/// realtime_urdf_filter users expect it:
///  - a label image, 8-bit PNG, one pixel per ray: 0 no return, 1 obstacle,
///    2 robot, 3 robot shadow, 4 blocked (a reading nearer than min_range
///    that the robot does not explain); PixelLabel's values;
///  - the filtered depth, 16-bit PNG in millimetres (0 = no return, the
///    ROS 16UC1 convention): the measurement where it is an obstacle or
///    blocked, 0 where it is robot, robot shadow or no return;
///  - the obstacle points as an organised PCD (binary), one point per ray in
///    the sensor frame S (p_S = value · dir_S, perception/sensor.h), NaN where
///    the ray is not an obstacle, with the sensor's pose X_WS as the cloud's
///    VIEWPOINT (sensor_origin_, sensor_orientation_).
/// A laser scan is an image of num_beams × 1.

#include <cstdint>
#include <filesystem>
#include <vector>

#include "perception/frame.h"
#include "perception/self_filter.h"
#include "perception/sensor.h"

namespace vigil::perception {

/// @throws InputError naming the file when it cannot be written.
void WriteLabelImage(const std::filesystem::path& file, const LabelledFrame& labelled);
void WriteFilteredDepth(const std::filesystem::path& file, const DepthFrame& frame, const LabelledFrame& labelled);
void WriteObstacleCloud(const std::filesystem::path& file, const Sensor& sensor, const DepthFrame& frame,
                        const LabelledFrame& labelled);

/// A PNG of the frame for a report's viewer: depth as grey (near bright,
/// over the sensor's range), obstacle returns tinted amber, robot green,
/// robot shadow blue, blocked magenta, no return black; scaled down to at
/// most `max_width` pixels wide. A laser scan is drawn as a strip 24 px
/// high. @throws InputError if OpenCV cannot encode it.
std::vector<std::uint8_t> LabelOverlayPng(const Sensor& sensor, const DepthFrame& frame,
                                          const LabelledFrame& labelled, int max_width = 480);

}  // namespace vigil::perception
