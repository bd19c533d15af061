#pragma once
/// @file
/// Pairs a recording's frames with the robot's joint state at their stamps:
/// the one rule `vigil monitor`, `vigil replay` and `vigil filter` share.
///
/// Frames wait for a joint state after their stamp and are delivered with
/// the joint state interpolated at their stamp (JointTrack). On equal stamps
/// the joint state applies to the frame, whichever of the two was read
/// first: a frame is not delivered until a joint state later than its stamp
/// has arrived (joint states of its own stamp may come in several messages).
/// Frames the joint states do not bracket (before the first or the oldest
/// kept, after the last, or while more than `max_pending` wait) take the
/// nearest one in time and are counted as held. A frame with no joint state
/// within `max_joint_gap_s` of its stamp is not delivered at all, in a
/// recording that has joint states: the robot may have moved since, and the
/// self-filter would erase whatever stands where the robot was; nor is one
/// for which some joint's last value is older than that (a driver that
/// stopped while the others go on). Without a
/// joint-state stream the robot is at home. Between two joint states that
/// imply motion beyond the velocity limits, the nearer one in time is used
/// (counted): they do not describe a motion to interpolate along.

#include <deque>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "perception/joint_track.h"
#include "perception/recording.h"
#include "robot/model.h"

namespace vigil::perception {

class FrameSync {
 public:
  /// Called for each frame, in stamp order, with its configuration.
  using Process = std::function<void(DepthFrame frame, const Eigen::VectorXd& q)>;

  FrameSync(const robot::Model& model, bool has_joint_states, double max_joint_gap_s, Process process,
            size_t max_pending = 64);

  /// Takes one message of the recording (its frame is moved from).
  void Add(RecordedMessage& message);
  /// Delivers every frame still waiting (the latest joint state for the rest).
  void Finish();

  long held_frames() const { return held_frames_; }
  /// Frames between two joint states further apart than the robot can move
  /// in their interval: the nearer joint state was used (JointTrack::At).
  long jump_frames() const { return jump_frames_; }
  /// Per sensor: frames not delivered for want of a joint state near them.
  const std::map<int, long>& unplaced_frames() const { return unplaced_frames_; }
  /// Joint-state names that are neither dofs nor held joints, with counts.
  const std::map<std::string, long>& unknown_joints() const { return unknown_joints_; }
  /// Per dof: whether any joint state gave it.
  std::vector<bool> dof_seen() const;
  /// Of the unplaced frames, those for which some joint's value was older
  /// than max_joint_gap_s.
  long stale_joint_frames() const { return stale_joint_frames_; }
  /// Joint states older than one already taken (several streams merged).
  long out_of_order_joint_states() const { return out_of_order_joint_states_; }
  /// Per held joint named in the joint states: the largest difference
  /// between a recorded value and the value the model holds it at.
  const std::map<std::string, double>& held_motion() const { return held_motion_; }

 private:
  void Flush(bool all);

  const robot::Model& model_;
  bool has_joint_states_;
  double max_joint_gap_s_;
  Process process_;
  size_t max_pending_;
  JointTrack track_;
  std::deque<DepthFrame> pending_;
  Eigen::VectorXd q_joints_;
  long held_frames_ = 0;
  long jump_frames_ = 0;
  long stale_joint_frames_ = 0;
  long out_of_order_joint_states_ = 0;
  std::map<std::string, double> held_motion_;
  std::map<int, long> unplaced_frames_;
  std::map<std::string, long> unknown_joints_;
  std::vector<double> dof_stamp_;  ///< Per dof: the stamp of its latest value (-inf: none yet).
};

}  // namespace vigil::perception
