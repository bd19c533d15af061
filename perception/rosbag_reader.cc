// ROS 1 bags through Debian's rosbag_storage. ROS 1's message headers do not
// compile as C++20, so this file alone builds as C++17 (perception/CMakeLists.txt).

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <new>
#include <map>
#include <set>

#include <functional>

#include <boost/make_shared.hpp>
#include <console_bridge/console.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>

#include "perception/bag_records.h"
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

// One message of a bag, serialised, whichever way it was read.
struct BagMessage {
  std::string topic, datatype, md5sum;
  ros::Time time;  // when it was recorded
  std::vector<std::uint8_t> bytes;
};

// ros::serialization's input stream, but an array's length is checked
// against the bytes left before the array is allocated: ROS resizes a
// vector to the length a message declares, so a corrupt length inside a
// normal-sized message would allocate gigabytes. Each element takes at
// least the serialised size of a default one (4 bytes for a string).
struct BoundedIStream : ros::serialization::IStream {
  using IStream::IStream;
  template <typename T>
  void next(T& t) {
    ros::serialization::deserialize(*this, t);
  }
  template <typename T, typename A>
  void next(std::vector<T, A>& v) {
    if (getLength() >= 4) {
      std::uint32_t len;
      std::memcpy(&len, getData(), 4);
      const std::uint64_t least = std::max<std::uint64_t>(1, ros::serialization::serializationLength(T()));
      if (len * least > getLength() - 4) {
        throw std::runtime_error("an array declares " + std::to_string(len) + " elements, more than the " +
                                 std::to_string(getLength() - 4) + " bytes left in the message hold");
      }
    }
    ros::serialization::deserialize(*this, v);
  }
};

// The message as T; null when it is of another type (as rosbag's
// MessageInstance::instantiate).
template <class T>
boost::shared_ptr<T> Instantiate(const BagMessage& m) {
  if (m.datatype != ros::message_traits::datatype<T>()) return nullptr;
  if (m.md5sum != "*" && m.md5sum != ros::message_traits::md5sum<T>()) return nullptr;
  auto msg = boost::make_shared<T>();
  BoundedIStream stream(const_cast<std::uint8_t*>(m.bytes.data()), static_cast<std::uint32_t>(m.bytes.size()));
  ros::serialization::deserialize(stream, *msg);
  return msg;
}

// Where a bag's messages come from: rosbag_storage through the bag's index,
// or, for a bag without one (cut off), its records in file order.
class BagSource {
 public:
  virtual ~BagSource() = default;
  // Each (topic, datatype) once.
  virtual std::vector<std::pair<std::string, std::string>> Connections() = 0;
  // The messages on `topics` in time order until f returns false.
  virtual void Scan(const std::vector<std::string>& topics, const std::function<bool(const BagMessage&)>& f) = 0;
  // Every message in time order, from the first; false at the end.
  virtual bool Next(BagMessage& out) = 0;
  // Empty, or one line on what could not be read.
  virtual std::string Damage() const { return ""; }
};

class IndexedSource : public BagSource {
 public:
  explicit IndexedSource(const fs::path& file) : file_(file) { bag_.open(file.string(), rosbag::bagmode::Read); }

  std::vector<std::pair<std::string, std::string>> Connections() override {
    std::set<std::pair<std::string, std::string>> seen;
    rosbag::View all(bag_);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) seen.emplace(c->topic, c->datatype);
    return {seen.begin(), seen.end()};
  }
  void Scan(const std::vector<std::string>& topics, const std::function<bool(const BagMessage&)>& f) override {
    rosbag::View view(bag_, rosbag::TopicQuery(topics));
    BagMessage m;
    for (const rosbag::MessageInstance& i : view) {
      Fill(i, m);
      if (!f(m)) return;
    }
  }
  bool Next(BagMessage& out) override {
    if (!view_) {
      view_ = std::make_unique<rosbag::View>(bag_);
      it_ = view_->begin();
    }
    if (it_ == view_->end()) return false;
    Fill(*it_, out);
    ++it_;
    return true;
  }

 private:
  void Fill(const rosbag::MessageInstance& i, BagMessage& m) const {
    m.topic = i.getTopic();
    // Checked before reading: a corrupt length must not allocate.
    RequireWithinLimit(i.size(), Limits().message_bytes, "message_bytes", "bytes of a message on " + m.topic,
                       file_.string());
    m.datatype = i.getDataType();
    m.md5sum = i.getMD5Sum();
    m.time = i.getTime();
    m.bytes.resize(i.size());
    ros::serialization::OStream stream(m.bytes.data(), static_cast<std::uint32_t>(m.bytes.size()));
    i.write(stream);
  }

  fs::path file_;
  rosbag::Bag bag_;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
};

// A bag without its index, read record by record (perception/bag_records.h).
// Messages keep file order, which is the order they were recorded in.
class RecordSource : public BagSource {
 public:
  explicit RecordSource(const fs::path& file) : records_(file) {
    BagRecordMessage m;
    while (records_.Next(m)) {
    }  // a first pass finds every connection and the damage
  }

  std::vector<std::pair<std::string, std::string>> Connections() override {
    std::set<std::pair<std::string, std::string>> seen;
    for (const auto& [id, c] : records_.connections()) seen.emplace(c.topic, c.datatype);
    return {seen.begin(), seen.end()};
  }
  void Scan(const std::vector<std::string>& topics, const std::function<bool(const BagMessage&)>& f) override {
    records_.Rewind();
    streaming_ = false;
    BagMessage m;
    while (Read(m)) {
      if (std::find(topics.begin(), topics.end(), m.topic) != topics.end() && !f(m)) return;
    }
  }
  bool Next(BagMessage& out) override {
    if (!streaming_) {
      records_.Rewind();
      streaming_ = true;
    }
    return Read(out);
  }
  std::string Damage() const override {
    const BagDamage& d = records_.damage();
    std::string line = d.what.empty() ? "" : d.what;
    if (d.lost_chunks > 0) line += "; " + std::to_string(d.lost_chunks) + " compressed chunk(s) cut off: lost";
    if (d.orphan_messages > 0) {
      line += "; " + std::to_string(d.orphan_messages) + " message(s) of an unrecorded connection: lost";
    }
    return line.empty() ? "the bag has no index (read record by record)" : "no index: " + line;
  }

 private:
  bool Read(BagMessage& m) {
    if (!records_.Next(raw_)) return false;
    const BagConnection& c = records_.connections().at(raw_.connection);
    m.topic = c.topic;
    m.datatype = c.datatype;
    m.md5sum = c.md5sum;
    m.time = ros::Time(raw_.sec, raw_.nsec);
    m.bytes = std::move(raw_.data);
    return true;
  }

  BagRecordReader records_;
  BagRecordMessage raw_;
  bool streaming_ = false;
};

class BagReader : public RecordingReader {
 public:
  BagReader(const fs::path& file, const robot::Model* model, const RecordingOptions& options)
      : file_(file) {
    // rosbag_storage reports a corrupt record through console_bridge before
    // it throws; Vigil's own line (from the exception) says it once.
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
    try {
      // rosbag_storage trusts the file's lengths and offsets: they are
      // checked first. A bag cut off (no index: its recorder never closed
      // it) still has its complete records, read in file order.
      if (!IsBagV2(file)) {
        throw InputError(file.string() + ": not a ROS 1 bag of format 2.0 (the format of every ROS 1 release "
                         "since 2010); older ones are not read");
      }
      if (CheckBagStructure(file)) {
        try {
          source_ = std::make_unique<IndexedSource>(file);
        } catch (const rosbag::BagException&) {
          // rosbag_storage refuses it: no index (a recorder that died).
        }
      }
      if (!source_) {
        source_ = std::make_unique<RecordSource>(file);
        stats_.damage = source_->Damage();
      }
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
      for (const auto& [topic, datatype] : source_->Connections()) {
        if (datatype == "sensor_msgs/JointState") {
          joint_topics_.insert(topic);
        } else if (!options.sensor_config.empty()) {
          continue;
        } else if (datatype == "sensor_msgs/LaserScan" && !sensor_of_topic_.count(topic)) {
          DiscoverLaser(topic, model);
        } else if (datatype == "sensor_msgs/Image" && !sensor_of_topic_.count(topic)) {
          DiscoverCamera(topic, model);
        }
      }
      stats_.sensors.resize(rig_.sensors.size());
    } catch (...) {
      RethrowAsInputError(file, "cannot read the bag (truncated or corrupt?)");
    }
  }

  const SensorRig& rig() const override { return rig_; }
  std::string format() const override { return "rosbag"; }
  bool has_joint_states() const override { return !joint_topics_.empty(); }

  bool Next(RecordedMessage& out) override {
    try {
      BagMessage& m = message_;
      while (source_->Next(m)) {
        const std::string& topic = m.topic;
        if (joint_topics_.count(topic)) {
          const auto js = Instantiate<sensor_msgs::JointState>(m);
          if (js && JointsToSample(*js, m.time, out)) return true;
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
        // The record time is the second clock a sensor's stamps are checked
        // against (StreamClock).
        if (const auto scan = Instantiate<sensor_msgs::LaserScan>(m)) {
          double stamp = Stamp(scan->header.stamp, m.time);
          converted = InTimeOrder(s, stamp, m.time.toSec()) && ScanToFrame(*scan, stamp, s, out.frame);
        } else if (const auto image = Instantiate<sensor_msgs::Image>(m)) {
          double stamp = Stamp(image->header.stamp, m.time);
          converted = InTimeOrder(s, stamp, m.time.toSec()) && ImageToFrame(*image, stamp, s, out.frame);
        } else {
          ++stats_.sensors[s].messages;
          CountSkip(s, "unsupported message type " + m.datatype);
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
    source_->Scan({"/tf_static"}, [&](const BagMessage& m) {
      const auto msg = Instantiate<tf2_msgs::TFMessage>(m);
      if (!msg) return true;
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
      return true;
    });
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
    bool added = false;
    source_->Scan({topic}, [&](const BagMessage& m) {
      const auto scan = Instantiate<sensor_msgs::LaserScan>(m);
      if (!scan || !(scan->angle_increment > 0) || scan->ranges.empty()) return true;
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
      if (!Usable(sensor, topic, "LaserScan")) return true;
      Add(sensor, topic);
      added = true;
      return false;
    });
    if (!added) ++stats_.ignored_topics[topic + " (no usable LaserScan" + Reason(topic) + ")"];
  }

  void DiscoverCamera(const std::string& topic, const robot::Model* model) {
    const std::string info_topic = Namespace(topic) + "/camera_info";
    bool added = false;
    source_->Scan({info_topic}, [&](const BagMessage& m) {
      const auto info = Instantiate<sensor_msgs::CameraInfo>(m);
      if (!info || info->K[0] <= 0 || info->K[4] <= 0 || info->width == 0) return true;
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
      if (!Usable(sensor, info_topic, "CameraInfo")) return true;
      camera_info_topics_.insert(info_topic);
      Add(sensor, topic);
      added = true;
      return false;
    });
    if (!added) ++stats_.ignored_topics[topic + " (no usable CameraInfo on " + info_topic + Reason(info_topic) + ")"];
  }

  bool ScanToFrame(const sensor_msgs::LaserScan& scan, double stamp_s, int s, DepthFrame& frame) {
    frame.sensor = s;
    frame.stamp_s = stamp_s;
    frame.width = static_cast<int>(scan.ranges.size());
    frame.height = 1;
    frame.values.assign(scan.ranges.begin(), scan.ranges.end());
    return true;
  }

  bool ImageToFrame(const sensor_msgs::Image& image, double stamp_s, int s, DepthFrame& frame) {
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
    frame.stamp_s = stamp_s;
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
    double stamp = Stamp(js.header.stamp, bag_time);
    if (!InTimeOrder(-1, stamp, bag_time.toSec())) return false;
    if (js.name.size() != js.position.size()) {
      ++s.skipped["names and positions differ in length"];
      return false;
    }
    for (double p : js.position) {
      if (!JointValueOk(p)) return false;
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
  std::unique_ptr<BagSource> source_;
  BagMessage message_;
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
