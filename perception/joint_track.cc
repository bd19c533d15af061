#include "perception/joint_track.h"

#include <algorithm>
#include <limits>

#include <cmath>
#include <numbers>

namespace vigil::perception {

JointTrack::JointTrack(const robot::Model& model, double keep_s) : model_(model), keep_s_(keep_s) {}

bool JointTrack::Add(double stamp_s, const Eigen::VectorXd& q) {
  if (!std::isfinite(stamp_s) || q.size() != model_.num_dofs()) return false;
  if (!samples_.empty() && stamp_s < samples_.back().first) return false;
  if (!samples_.empty() && stamp_s == samples_.back().first) {
    samples_.back().second = q;  // the later message of one stamp wins
  } else {
    samples_.emplace_back(stamp_s, q);
  }
  while (samples_.size() > 2 && samples_.front().first < stamp_s - keep_s_) samples_.pop_front();
  return true;
}

std::optional<Eigen::VectorXd> JointTrack::At(double t_s, bool* jump) const {
  if (jump) *jump = false;
  if (samples_.empty() || !(t_s >= samples_.front().first) || t_s > samples_.back().first) return std::nullopt;
  // The first sample at or after t_s.
  size_t b = 0;
  while (samples_[b].first < t_s) ++b;
  if (samples_[b].first == t_s || b == 0) return samples_[b].second;
  const auto& [t0, q0] = samples_[b - 1];
  const auto& [t1, q1] = samples_[b];
  const double a = (t_s - t0) / (t1 - t0);
  Eigen::VectorXd q = q0;
  for (int d = 0; d < q.size(); ++d) {
    double delta = q1[d] - q0[d];
    const robot::Dof& dof = model_.dofs[d];
    const bool continuous = dof.type == robot::DofType::kRevolute && !std::isfinite(dof.q_min) && !std::isfinite(dof.q_max);
    if (continuous) delta = std::remainder(delta, 2 * std::numbers::pi);
    // Motion faster than the joint can move is no motion to interpolate
    // along: each sample is true at its stamp only, and the nearer holds.
    // Per joint (the others interpolate), and over a floor of sensor noise.
    if (std::abs(delta) > kJumpSlack * dof.v_max * (t1 - t0) + kJumpFloor) {
      if (jump) *jump = true;
      q[d] = a <= 0.5 ? q0[d] : q0[d] + delta;
      continue;
    }
    q[d] = q0[d] + a * delta;
  }
  return q;
}

double JointTrack::TimeToNearestSample(double t_s) const {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& sample : samples_) best = std::min(best, std::abs(sample.first - t_s));
  return best;
}

std::optional<Eigen::VectorXd> JointTrack::Nearest(double t_s) const {
  if (samples_.empty()) return std::nullopt;
  return t_s < samples_.front().first ? samples_.front().second : samples_.back().second;
}

std::optional<std::pair<double, Eigen::VectorXd>> JointTrack::Latest() const {
  if (samples_.empty()) return std::nullopt;
  return samples_.back();
}

}  // namespace vigil::perception
