#pragma once
/// @file
/// The joint state at any time of a recording: frames are filtered and
/// placed with the joint state interpolated at their own stamps, not with
/// the latest one (a frame and a joint state of equal stamps: that joint
/// state). Linear in every joint between the two samples around the time;
/// continuous joints (no limits) take the shorter way round.

#include <deque>
#include <optional>
#include <utility>

#include <Eigen/Core>

#include "robot/model.h"

namespace vigil::perception {

class JointTrack {
 public:
  /// @param keep_s samples older than the newest by more than this are dropped.
  explicit JointTrack(const robot::Model& model, double keep_s = 5.0);

  /// Adds the joint state q at stamp_s (stamps must not go back: an older
  /// sample is ignored and false returned).
  bool Add(double stamp_s, const Eigen::VectorXd& q);

  /// The joint state at t_s: interpolated between the samples around it,
  /// or the sample at t_s; nullopt when t_s lies after the newest sample
  /// (wait for the next one) or before the oldest kept. A joint whose two
  /// samples around t_s are further apart than it can move in their
  /// interval (over kJumpSlack · v_max · Δt + kJumpFloor) takes the nearer
  /// sample's value instead, and *jump is set: a sparse or jumping
  /// joint-state stream. The other joints interpolate.
  std::optional<Eigen::VectorXd> At(double t_s, bool* jump = nullptr) const;

  /// The factor over the velocity limits beyond which two samples are a jump.
  static constexpr double kJumpSlack = 1.5;
  /// Below this change [rad or m] two samples are never a jump (encoder
  /// noise on a joint with a low velocity limit, stamps a nanosecond apart).
  static constexpr double kJumpFloor = 0.005;

  /// The kept sample nearest in time to t_s (the oldest before it, the
  /// newest after it), for a frame the samples do not bracket; nullopt
  /// before the first sample.
  std::optional<Eigen::VectorXd> Nearest(double t_s) const;

  /// How far t_s lies in time from the nearest kept sample (infinity
  /// before the first): how far the joint state At or Nearest gives for it
  /// may be from the truth, in time.
  double TimeToNearestSample(double t_s) const;

  /// The newest sample (nullopt before the first).
  std::optional<std::pair<double, Eigen::VectorXd>> Latest() const;

 private:
  const robot::Model& model_;
  double keep_s_;
  std::deque<std::pair<double, Eigen::VectorXd>> samples_;
};

}  // namespace vigil::perception
