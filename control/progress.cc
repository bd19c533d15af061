#include "control/progress.h"

#include <cmath>
#include <sstream>

#include "robot/errors.h"

namespace vigil::control {

ProgressMonitor::ProgressMonitor(double Ts, const ProgressOptions& options) : Ts_(Ts), options_(options) {
  VIGIL_DEMAND(Ts > 0 && options.after_s >= 0 && options.rest_speed > 0, "progress monitor needs Ts > 0");
}

void ProgressMonitor::Reset() {
  still_steps_ = 0;
  have_reference_ = false;
  progress_ = Progress{};
}

const Progress& ProgressMonitor::Update(const Eigen::Vector3d& reference_p, const Eigen::Vector3d& ee_p,
                                        const ControlCommand& command, double clearance_m) {
  const bool moves = have_reference_ && (reference_p - last_reference_).norm() > options_.reference_step_m;
  const bool off = (reference_p - ee_p).norm() > options_.error_m;
  last_reference_ = reference_p;
  have_reference_ = reference_p.allFinite();
  const bool rest = command.v.size() > 0 && command.v.allFinite() && command.v.cwiseAbs().maxCoeff() < options_.rest_speed;
  still_steps_ = rest && (moves || off) ? still_steps_ + 1 : 0;
  progress_.still_s = still_steps_ * Ts_;
  // More than after_s: the same count of whole steps as `vigil sim`'s stuck_steps.
  progress_.blocked = still_steps_ > static_cast<int>(std::ceil(options_.after_s / Ts_ - 1e-9));
  progress_.why.clear();
  if (progress_.blocked) {
    std::ostringstream why;
    why << "at rest for " << progress_.still_s << " s while the end-effector should move ("
        << (reference_p - ee_p).norm() << " m off its reference): ";
    if (command.is_failsafe()) {
      why << "the shield refuses the proposal (" << command.shield.reason << ")";
    } else if (command.is_fallback()) {
      why << "the controller falls back (" << command.reason << ")";
    } else {
      why << "the controller proposes rest";
    }
    if (std::isfinite(clearance_m)) why << "; nearest obstacle " << clearance_m << " m";
    progress_.why = why.str();
  }
  return progress_;
}

}  // namespace vigil::control
