#include "control/progress.h"

#include <cmath>
#include <sstream>

#include "robot/errors.h"

namespace vigil::control {

ProgressMonitor::ProgressMonitor(double Ts, const ProgressOptions& options) : Ts_(Ts), options_(options) {
  VIGIL_DEMAND(Ts > 0 && options.after_s >= 0 && options.still_m > 0, "progress monitor needs Ts > 0, still_m > 0");
}

void ProgressMonitor::Reset() {
  window_.clear();
  have_reference_ = false;
  progress_ = Progress{};
}

const Progress& ProgressMonitor::Update(const Eigen::Vector3d& reference_p, const Eigen::Vector3d& ee_p,
                                        const ControlCommand& command, double clearance_m,
                                        const Eigen::Vector3d* previous_reference) {
  if (!have_reference_ && previous_reference && previous_reference->allFinite()) {
    last_reference_ = *previous_reference;
    have_reference_ = true;
  }
  const bool known = ee_p.allFinite();
  Sample sample;
  sample.ee = ee_p;
  sample.error = known ? (reference_p - ee_p).norm() : std::numeric_limits<double>::infinity();
  const bool moves = have_reference_ && (reference_p - last_reference_).norm() > options_.reference_step_m;
  sample.wants_motion = moves || sample.error > options_.error_m;
  if (reference_p.allFinite()) {
    last_reference_ = reference_p;
    have_reference_ = true;
  }
  window_.push_back(sample);
  // ⌈after_s/Ts⌉ + 1 samples: more than after_s, the count of `vigil sim`'s stuck_steps.
  const size_t length = static_cast<size_t>(std::ceil(options_.after_s / Ts_ - 1e-9)) + 1;
  while (window_.size() > length) window_.pop_front();

  bool blocked = window_.size() == length;
  double moved = 0.0;
  for (const Sample& s : window_) {
    blocked = blocked && s.wants_motion;
    if (s.ee.allFinite() && window_.front().ee.allFinite()) moved = std::max(moved, (s.ee - window_.front().ee).norm());
  }
  // Progress: the end-effector moved, or its error shrank.
  const bool gained = std::isfinite(window_.front().error) && window_.back().error < window_.front().error - options_.still_m;
  blocked = blocked && moved < options_.still_m && !gained;
  progress_.blocked = blocked;
  progress_.why.clear();
  if (blocked) {
    std::ostringstream why;
    why << "no progress for " << length * Ts_ << " s: ";
    if (!known) {
      why << "no joint state";
    } else {
      why << "the end-effector moved " << moved << " m and is " << sample.error << " m off its reference; ";
      if (command.is_failsafe()) {
        why << "the shield refuses the proposal (" << command.shield.reason << ")";
      } else if (command.is_fallback()) {
        why << "the controller falls back (" << command.reason << ")";
      } else {
        why << "the controller proposes too little motion";
      }
    }
    if (std::isfinite(clearance_m)) why << "; nearest obstacle " << clearance_m << " m";
    progress_.why = why.str();
  }
  return progress_;
}

}  // namespace vigil::control
