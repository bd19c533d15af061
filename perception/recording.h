#pragma once
/// @file
/// Recorded input for offline replay. Three formats, one interface that
/// streams messages in file order:
///  - ROS 1 bags (Debian's rosbag_storage): sensor_msgs/Image (16UC1 mm,
///    32FC1 m) with CameraInfo, LaserScan and JointState; extrinsics from a
///    sensor config or /tf_static;
///  - Vigil's folder format: a manifest.yaml of sensors plus per-frame 16-bit
///    PNG or TIFF depth images, laser scans and joint states as CSV, all with
///    timestamps (README.md, "Recording folder format");
///  - organised PCD clouds (PCL), each one depth frame.
///
/// Bad data never crashes a reader. Per-ray problems (NaN, inf, zero depth,
/// negative or out-of-range values) become no-return and are counted; a bad
/// message (wrong size, unsupported encoding, time going backwards, a sensor
/// the configuration lacks) is skipped and counted by reason; a file that
/// cannot be read at all (missing, truncated, corrupt) is an InputError
/// naming it.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "perception/frame.h"
#include "perception/sensor.h"
#include "robot/model.h"

namespace vigil::perception {

/// Joint positions at one time, by name (as recorded).
struct JointStateSample {
  double stamp_s = 0.0;
  std::vector<std::string> names;
  std::vector<double> positions;
};

struct RecordedMessage {
  enum class Kind { kFrame, kJointState };
  Kind kind = Kind::kFrame;
  DepthFrame frame;         ///< kFrame
  JointStateSample joints;  ///< kJointState
};

/// What a reader saw, per sensor and overall.
struct StreamStats {
  long messages = 0;  ///< Read, including skipped ones.
  long frames = 0;    ///< Delivered.
  double first_stamp_s = 0.0;
  double last_stamp_s = 0.0;
  std::map<std::string, long> skipped;  ///< Reason -> count.
  long rays = 0;              ///< In delivered frames.
  long valid_rays = 0;        ///< Returns within range.
  long nan_or_inf = 0;        ///< Rays that were NaN or inf.
  long zero = 0;              ///< Rays that were exactly 0 ("no return" in 16UC1).
  long negative = 0;          ///< Rays below 0.
  long below_min_range = 0;   ///< Positive, nearer than min_range: kept, "blocked".
  long out_of_range = 0;      ///< Finite, beyond max_range: no return.
  double min_value = 0.0, max_value = 0.0, sum_value = 0.0;  ///< Over valid rays [m].
  double latest_stamp_s = -std::numeric_limits<double>::infinity();  ///< Of any message read.

  // The stream's clock (StreamClock): stamps are delivered re-based after a
  // jump, so that a clock that jumps loses no frame and keeps time order.
  long clock_jumps = 0;
  double largest_clock_jump_s = 0.0;  ///< Signed: the largest jump by size.
  double first_clock_jump_at_s = 0.0;  ///< Delivered stamp of the first jump.
  double max_gap_s = 0.0;  ///< Largest step between delivered stamps.
  double median_period_s = 0.0;  ///< Of the steps between delivered stamps.
  /// Bags: the shift that put this sensor's stamps on the joint states'
  /// clock (when the two disagree by more than StreamClock::kJumpS, by the
  /// record time); the largest applied, 0 when none.
  double clock_offset_s = 0.0;
  /// Bags: the first and last record time of the stream's messages, and
  /// their stamps on the stream's own clock (before clock_offset_s).
  double first_record_s = std::numeric_limits<double>::quiet_NaN();
  double last_record_s = std::numeric_limits<double>::quiet_NaN();
  double first_own_stamp_s = 0.0, last_own_stamp_s = 0.0;
};

/// The median of `values` (the upper one of an even count); 0 when empty.
double Median(std::vector<double> values);

/// Detects a stream whose clock jumps and re-bases its stamps (README,
/// "Faults while running"), so that the frames after a jump are kept, in
/// time order, on the stream's earlier timeline:
///  - a step back of more than kJumpS is a jump (a smaller one is a
///    reordered message, which InTimeOrder skips);
///  - with a second clock (a bag's record time), a stamp more than kJumpS
///    ahead of it, beyond the least delay seen, is a jump forward (a stamp
///    late by any amount is a delay: a stalled driver delivers in bursts).
///    After a jump the stamp is the record time plus that least delay;
///  - without one (folders, PCD), a step forward cannot be told from a
///    pause; after a jump back the stamp continues by the median period.
class StreamClock {
 public:
  static constexpr double kJumpS = 1.0;
  /// The stamp to deliver for a message stamped `stamp_s` (finite), seen
  /// at `clock_s` on the second clock (NaN when there is none); counts a
  /// jump in s.
  double Correct(double stamp_s, double clock_s, StreamStats& s);
  /// The median of the last steps between corrected stamps (0 before two).
  double Period() const;
  /// The largest (corrected stamp - record time) seen: the least delay,
  /// negated (0 without a second clock).
  double lead() const { return lead_s_; }
  bool started() const { return started_; }

 private:
  bool started_ = false;
  double last_raw_s_ = 0.0, last_s_ = 0.0;
  double offset_s_ = 0.0;  // added to the raw stamps since the last jump
  double lead_s_ = 0.0;    // the largest (stamp - record time): the least delay
  std::vector<double> steps_;  // the last kSteps positive steps
};

struct RecordingStats {
  std::vector<StreamStats> sensors;  ///< Per rig sensor.
  StreamStats joint_states;
  std::map<std::string, long> ignored_topics;  ///< Bags: topics no sensor reads.
  /// Empty, or one line on what of the file could not be read (a bag cut
  /// off mid-message: where, and what was lost); the rest was delivered.
  std::string damage;
};

class RecordingReader {
 public:
  virtual ~RecordingReader() = default;
  /// The recording's sensors (from its manifest, sensor config or data).
  virtual const SensorRig& rig() const = 0;
  /// The next message; false at the end.
  /// @throws InputError when the file turns out to be unreadable.
  virtual bool Next(RecordedMessage& out) = 0;
  const RecordingStats& stats() const { return stats_; }
  /// "rosbag", "folder" or "pcd".
  virtual std::string format() const = 0;
  /// Whether the recording has a joint-state stream (a folder's
  /// joint_states:, a bag's JointState topic), whether or not any of its
  /// messages turn out usable.
  virtual bool has_joint_states() const { return false; }

 protected:
  /// Counts a message of stream `stream` (a sensor index, or -1 for the
  /// joint states) stamped `stamp_s`, seen at `clock_s` on a second clock
  /// (NaN: none). Re-bases the stamp in place after a clock jump
  /// (StreamClock). False, counted, when the stamp is not finite or older
  /// than a message already read ("time went backwards": reordered).
  bool InTimeOrder(int stream, double& stamp_s, double clock_s = std::numeric_limits<double>::quiet_NaN());
  StreamStats& StatsOf(int stream) { return stream < 0 ? stats_.joint_states : stats_.sensors[stream]; }
  /// Maps a raw frame's rays to metres-or-NaN in place and counts them.
  /// Returns false (and counts why) when the frame must be skipped. The
  /// frame's message must already be counted by InTimeOrder.
  bool Accept(DepthFrame& frame);
  /// Whether a recorded joint value can be used: finite and within
  /// ±kMaxJointValue (m or rad; beyond, the value is corrupt: a base 10 km
  /// out breaks the ray casting's float precision). Counts why not.
  bool JointValueOk(double value);
  static constexpr double kMaxJointValue = 1e4;
  void CountSkip(int sensor, const std::string& reason);
  void CountJointState(double stamp_s);

  RecordingStats stats_;
  std::map<int, StreamClock> clocks_;  // per stream, as InTimeOrder
  std::map<int, std::vector<float>> last_values_;  // per sensor: its last delivered frame's, raw (Accept)
};

struct RecordingOptions {
  /// Sensors (and extrinsics) for formats that do not carry them: a sensor
  /// YAML whose names match bag topics' sensors (see README), or empty.
  std::filesystem::path sensor_config;
};

/// Opens a recording: a .bag file, a folder with manifest.yaml, or a .pcd
/// file. `model` resolves sensor mounts on robot links (may be null: then
/// every mount must be "world").
/// @throws InputError for a missing or unreadable recording.
std::unique_ptr<RecordingReader> OpenRecording(const std::filesystem::path& path,
                                               const robot::Model* model,
                                               const RecordingOptions& options = {});

}  // namespace vigil::perception
