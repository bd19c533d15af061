#pragma once
// Writes small ROS 1 bags for the reader tests (bag_writer.cc is C++17,
// like the reader, because of ROS 1's message headers).

#include <string>
#include <vector>

namespace vigil::testing {

/// A bag with a 4×3 depth camera (/camera/depth/image_raw, 16UC1 mm, its
/// CameraInfo, optical frame "camera_optical" under "base_link" in
/// /tf_static), JointState on /joint_states, and these messages in order:
///   t=1.0 image, depth 1000 mm everywhere but one 0 pixel
///   t=1.1 joints
///   t=1.2 image 32FC1: 2.0 m, one NaN
///   t=1.3 image encoded 8UC1 (unsupported)
///   t=1.4 image 5×3 (contradicts the 4×3 CameraInfo)
///   t=1.45 image stamped 1.15, before the last delivered (time backwards)
///   t=1.5 image, big-endian 16UC1, 1500 mm
///   t=1.6 message on /chatter (a topic no sensor reads)
void WriteTestBag(const std::string& path);

/// Bags that are each wrong in one way, for the bad-input corpus.
enum class BadBag {
  kNanTranslation,    ///< /tf_static translation x = NaN
  kHugeTranslation,   ///< /tf_static translation x = 1e30
  kZeroQuaternion,    ///< /tf_static rotation (0, 0, 0, 0)
  kNanFocalLength,    ///< CameraInfo fx = NaN
  kScanOfManyTurns,   ///< a LaserScan spanning 4.8 turns
  kRangeMinAboveMax,  ///< a LaserScan with range_min > range_max
  kCollidingTopics,   ///< /a/scan and /a_scan (both sensor a_scan)
};
void WriteBadBag(const std::string& path, BadBag kind);

/// A laser on /scan (100 beams; message k's beam i reads 1 + 0.01 k +
/// 1e-4 i m, so each message's bytes are unique) mounted by /tf_static,
/// `messages` of them at 10 Hz: message k is recorded at 1 + 0.1 k s.
struct ScanBag {
  int messages = 50;
  int jump_at = -1;       ///< From this message on, header stamps are off by jump_s.
  double jump_s = 0.0;
  int stall_from = -1;    ///< Messages [stall_from, stall_to) are recorded at
  int stall_to = -1;      ///< message stall_to's record time (a delay burst).
  std::string compression = "none";  ///< or "bz2", "lz4"
  int chunk_bytes = 768 * 1024;
  /// With JointState on /joint_states (base_x = 0.01 k) recorded with each
  /// scan, stamped on the scans' clock minus scan_clock_ahead_s.
  bool joints = false;
  double scan_clock_ahead_s = 0.0;
  double scan_clock_rate = 1.0;  ///< The scans' stamps advance this much faster.
};
void WriteScanBag(const std::string& path, const ScanBag& spec);
/// Message k's ranges, as WriteScanBag writes them.
std::vector<float> ScanBagRanges(int k);

}  // namespace vigil::testing
