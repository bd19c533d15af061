#include "perception/recording.h"

#include <algorithm>
#include <cmath>
#include <cstring>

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

namespace {
constexpr size_t kSteps = 15;
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

double StreamClock::Period() const { return Median(steps_); }

double StreamClock::Correct(double stamp_s, double clock_s, StreamStats& s) {
  const bool clock = std::isfinite(clock_s);
  if (!started_) {
    started_ = true;
    last_raw_s_ = last_s_ = stamp_s;
    lead_s_ = clock ? stamp_s - clock_s : 0.0;
    return stamp_s;
  }
  double corrected = stamp_s + offset_s_;
  double jump_to = std::numeric_limits<double>::quiet_NaN();  // the corrected stamp after a jump
  if (stamp_s - last_raw_s_ < -kJumpS) {
    // Back: no delivery delay reorders a stream by more than kJumpS.
    jump_to = clock ? clock_s + lead_s_ : last_s_ + std::max(Period(), 1e-6);
  } else if (clock && corrected - clock_s > lead_s_ + kJumpS) {
    // Forward, ahead of the second clock: no delay puts a stamp after its
    // record time. (Late is a delay: a stall delivers frames in a burst.)
    jump_to = clock_s + lead_s_;
  }
  if (std::isfinite(jump_to)) {
    const double by = corrected - jump_to;  // how far the stamps jumped
    if (s.clock_jumps == 0) s.first_clock_jump_at_s = jump_to;
    ++s.clock_jumps;
    if (std::abs(by) > std::abs(s.largest_clock_jump_s)) s.largest_clock_jump_s = by;
    offset_s_ = jump_to - stamp_s;
    corrected = jump_to;
  } else if (clock) {
    lead_s_ = std::max(lead_s_, corrected - clock_s);  // the least delay seen
  }
  last_raw_s_ = stamp_s;
  if (corrected > last_s_) {
    s.max_gap_s = std::max(s.max_gap_s, corrected - last_s_);
    if (steps_.size() == kSteps) steps_.erase(steps_.begin());
    steps_.push_back(corrected - last_s_);
    s.median_period_s = Period();
  }
  last_s_ = std::max(last_s_, corrected);
  return corrected;
}

bool RecordingReader::InTimeOrder(int stream, double& stamp_s, double clock_s) {
  StreamStats& s = StatsOf(stream);
  ++s.messages;
  if (!std::isfinite(stamp_s)) {
    ++s.skipped["bad timestamp"];
    return false;
  }
  StreamClock& clock = clocks_[stream];
  stamp_s = clock.Correct(stamp_s, clock_s, s);
  if (stamp_s < s.latest_stamp_s) {
    ++s.skipped["time went backwards"];
    return false;
  }
  s.latest_stamp_s = stamp_s;
  if (std::isfinite(clock_s)) {
    if (!std::isfinite(s.first_record_s)) {
      s.first_record_s = clock_s;
      s.first_own_stamp_s = stamp_s;
    }
    s.last_record_s = clock_s;
    s.last_own_stamp_s = stamp_s;
    // A sensor whose clock disagrees with the joint states' by more than
    // kJumpS (their least delays, by the record time, differ that much) is
    // delivered on the joint states' clock: frames are placed with the
    // joint states of their own time. (Order is checked on its own stamps.)
    const auto joints = clocks_.find(-1);
    if (stream >= 0 && joints != clocks_.end() && joints->second.started()) {
      const double d = clock.lead() - joints->second.lead();
      if (std::abs(d) > StreamClock::kJumpS) {
        stamp_s -= d;
        if (std::abs(d) > std::abs(s.clock_offset_s)) s.clock_offset_s = -d;
      }
    }
  }
  return true;
}

bool RecordingReader::JointValueOk(double value) {
  if (!std::isfinite(value)) {
    ++stats_.joint_states.skipped["non-finite joint value"];
    return false;
  }
  if (std::abs(value) > kMaxJointValue) {
    ++stats_.joint_states.skipped["joint value beyond ±10000 (m or rad)"];
    return false;
  }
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
  // A frame delivered twice (same stamp, same data, compared whole: a
  // second frame of the same stamp may show what the first did not) is
  // dropped the second time.
  std::vector<float>& last = last_values_[frame.sensor];
  if (s.frames > 0 && frame.stamp_s == s.last_stamp_s && last.size() == frame.values.size() &&
      std::memcmp(last.data(), frame.values.data(), last.size() * sizeof(float)) == 0) {
    ++s.skipped["duplicate frame (same stamp and data as the one before)"];
    return false;
  }
  last = frame.values;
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
