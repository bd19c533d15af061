#include "tests/perception/bag_writer.h"

#include <cmath>
#include <cstring>

#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/LaserScan.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

namespace vigil::testing {

namespace {

sensor_msgs::Image Image(double t, const std::string& encoding, int width, int height, int bytes) {
  sensor_msgs::Image image;
  image.header.stamp = ros::Time(t);
  image.header.frame_id = "camera_optical";
  image.width = width;
  image.height = height;
  image.encoding = encoding;
  image.step = width * bytes;
  image.data.assign(static_cast<size_t>(image.step) * height, 0);
  return image;
}

void Fill16(sensor_msgs::Image& image, uint16_t mm, bool big_endian) {
  image.is_bigendian = big_endian;
  for (size_t i = 0; i < image.data.size() / 2; ++i) {
    uint8_t b[2];
    std::memcpy(b, &mm, 2);
    if (big_endian) std::swap(b[0], b[1]);
    image.data[2 * i] = b[0];
    image.data[2 * i + 1] = b[1];
  }
}

// /tf_static at t = 0.5: `child` under base_link, at (x, 0, 1) with
// rotation (w, 0, 0, 0).
void WriteStaticTransform(rosbag::Bag& bag, const std::string& child, double x, double w) {
  tf2_msgs::TFMessage tf;
  geometry_msgs::TransformStamped t;
  t.header.frame_id = "base_link";
  t.child_frame_id = child;
  t.transform.translation.x = x;
  t.transform.translation.z = 1.0;
  t.transform.rotation.w = w;
  tf.transforms.push_back(t);
  bag.write("/tf_static", ros::Time(0.5), tf);
}

// The 4×3 camera's CameraInfo at t = 0.9, in optical frame `frame`.
void WriteCameraInfo(rosbag::Bag& bag, const std::string& frame, double fx) {
  sensor_msgs::CameraInfo info;
  info.header.stamp = ros::Time(0.9);
  info.header.frame_id = frame;
  info.width = 4;
  info.height = 3;
  info.K = {fx, 0, 1.5, 0, 2.0, 1.0, 0, 0, 1};
  bag.write("/camera/depth/camera_info", ros::Time(0.9), info);
}

}  // namespace

void WriteTestBag(const std::string& path) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  const std::string topic = "/camera/depth/image_raw";

  WriteStaticTransform(bag, "camera_optical", 0.5, 1.0);
  WriteCameraInfo(bag, "camera_optical", 2.0);

  sensor_msgs::Image a = Image(1.0, "16UC1", 4, 3, 2);
  Fill16(a, 1000, false);
  a.data[0] = a.data[1] = 0;  // one pixel without a return
  bag.write(topic, ros::Time(1.0), a);

  sensor_msgs::JointState js;
  js.header.stamp = ros::Time(1.1);
  js.name = {"iiwa_joint_1", "iiwa_joint_2"};
  js.position = {0.1, -0.2};
  bag.write("/joint_states", ros::Time(1.1), js);

  sensor_msgs::Image b = Image(1.2, "32FC1", 4, 3, 4);
  for (int i = 0; i < 12; ++i) {
    const float v = i == 5 ? std::nanf("") : 2.0f;
    std::memcpy(&b.data[4 * i], &v, 4);
  }
  bag.write(topic, ros::Time(1.2), b);

  bag.write(topic, ros::Time(1.3), Image(1.3, "8UC1", 4, 3, 1));
  sensor_msgs::Image wide = Image(1.4, "16UC1", 5, 3, 2);
  Fill16(wide, 1000, false);
  bag.write(topic, ros::Time(1.4), wide);
  sensor_msgs::Image back = Image(1.15, "16UC1", 4, 3, 2);  // stamped before t = 1.2
  Fill16(back, 1000, false);
  bag.write(topic, ros::Time(1.45), back);
  sensor_msgs::Image be = Image(1.5, "16UC1", 4, 3, 2);
  Fill16(be, 1500, true);
  bag.write(topic, ros::Time(1.5), be);

  std_msgs::String chatter;
  chatter.data = "hello";
  bag.write("/chatter", ros::Time(1.6), chatter);
  bag.close();
}

void WriteBadBag(const std::string& path, BadBag kind) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  WriteStaticTransform(bag, "sensor",
                       kind == BadBag::kNanTranslation    ? std::nan("")
                       : kind == BadBag::kHugeTranslation ? 1e30
                                                          : 0.0,
                       kind == BadBag::kZeroQuaternion ? 0.0 : 1.0);
  const bool camera = kind == BadBag::kNanTranslation || kind == BadBag::kHugeTranslation ||
                      kind == BadBag::kZeroQuaternion || kind == BadBag::kNanFocalLength;
  if (camera) {
    WriteCameraInfo(bag, "sensor", kind == BadBag::kNanFocalLength ? std::nan("") : 2.0);
    sensor_msgs::Image image = Image(1.0, "16UC1", 4, 3, 2);
    Fill16(image, 1000, false);
    bag.write("/camera/depth/image_raw", ros::Time(1.0), image);
  } else {
    sensor_msgs::LaserScan scan;
    scan.header.stamp = ros::Time(1.0);
    scan.header.frame_id = "sensor";
    scan.angle_min = -1.0f;
    scan.angle_increment = 0.01f;
    scan.range_min = 0.05f;
    scan.range_max = 10.0f;
    int beams = 100;
    if (kind == BadBag::kScanOfManyTurns) beams = static_cast<int>(4.8 * 2 * M_PI / 0.01);
    if (kind == BadBag::kRangeMinAboveMax) scan.range_min = 20.0f;
    scan.ranges.assign(beams, 2.0f);
    bag.write(kind == BadBag::kCollidingTopics ? "/a/scan" : "/scan", ros::Time(1.0), scan);
    if (kind == BadBag::kCollidingTopics) bag.write("/a_scan", ros::Time(1.1), scan);
  }
  bag.close();
}

std::vector<float> ScanBagRanges(int k) {
  std::vector<float> ranges(100);
  for (int i = 0; i < 100; ++i) ranges[i] = static_cast<float>(1.0 + 0.01 * k + 1e-4 * i);
  return ranges;
}

void WriteScanBag(const std::string& path, const ScanBag& spec) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.setCompression(spec.compression == "bz2"   ? rosbag::compression::BZ2
                     : spec.compression == "lz4" ? rosbag::compression::LZ4
                                                 : rosbag::compression::Uncompressed);
  bag.setChunkThreshold(spec.chunk_bytes);
  WriteStaticTransform(bag, "sensor", 0.0, 1.0);
  for (int k = 0; k < spec.messages; ++k) {
    const double t = 1.0 + 0.1 * k;
    sensor_msgs::LaserScan scan;
    scan.header.stamp = ros::Time(t + (spec.jump_at >= 0 && k >= spec.jump_at ? spec.jump_s : 0.0) + 10000.0);
    scan.header.frame_id = "sensor";
    scan.angle_min = -0.5f;
    scan.angle_increment = 0.01f;
    scan.range_min = 0.05f;
    scan.range_max = 10.0f;
    scan.ranges = ScanBagRanges(k);
    const int recorded = k >= spec.stall_from && k < spec.stall_to ? spec.stall_to : k;
    if (spec.joints) {
      sensor_msgs::JointState js;
      js.header.stamp = scan.header.stamp;
      js.name = {"base_x"};
      js.position = {0.01 * k};
      bag.write("/joint_states", ros::Time(1.0 + 0.1 * recorded), js);
      scan.header.stamp += ros::Duration(spec.scan_clock_ahead_s + (spec.scan_clock_rate - 1.0) * 0.1 * k);
    }
    bag.write("/scan", ros::Time(1.0 + 0.1 * recorded), scan);
  }
  bag.close();
}

}  // namespace vigil::testing
