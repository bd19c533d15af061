#include "perception/label_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "robot/errors.h"

namespace vigil::perception {

namespace {

void Write(const std::filesystem::path& file, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(file.string(), image);
  } catch (const cv::Exception& e) {
    throw InputError(file.string() + ": cannot write the image: " + e.what());
  }
  if (!ok) throw InputError(file.string() + ": cannot write the image");
}

}  // namespace

void WriteLabelImage(const std::filesystem::path& file, const LabelledFrame& labelled) {
  cv::Mat image(labelled.height, labelled.width, CV_8UC1);
  for (int i = 0; i < labelled.width * labelled.height; ++i) {
    image.at<std::uint8_t>(i / labelled.width, i % labelled.width) = static_cast<std::uint8_t>(labelled.labels[i]);
  }
  Write(file, image);
}

void WriteFilteredDepth(const std::filesystem::path& file, const DepthFrame& frame, const LabelledFrame& labelled) {
  cv::Mat image(frame.height, frame.width, CV_16UC1);
  for (int i = 0; i < frame.num_rays(); ++i) {
    const PixelLabel label = labelled.labels[i];
    const bool keep = label == PixelLabel::kObstacle || label == PixelLabel::kBlocked;
    const float value = frame.values[i];
    std::uint16_t mm = 0;
    if (keep && std::isfinite(value) && value > 0) {
      mm = static_cast<std::uint16_t>(std::min(65535.0, std::round(1000.0 * value)));
    }
    image.at<std::uint16_t>(i / frame.width, i % frame.width) = mm;
  }
  Write(file, image);
}

void WriteObstacleCloud(const std::filesystem::path& file, const Sensor& sensor, const DepthFrame& frame,
                        const LabelledFrame& labelled) {
  pcl::PointCloud<pcl::PointXYZ> cloud(frame.width, frame.height);
  cloud.is_dense = false;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < frame.num_rays(); ++i) {
    pcl::PointXYZ& point = cloud.points[i];
    if (labelled.labels[i] != PixelLabel::kObstacle) {
      point.x = point.y = point.z = nan;
      continue;
    }
    const Eigen::Vector3f p = (frame.values[i] * sensor.RayDirection(i)).cast<float>();
    point.x = p.x();
    point.y = p.y();
    point.z = p.z();
  }
  const Eigen::Vector3f o = labelled.X_WS.translation().cast<float>();
  cloud.sensor_origin_ = Eigen::Vector4f(o.x(), o.y(), o.z(), 0.0f);
  cloud.sensor_orientation_ = Eigen::Quaternionf(labelled.X_WS.linear().cast<float>());
  if (pcl::io::savePCDFileBinary(file.string(), cloud) != 0) {
    throw InputError(file.string() + ": cannot write the point cloud");
  }
}

std::vector<std::uint8_t> LabelOverlayPng(const Sensor& sensor, const DepthFrame& frame,
                                          const LabelledFrame& labelled, int max_width) {
  cv::Mat image(frame.height, frame.width, CV_8UC3);
  const double lo = sensor.min_range, hi = std::max(sensor.max_range, lo + 1e-6);
  for (int i = 0; i < frame.num_rays(); ++i) {
    const float v = frame.values[i];
    const double shade = std::isfinite(v) ? 40.0 + 200.0 * std::clamp((hi - v) / (hi - lo), 0.0, 1.0) : 0.0;
    cv::Vec3b bgr(0, 0, 0);
    switch (labelled.labels[i]) {
      case PixelLabel::kNoReturn:
        break;
      case PixelLabel::kObstacle:
        bgr = cv::Vec3b(static_cast<std::uint8_t>(0.6 * shade), static_cast<std::uint8_t>(0.9 * shade),
                        static_cast<std::uint8_t>(shade));
        break;
      case PixelLabel::kRobot:
        bgr = cv::Vec3b(40, static_cast<std::uint8_t>(std::max(120.0, shade)), 40);
        break;
      case PixelLabel::kRobotShadow:
        bgr = cv::Vec3b(static_cast<std::uint8_t>(std::max(160.0, shade)), 90, 40);
        break;
      case PixelLabel::kBlocked:
        bgr = cv::Vec3b(220, 30, 220);
        break;
    }
    image.at<cv::Vec3b>(i / frame.width, i % frame.width) = bgr;
  }
  if (frame.height == 1) cv::resize(image, image, cv::Size(frame.width, 24), 0, 0, cv::INTER_NEAREST);
  if (image.cols > max_width) {
    const double f = static_cast<double>(max_width) / image.cols;
    cv::resize(image, image, cv::Size(max_width, std::max(1, static_cast<int>(image.rows * f))), 0, 0,
               cv::INTER_AREA);
  }
  std::vector<std::uint8_t> png;
  try {
    if (!cv::imencode(".png", image, png)) throw InputError("report: cannot encode a frame as PNG");
  } catch (const cv::Exception& e) {
    throw InputError(std::string("report: cannot encode a frame as PNG: ") + e.what());
  }
  return png;
}

}  // namespace vigil::perception
