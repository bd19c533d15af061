#include "perception/frame_sync.h"

#include <algorithm>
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
      dof_seen_(model.num_dofs(), false) {}

void FrameSync::Add(RecordedMessage& message) {
  if (message.kind == RecordedMessage::Kind::kJointState) {
    bool any = false;
    for (size_t i = 0; i < message.joints.names.size(); ++i) {
      const int d = model_.FindDof(message.joints.names[i]);
      if (d < 0 && model_.FindHeldJoint(message.joints.names[i]) >= 0) continue;  // held: ignored
      if (d < 0) {
        ++unknown_joints_[message.joints.names[i]];
      } else {
        q_joints_[d] = message.joints.positions[i];
        dof_seen_[d] = true;
        any = true;
      }
    }
    // A joint state that names none of the robot's joints places nothing
    // (a misspelt header would otherwise hold the robot at home).
    if (any) track_.Add(message.joints.stamp_s, q_joints_);
  } else {
    pending_.push_back(std::move(message.frame));
  }
  Flush(false);
}

void FrameSync::Finish() { Flush(true); }

void FrameSync::Flush(bool all) {
  std::stable_sort(pending_.begin(), pending_.end(),
                   [](const DepthFrame& a, const DepthFrame& b) { return a.stamp_s < b.stamp_s; });
  while (!pending_.empty()) {
    const double stamp = pending_.front().stamp_s;
    bool held = false;
    bool jump = false;
    std::optional<Eigen::VectorXd> q = track_.At(stamp, &jump);
    if (!q) {
      const auto latest = track_.Latest();
      const bool later = !latest || stamp > latest->first;  // a joint state may still come
      if (later && !all && pending_.size() <= max_pending_) break;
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
    held_frames_ += held;
    jump_frames_ += jump;
    process_(std::move(frame), *q);
  }
}

}  // namespace vigil::perception
