// ROS 1 bags through Debian's rosbag_storage. ROS 1's message headers do not
// compile as C++20, so this file alone builds as C++17 (perception/CMakeLists.txt).

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <new>
#include <map>
#include <set>

#include <console_bridge/console.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>

#include "perception/readers.h"
#include "perception/sensor_yaml.h"
#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::perception {

namespace fs = std::filesystem;

namespace {

std::string SensorNameOf(const std::string& topic) {
  std::string name = topic;
  while (!name.empty() && name.front() == '/') name.erase(0, 1);
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  return name.empty() ? "sensor" : name;
}

std::string Namespace(const std::string& topic) {
  const size_t slash = topic.rfind('/');
  return slash == std::string::npos ? "" : topic.substr(0, slash);
}

std::string StripSlash(std::string frame) {
  while (!frame.empty() && frame.front() == '/') frame.erase(0, 1);
  return frame;
}

double Stamp(const ros::Time& header, const ros::Time& bag) {
  return header.isZero() ? bag.toSec() : header.toSec();
}

// Rethrows what reading `file` threw as one InputError naming it: rosbag's
// own errors as `corrupt`; a failed allocation (a corrupt array length)
// and anything else from deserialising (ros::serialization's "Buffer
// Overrun") as such. Call from a catch block.
[[noreturn]] void RethrowAsInputError(const fs::path& file, const std::string& corrupt) {
  try {
    throw;
  } catch (const InputError&) {
    throw;
  } catch (const rosbag::BagException& e) {
    throw InputError(file.string() + ": " + corrupt + ": " + e.what());
  } catch (const std::bad_alloc&) {
    throw InputError(file.string() + ": a message's array length is corrupt (its allocation failed)");
  } catch (const std::exception& e) {
    throw InputError(file.string() + ": a message does not deserialise: " + e.what());
  }
}

class BagReader : public RecordingReader {
 public:
  BagReader(const fs::path& file, const robot::Model* model, const RecordingOptions& options)
      : file_(file) {
    // rosbag_storage reports a corrupt record through console_bridge before
    // it throws; Vigil's own line (from the exception) says it once.
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
    try {
      bag_.open(file.string(), rosbag::bagmode::Read);
      rosbag::View all(bag_);
      ReadStaticTransforms();
      if (!options.sensor_config.empty()) {
        const YamlReader yaml(options.sensor_config);
        rig_ = ReadSensorRig(yaml, yaml.Required(yaml.Load(), "sensors"), model);
        for (size_t s = 0; s < rig_.sensors.size(); ++s) {
          if (rig_.sensors[s].topic.empty()) {
            throw InputError(options.sensor_config.string() + ": sensor '" + rig_.sensors[s].name +
                             "' needs a topic: to be read from a bag");
          }
          sensor_of_topic_[rig_.sensors[s].topic] = static_cast<int>(s);
        }
      }
      for (const rosbag::ConnectionInfo* c : all.getConnections()) {
        if (c->datatype == "sensor_msgs/JointState") {
          joint_topics_.insert(c->topic);
        } else if (!options.sensor_config.empty()) {
          continue;
        } else if (c->datatype == "sensor_msgs/LaserScan" && !sensor_of_topic_.count(c->topic)) {
          DiscoverLaser(c->topic, model);
        } else if (c->datatype == "sensor_msgs/Image" && !sensor_of_topic_.count(c->topic)) {
          DiscoverCamera(c->topic, model);
        }
      }
      stats_.sensors.resize(rig_.sensors.size());
      view_ = std::make_unique<rosbag::View>(bag_);
      it_ = view_->begin();
    } catch (...) {
      RethrowAsInputError(file, "cannot read the bag (truncated or corrupt?)");
    }
  }

  const SensorRig& rig() const override { return rig_; }
  std::string format() const override { return "rosbag"; }

  bool Next(RecordedMessage& out) override {
    try {
      while (it_ != view_->end()) {
        const rosbag::MessageInstance m = *it_;
        ++it_;
        const std::string& topic = m.getTopic();
        if (m.size() > static_cast<std::uint64_t>(Limits().message_bytes)) {
          // Checked before deserialising: a corrupt length must not allocate.
          throw InputError(file_.string() + ": a message on " + topic + " declares " + std::to_string(m.size()) +
                           " bytes, over the limit of " + std::to_string(Limits().message_bytes) +
                           " (vigil --limit message_bytes=N <command> raises it)");
        }
        if (joint_topics_.count(topic)) {
          const auto js = m.instantiate<sensor_msgs::JointState>();
          if (js && JointsToSample(*js, m.getTime(), out)) return true;
          continue;
        }
        const auto sensor = sensor_of_topic_.find(topic);
        if (sensor == sensor_of_topic_.end()) {
          if (topic != "/tf_static" && topic != "/tf" && !IsCameraInfo(topic)) {
            ++stats_.ignored_topics[topic];
          }
          continue;
        }
        const int s = sensor->second;
        out.kind = RecordedMessage::Kind::kFrame;
        bool converted = false;
        if (const auto scan = m.instantiate<sensor_msgs::LaserScan>()) {
          converted = InTimeOrder(stats_.sensors[s], Stamp(scan->header.stamp, m.getTime())) &&
                      ScanToFrame(*scan, m.getTime(), s, out.frame);
        } else if (const auto image = m.instantiate<sensor_msgs::Image>()) {
          converted = InTimeOrder(stats_.sensors[s], Stamp(image->header.stamp, m.getTime())) &&
                      ImageToFrame(*image, m.getTime(), s, out.frame);
        } else {
          ++stats_.sensors[s].messages;
          CountSkip(s, "unsupported message type " + m.getDataType());
        }
        if (converted && Accept(out.frame)) return true;
      }
      return false;
    } catch (...) {
      RethrowAsInputError(file_, "the bag is truncated or corrupt");
    }
  }

 private:
  bool IsCameraInfo(const std::string& topic) const { return camera_info_topics_.count(topic) > 0; }

  void ReadStaticTransforms() {
    rosbag::View tf(bag_, rosbag::TopicQuery(std::vector<std::string>{"/tf_static"}));
    for (const rosbag::MessageInstance& m : tf) {
      const auto msg = m.instantiate<tf2_msgs::TFMessage>();
      if (!msg) continue;
      for (const auto& t : msg->transforms) {
        const std::string where = file_.string() + ": /tf_static '" + StripSlash(t.header.frame_id) + "' → '" +
                                  StripSlash(t.child_frame_id) + "'";
        RequireQuaternion(t.transform.rotation.w, t.transform.rotation.x, t.transform.rotation.y,
                          t.transform.rotation.z, where);
        Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
        X.translation() << t.transform.translation.x, t.transform.translation.y,
            t.transform.translation.z;
        X.linear() = Eigen::Quaterniond(t.transform.rotation.w, t.transform.rotation.x,
                                        t.transform.rotation.y, t.transform.rotation.z)
                         .normalized()
                         .toRotationMatrix();
        RequirePose(X, where);
        parent_[StripSlash(t.child_frame_id)] = {StripSlash(t.header.frame_id), X};
      }
    }
  }

  // Mounts a sensor frame: up the /tf_static tree to the first robot link
  // (mount on it), else to the tree's root (mount in the world).
  void Mount(Sensor& sensor, const std::string& frame_id, const robot::Model* model) {
    std::string frame = StripSlash(frame_id);
    Eigen::Isometry3d X_FS = Eigen::Isometry3d::Identity();
    for (int hops = 0; hops < 64; ++hops) {
      if (model) {
        const int link = model->FindLink(frame);
        if (link >= 0 && !model->links[link].is_virtual) {
          sensor.mount_link = link;
          break;
        }
      }
      const auto up = parent_.find(frame);
      if (up == parent_.end()) break;
      X_FS = up->second.second * X_FS;
      frame = up->second.first;
    }
    sensor.X_MS = X_FS;
  }

  // Whether a discovered sensor passes the sensor YAML's checks
  // (ValidateSensor); the first failure's reason is kept for the topic's
  // count of ignored topics.
  bool Usable(const Sensor& sensor, const std::string& topic, const char* message) {
    const std::string where = file_.string() + ": " + topic + " (" + message + ")";
    try {
      ValidateSensor(sensor, where);
      return true;
    } catch (const InputError& e) {
      rejected_.emplace(topic, std::string(e.what()).substr(where.size()));  // ": <field>: <problem>"
      return false;
    }
  }
  std::string Reason(const std::string& topic) const {
    const auto r = rejected_.find(topic);
    return r == rejected_.end() ? "" : r->second;
  }
  // Two topics must not become one sensor (/a/scan and /a_scan are both a_scan).
  void Add(const Sensor& sensor, const std::string& topic) {
    if (rig_.Find(sensor.name) >= 0) {
      throw InputError(file_.string() + ": topics '" + rig_.sensors[rig_.Find(sensor.name)].topic + "' and '" + topic +
                       "' both become sensor '" + sensor.name + "'; name the sensors in a sensor YAML (--sensors)");
    }
    sensor_of_topic_[topic] = static_cast<int>(rig_.sensors.size());
    rig_.sensors.push_back(sensor);
  }

  void DiscoverLaser(const std::string& topic, const robot::Model* model) {
    rosbag::View first(bag_, rosbag::TopicQuery(std::vector<std::string>{topic}));
    for (const rosbag::MessageInstance& m : first) {
      const auto scan = m.instantiate<sensor_msgs::LaserScan>();
      if (!scan || !(scan->angle_increment > 0) || scan->ranges.empty()) continue;
      Sensor sensor;
      sensor.name = SensorNameOf(topic);
      sensor.topic = topic;
      sensor.type = SensorType::kLaserScanner;
      sensor.scan.angle_min = scan->angle_min;
      sensor.scan.angle_increment = scan->angle_increment;
      // The beam count defines the geometry; angle_max follows from it.
      sensor.scan.angle_max = scan->angle_min + (scan->ranges.size() - 1) * scan->angle_increment;
      sensor.min_range = std::max(0.0f, scan->range_min);
      sensor.max_range = scan->range_max;
      sensor.noise = {0.01, 0.0, 0.0, 0.0};
      Mount(sensor, scan->header.frame_id, model);
      if (!Usable(sensor, topic, "LaserScan")) continue;
      Add(sensor, topic);
      return;
    }
    ++stats_.ignored_topics[topic + " (no usable LaserScan" + Reason(topic) + ")"];
  }

  void DiscoverCamera(const std::string& topic, const robot::Model* model) {
    const std::string info_topic = Namespace(topic) + "/camera_info";
    rosbag::View infos(bag_, rosbag::TopicQuery(std::vector<std::string>{info_topic}));
    for (const rosbag::MessageInstance& m : infos) {
      const auto info = m.instantiate<sensor_msgs::CameraInfo>();
      if (!info || info->K[0] <= 0 || info->K[4] <= 0 || info->width == 0) continue;
      Sensor sensor;
      sensor.name = SensorNameOf(topic);
      sensor.topic = topic;
      sensor.type = SensorType::kDepthCamera;
      sensor.camera.width = static_cast<int>(info->width);
      sensor.camera.height = static_cast<int>(info->height);
      sensor.camera.fx = info->K[0];
      sensor.camera.fy = info->K[4];
      sensor.camera.cx = info->K[2];
      sensor.camera.cy = info->K[5];
      sensor.camera.depth_scale = 0.001;
      sensor.min_range = 0.2;
      sensor.max_range = 10.0;
      sensor.noise = {0.0012, 0.0019, 0.4, 0.0};
      Mount(sensor, info->header.frame_id, model);  // CameraInfo's frame is the optical frame
      if (!Usable(sensor, info_topic, "CameraInfo")) continue;
      camera_info_topics_.insert(info_topic);
      Add(sensor, topic);
      return;
    }
    ++stats_.ignored_topics[topic + " (no usable CameraInfo on " + info_topic + Reason(info_topic) + ")"];
  }

  bool ScanToFrame(const sensor_msgs::LaserScan& scan, const ros::Time& bag_time, int s,
                   DepthFrame& frame) {
    frame.sensor = s;
    frame.stamp_s = Stamp(scan.header.stamp, bag_time);
    frame.width = static_cast<int>(scan.ranges.size());
    frame.height = 1;
    frame.values.assign(scan.ranges.begin(), scan.ranges.end());
    return true;
  }

  bool ImageToFrame(const sensor_msgs::Image& image, const ros::Time& bag_time, int s,
                    DepthFrame& frame) {
    const Sensor& sensor = rig_.sensors[s];
    const bool mm = image.encoding == "16UC1" || image.encoding == "mono16";
    const bool metres = image.encoding == "32FC1";
    if (!mm && !metres) {
      CountSkip(s, "unsupported encoding " + image.encoding);
      return false;
    }
    const size_t bytes = mm ? 2 : 4;
    if (image.step < image.width * bytes || image.data.size() < static_cast<size_t>(image.step) * image.height) {
      CountSkip(s, "image data shorter than its size");
      return false;
    }
    frame.sensor = s;
    frame.stamp_s = Stamp(image.header.stamp, bag_time);
    frame.width = static_cast<int>(image.width);
    frame.height = static_cast<int>(image.height);
    frame.values.resize(static_cast<size_t>(image.width) * image.height);
    const bool swap = image.is_bigendian != 0;
    for (uint32_t v = 0; v < image.height; ++v) {
      const uint8_t* row = image.data.data() + static_cast<size_t>(v) * image.step;
      for (uint32_t u = 0; u < image.width; ++u) {
        uint8_t b[4];
        std::memcpy(b, row + u * bytes, bytes);
        if (swap) std::reverse(b, b + bytes);
        float value;
        if (mm) {
          uint16_t raw;
          std::memcpy(&raw, b, 2);
          value = static_cast<float>(raw * sensor.camera.depth_scale);
        } else {
          std::memcpy(&value, b, 4);
        }
        frame.values[v * image.width + u] = value;
      }
    }
    return true;
  }

  bool JointsToSample(const sensor_msgs::JointState& js, const ros::Time& bag_time, RecordedMessage& out) {
    StreamStats& s = stats_.joint_states;
    const double stamp = Stamp(js.header.stamp, bag_time);
    if (!InTimeOrder(s, stamp)) return false;
    if (js.name.size() != js.position.size()) {
      ++s.skipped["names and positions differ in length"];
      return false;
    }
    for (double p : js.position) {
      if (!std::isfinite(p)) {
        ++s.skipped["non-finite joint value"];
        return false;
      }
    }
    CountJointState(stamp);
    out.kind = RecordedMessage::Kind::kJointState;
    out.joints.stamp_s = stamp;
    out.joints.names = js.name;
    out.joints.positions = js.position;
    return true;
  }

  fs::path file_;
  std::map<std::string, std::string> rejected_;  // topic → why its sensor failed ValidateSensor
  rosbag::Bag bag_;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  SensorRig rig_;
  std::map<std::string, int> sensor_of_topic_;
  std::set<std::string> joint_topics_;
  std::set<std::string> camera_info_topics_;
  std::map<std::string, std::pair<std::string, Eigen::Isometry3d>> parent_;
};

}  // namespace

std::unique_ptr<RecordingReader> OpenBagRecording(const fs::path& file, const robot::Model* model,
                                                  const RecordingOptions& options) {
  return std::make_unique<BagReader>(file, model, options);
}

}  // namespace vigil::perception
