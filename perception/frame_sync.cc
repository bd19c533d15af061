#include "perception/frame_sync.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

namespace vigil::perception {

FrameSync::FrameSync(const robot::Model& model, bool has_joint_states, double max_joint_gap_s, Process process,
                     size_t max_pending)
    : model_(model),
      has_joint_states_(has_joint_states),
      max_joint_gap_s_(max_joint_gap_s),
      process_(std::move(process)),
      max_pending_(max_pending),
      track_(model),
      q_joints_(model.home),
      dof_stamp_(model.num_dofs(), -std::numeric_limits<double>::infinity()) {}

void FrameSync::Add(RecordedMessage& message) {
  if (message.kind == RecordedMessage::Kind::kJointState) {
    const double stamp = message.joints.stamp_s;
    const auto latest = track_.Latest();
    // (Readers deliver each stream in time order; several joint-state
    // streams merged may not be: an older message must not overwrite newer
    // values.)
    if (!std::isfinite(stamp) || (latest && stamp < latest->first)) {
      ++out_of_order_joint_states_;
      Flush(false);
      return;
    }
    bool any = false;
    for (size_t i = 0; i < message.joints.names.size(); ++i) {
      const std::string& name = message.joints.names[i];
      const int d = model_.FindDof(name);
      if (d < 0) {
        if (const int h = model_.FindHeldJoint(name); h >= 0) {
          // Held: not moved, but a held joint that moves in the recording
          // makes the model wrong there (reported).
          double& moved = held_motion_[name];
          moved = std::max(moved, std::abs(message.joints.positions[i] - model_.held_joints[h].value));
        } else {
          ++unknown_joints_[name];
        }
        continue;
      }
      q_joints_[d] = message.joints.positions[i];
      dof_stamp_[d] = stamp;
      any = true;
    }
    // A joint state that names none of the robot's joints places nothing
    // (a misspelt header would otherwise hold the robot at home).
    if (any) track_.Add(stamp, q_joints_);
  } else {
    pending_.push_back(std::move(message.frame));
  }
  Flush(false);
}

void FrameSync::Finish() { Flush(true); }

std::vector<bool> FrameSync::dof_seen() const {
  std::vector<bool> seen(dof_stamp_.size());
  for (size_t d = 0; d < seen.size(); ++d) seen[d] = std::isfinite(dof_stamp_[d]);
  return seen;
}

void FrameSync::Flush(bool all) {
  std::stable_sort(pending_.begin(), pending_.end(),
                   [](const DepthFrame& a, const DepthFrame& b) { return a.stamp_s < b.stamp_s; });
  while (!pending_.empty()) {
    const double stamp = pending_.front().stamp_s;
    // Until a joint state after its stamp arrives, a frame waits: more
    // joint states of its own stamp (another driver's joints) may follow.
    const auto latest = track_.Latest();
    const bool may_change = !latest || stamp >= latest->first;
    if (may_change && !all && pending_.size() <= max_pending_) break;
    bool jump = false;
    bool held = false;
    std::optional<Eigen::VectorXd> q = track_.At(stamp, &jump);
    if (!q) {
      q = track_.Nearest(stamp);
      if (!q) q = model_.home;
      held = true;
    }
    DepthFrame frame = std::move(pending_.front());
    pending_.pop_front();
    // (With no usable joint state at all, in a recording that has a
    // joint-state stream, no frame is placed: not at the home posture.)
    if (has_joint_states_ && track_.TimeToNearestSample(stamp) > max_joint_gap_s_) {
      ++unplaced_frames_[frame.sensor];
      continue;
    }
    // Every joint a joint state has given must be that fresh too: a driver
    // that stopped (the base's, a second arm's) would leave its joints at
    // their last values while the others move on.
    bool stale = false;
    for (int d = 0; d < model_.num_dofs(); ++d) {
      stale |= std::isfinite(dof_stamp_[d]) && stamp - dof_stamp_[d] > max_joint_gap_s_;
    }
    if (stale) {
      ++unplaced_frames_[frame.sensor];
      ++stale_joint_frames_;
      continue;
    }
    held_frames_ += held;
    jump_frames_ += jump;
    process_(std::move(frame), *q);
  }
}

}  // namespace vigil::perception
