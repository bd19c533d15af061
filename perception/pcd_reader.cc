// Organised PCD clouds (read with PCL) as depth frames.

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "perception/readers.h"
#include "perception/sensor_yaml.h"
#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::perception {

namespace fs = std::filesystem;

namespace {

// PCL prints its own complaints on stderr; Vigil reports one InputError line
// instead, so quiet PCL while a file loads.
class QuietPcl {
 public:
  QuietPcl() : level_(pcl::console::getVerbosityLevel()) {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() { pcl::console::setVerbosityLevel(level_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL level_;
};

// PCL reads binary data past the end of a truncated file (it crashed on a
// cut-off binary_compressed cloud), so check the sizes its header promises.
void CheckComplete(const fs::path& file) {
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 header;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_index = 0;
  RequireRegularFile(file);
  {
    // PCL's readHeader sizes its buffer from WIDTH × HEIGHT (or POINTS)
    // before anything checks them: cap the counts the header states first
    // (its first lines, text in every PCD encoding).
    // The same for the bytes per point, from the SIZE and COUNT lines.
    std::ifstream in(file, std::ios::binary);
    std::string line;
    std::vector<double> sizes, counts;
    double points = 0;
    for (int n = 0; n < 16 && std::getline(in, line); ++n) {
      std::istringstream words(line);
      std::string key;
      words >> key;
      if (key == "DATA") break;
      if (key == "SIZE" || key == "COUNT") {
        std::vector<double>& values = key == "SIZE" ? sizes : counts;
        values.clear();
        for (double v; words >> v;) values.push_back(v);
        for (const double v : values) {
          if (!(v >= 1 && v <= (key == "SIZE" ? 8 : 1e6))) {
            throw InputError(file.string() + ": cannot read the PCD file (bad " + key + " line: " + FormatNumber(v) +
                             ")");
          }
        }
        continue;
      }
      if (key != "WIDTH" && key != "HEIGHT" && key != "POINTS") continue;
      double count = 0;
      std::string rest;
      if (!(words >> count) || !(count >= 0) || (words >> rest)) {
        throw InputError(file.string() + ": cannot read the PCD file (bad " + key + " line)");
      }
      RequireWithinLimit(count, Limits().image_pixels, "image_pixels", "points (" + key + ")", file.string());
      points = std::max(points, count);
    }
    double point_bytes = 0;
    for (size_t i = 0; i < sizes.size(); ++i) point_bytes += sizes[i] * (i < counts.size() ? counts[i] : 1);
    RequireWithinLimit(point_bytes * points, static_cast<double>(Limits().message_bytes), "message_bytes",
                       "bytes of point data (SIZE × COUNT × points)", file.string());
  }
  if (reader.readHeader(file.string(), header, origin, orientation, version, data_type, data_index) < 0) {
    throw InputError(file.string() + ": cannot read the PCD file (bad header)");
  }
  const std::uintmax_t size = fs::file_size(file);
  const std::uintmax_t points = static_cast<std::uintmax_t>(header.width) * header.height;
  if (points == 0) throw InputError(file.string() + ": cannot read the PCD file (no points in its header)");
  int x = 0, y = 0, z = 0;
  for (const pcl::PCLPointField& field : header.fields) {
    x += field.name == "x";
    y += field.name == "y";
    z += field.name == "z";
  }
  if (x > 1 || y > 1 || z > 1) {
    throw InputError(file.string() + ": cannot read the PCD file (its FIELDS name x, y or z twice)");
  }
  if (x + y + z != 3) throw InputError(file.string() + ": cannot read the PCD file (it has no x, y, z fields)");
  for (const pcl::PCLPointField& field : header.fields) {
    // PCL copies each field by its offset and size without checking that
    // they fit the point (a fuzzed SIZE line read past the buffer).
    const std::uint64_t bytes = static_cast<std::uint64_t>(pcl::getFieldSize(field.datatype)) * field.count;
    if (bytes == 0 || field.offset + bytes > header.point_step) {
      throw InputError(file.string() + ": cannot read the PCD file (its field '" + field.name +
                       "' does not fit its SIZE and COUNT lines)");
    }
    if ((field.name == "x" || field.name == "y" || field.name == "z") &&
        (field.datatype != pcl::PCLPointField::FLOAT32 || field.count != 1)) {
      throw InputError(file.string() + ": cannot read the PCD file (its field '" + field.name +
                       "' is not one 4-byte float: SIZE 4, TYPE F, COUNT 1)");
    }
  }
  if (data_type == 1 && data_index + points * header.point_step > size) {
    throw InputError(file.string() + ": truncated: the header promises " + std::to_string(points) +
                     " points, the file holds fewer");
  }
  if (data_type == 2) {
    std::ifstream in(file, std::ios::binary);
    in.seekg(data_index);
    std::uint32_t compressed = 0, uncompressed = 0;
    in.read(reinterpret_cast<char*>(&compressed), 4);
    in.read(reinterpret_cast<char*>(&uncompressed), 4);
    if (!in || data_index + 8 + static_cast<std::uintmax_t>(compressed) > size ||
        uncompressed != points * header.point_step) {
      throw InputError(file.string() + ": truncated or corrupt compressed point data");
    }
  }
}

class PcdReader : public RecordingReader {
 public:
  PcdReader(const fs::path& file, const robot::Model* model, const RecordingOptions& options) {
    const QuietPcl quiet;
    CheckComplete(file);
    // Read as PCL's raw cloud and converted here: PCL converts without
    // checking that the data it read holds every point of the header (a
    // fuzzed header made it copy past the buffer).
    pcl::PCLPointCloud2 raw;
    if (pcl::io::loadPCDFile(file.string(), raw) < 0) {
      throw InputError(file.string() + ": cannot read the PCD file (missing fields, truncated or corrupt)");
    }
    const std::uint64_t need = static_cast<std::uint64_t>(raw.height) * raw.row_step;
    if (raw.row_step < static_cast<std::uint64_t>(raw.width) * raw.point_step || raw.data.size() < need) {
      throw InputError(file.string() + ": cannot read the PCD file (its data holds fewer points than its header states)");
    }
    pcl::PointCloud<pcl::PointXYZ> cloud;
    pcl::fromPCLPointCloud2(raw, cloud);
    if (cloud.empty()) {
      throw InputError(file.string() + ": cannot read the PCD file (missing fields, truncated or corrupt)");
    }
    if (cloud.height <= 1) {
      throw InputError(file.string() + ": not an organised cloud (height " +
                       std::to_string(cloud.height) + "); Vigil reads organised clouds as depth images");
    }
    const int width = static_cast<int>(cloud.width), height = static_cast<int>(cloud.height);
    std::vector<Eigen::Vector3f> points(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) points[i] = cloud[i].getVector3fMap();

    if (!options.sensor_config.empty()) {
      const YamlReader yaml(options.sensor_config);
      rig_ = ReadSensorRig(yaml, yaml.Required(yaml.Load(), "sensors"), model);
      if (rig_.sensors.size() != 1 || rig_.sensors[0].type != SensorType::kDepthCamera) {
        throw InputError(options.sensor_config.string() + ": a PCD recording takes one depth_camera");
      }
    } else {
      Sensor sensor;
      sensor.name = file.stem().string();
      sensor.type = SensorType::kDepthCamera;
      sensor.camera = FitIntrinsics(points, width, height, file.string());
      // Permissive limits: the cloud is what it is.
      sensor.min_range = 1e-3;
      sensor.max_range = 1e3;
      rig_.sensors.push_back(sensor);
    }
    stats_.sensors.resize(1);
    frame_.sensor = 0;
    frame_.stamp_s = cloud.header.stamp * 1e-6;  // PCL stamps are microseconds
    frame_.width = width;
    frame_.height = height;
    frame_.values.resize(points.size());
    // The depth of each pixel is its point's z in the camera frame.
    for (size_t i = 0; i < points.size(); ++i) frame_.values[i] = points[i].z();
  }

  const SensorRig& rig() const override { return rig_; }
  std::string format() const override { return "pcd"; }

  bool Next(RecordedMessage& out) override {
    if (done_) return false;
    done_ = true;
    out.kind = RecordedMessage::Kind::kFrame;
    out.frame = std::move(frame_);
    return InTimeOrder(0, out.frame.stamp_s) && Accept(out.frame);
  }

 private:
  SensorRig rig_;
  DepthFrame frame_;
  bool done_ = false;
};

}  // namespace

std::unique_ptr<RecordingReader> OpenPcdRecording(const fs::path& file, const robot::Model* model,
                                                  const RecordingOptions& options) {
  try {
    return std::make_unique<PcdReader>(file, model, options);
  } catch (const InputError&) {
    throw;
  } catch (const std::bad_alloc&) {
    // A header whose SIZE or COUNT sizes PCL's buffers beyond memory.
    throw InputError(file.string() + ": cannot read the PCD file (its header's sizes exceed memory)");
  } catch (const std::exception& e) {
    throw InputError(file.string() + ": cannot read the PCD file (" + e.what() + ")");
  }
}

}  // namespace vigil::perception
