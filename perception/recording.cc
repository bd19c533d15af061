#include "perception/recording.h"

#include <cmath>

#include "perception/readers.h"
#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::perception {

namespace fs = std::filesystem;

void RecordingReader::CountSkip(int sensor, const std::string& reason) {
  ++stats_.sensors[sensor].skipped[reason];
}

void RecordingReader::CountJointState(double stamp_s) {
  StreamStats& s = stats_.joint_states;
  if (s.frames == 0) s.first_stamp_s = stamp_s;
  ++s.frames;
  s.last_stamp_s = stamp_s;
}

bool RecordingReader::InTimeOrder(StreamStats& s, double stamp_s) {
  ++s.messages;
  if (stamp_s < s.latest_stamp_s) {
    ++s.skipped["time went backwards"];
    return false;
  }
  s.latest_stamp_s = stamp_s;
  return true;
}

bool RecordingReader::Accept(DepthFrame& frame) {
  VIGIL_DEMAND(frame.sensor >= 0 && frame.sensor < static_cast<int>(rig().sensors.size()),
               "readers deliver frames of known sensors");
  if (stats_.sensors.size() < rig().sensors.size()) stats_.sensors.resize(rig().sensors.size());
  const Sensor& sensor = rig().sensors[frame.sensor];
  StreamStats& s = stats_.sensors[frame.sensor];
  if (frame.width != sensor.width() || frame.height != sensor.height() ||
      static_cast<int>(frame.values.size()) != frame.width * frame.height) {
    ++s.skipped["size contradicts the intrinsics"];
    return false;
  }
  if (!std::isfinite(frame.stamp_s)) {
    ++s.skipped["bad timestamp"];
    return false;
  }
  for (float& v : frame.values) {
    if (!std::isfinite(v)) {
      ++s.nan_or_inf;
      v = kNoReturn;
    } else if (v == 0.0f) {
      ++s.zero;
      v = kNoReturn;
    } else if (v < 0.0f) {
      ++s.negative;
      v = kNoReturn;
    } else if (sensor.IsBlocked(v)) {
      // Kept: a reading nearer than min_range blocks its ray (the
      // self-filter labels it kBlocked unless the robot explains it).
      ++s.below_min_range;
    } else if (!sensor.IsReturn(v)) {
      ++s.out_of_range;
      v = kNoReturn;
    } else {
      if (s.valid_rays == 0 || v < s.min_value) s.min_value = v;
      if (s.valid_rays == 0 || v > s.max_value) s.max_value = v;
      s.sum_value += v;
      ++s.valid_rays;
    }
  }
  s.rays += frame.num_rays();
  if (s.frames == 0) s.first_stamp_s = frame.stamp_s;
  s.last_stamp_s = frame.stamp_s;
  ++s.frames;
  return true;
}

std::unique_ptr<RecordingReader> OpenRecording(const fs::path& path, const robot::Model* model,
                                               const RecordingOptions& options) {
  if (!fs::exists(path)) throw InputError(path.string() + ": recording not found");
  if (fs::is_directory(path)) {
    if (!fs::exists(path / "manifest.yaml")) {
      throw InputError(path.string() + ": a recording folder needs a manifest.yaml");
    }
    return OpenFolderRecording(path, model);
  }
  RequireRegularFile(path);  // not a FIFO or device: they would hang or stream forever
  const std::string ext = path.extension().string();
  if (ext == ".bag") return OpenBagRecording(path, model, options);
  if (ext == ".pcd") return OpenPcdRecording(path, model, options);
  throw InputError(path.string() + ": unknown recording format (expected a .bag, a .pcd, or a "
                   "folder with manifest.yaml)");
}

PinholeIntrinsics FitIntrinsics(const std::vector<Eigen::Vector3f>& points, int width, int height,
                                const std::string& what) {
  // Normal equations of u = fx·a + cx with a = x/z, and of v = fy·b + cy.
  double n = 0, sa = 0, sb = 0, saa = 0, sbb = 0, su = 0, sv = 0, sau = 0, sbv = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3f& p = points[v * width + u];
      if (!p.allFinite() || !(p.z() > 0)) continue;
      const double a = p.x() / p.z(), b = p.y() / p.z();
      n += 1;
      sa += a;
      sb += b;
      saa += a * a;
      sbb += b * b;
      su += u;
      sv += v;
      sau += a * u;
      sbv += b * v;
    }
  }
  if (n < 100) {
    throw InputError(what + ": only " + std::to_string(static_cast<long>(n)) +
                     " valid points, too few to fit camera intrinsics");
  }
  PinholeIntrinsics k;
  k.width = width;
  k.height = height;
  k.depth_scale = 1.0;
  k.fx = (n * sau - sa * su) / (n * saa - sa * sa);
  k.cx = (su - k.fx * sa) / n;
  k.fy = (n * sbv - sb * sv) / (n * sbb - sb * sb);
  k.cy = (sv - k.fy * sb) / n;
  double worst = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3f& p = points[v * width + u];
      if (!p.allFinite() || !(p.z() > 0)) continue;
      worst = std::max({worst, std::abs(k.fx * p.x() / p.z() + k.cx - u),
                        std::abs(k.fy * p.y() / p.z() + k.cy - v)});
    }
  }
  if (!(k.fx > 0 && k.fy > 0) || worst > 0.5) {
    throw InputError(what + ": the points do not fit a pinhole camera (worst residual " +
                     std::to_string(worst) + " px); give the intrinsics in a sensor config");
  }
  return k;
}

}  // namespace vigil::perception
