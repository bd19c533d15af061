#include "safety/command_guard.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "robot/errors.h"

namespace vigil::safety {

namespace {

// Distance covered after commanding speed u ≥ 0 for one step, then braking
// by a·Ts per step: Ts·Σ_{j≥0} max(u − j·a·Ts, 0).
double StoppingDistance(double u, double a, double Ts) {
  if (u <= 0) return 0.0;
  const double du = a * Ts;
  const double m = std::floor(u / du);
  return Ts * ((m + 1) * u - du * m * (m + 1) / 2);
}

// The largest speed u ≥ 0 whose stopping distance fits in `room` ≥ 0
// (StoppingDistance is increasing in u).
double MaxSpeedForRoom(double room, double a, double Ts, double u_cap) {
  if (!std::isfinite(room) || StoppingDistance(u_cap, a, Ts) <= room) return u_cap;
  double lo = 0.0, hi = u_cap;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StoppingDistance(mid, a, Ts) <= room ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

Eigen::VectorXd SafeVelocity(const robot::Model& model, const Eigen::VectorXd& q,
                             const Eigen::VectorXd& v_prev, const Eigen::VectorXd& requested,
                             double Ts, GuardReport* report) {
  Eigen::VectorXd v;
  SafeVelocity(model, q, v_prev, requested, Ts, v, report);
  return v;
}

void SafeVelocity(const robot::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                  const Eigen::Ref<const Eigen::VectorXd>& requested, double Ts, Eigen::VectorXd& v,
                  GuardReport* report) {
  const int n = model.num_dofs();
  VIGIL_DEMAND(q.size() == n && v_prev.size() == n && requested.size() == n && Ts > 0,
               "SafeVelocity: q, v_prev and the request sized as the model");
  GuardReport local;
  GuardReport& r = report ? *report : local;
  {
    std::string what = std::move(r.what);  // a fresh report that keeps its storage
    what.clear();
    r = GuardReport{};
    r.what = std::move(what);
  }
  const bool finite = requested.allFinite() && q.allFinite();
  r.non_finite = !finite;
  if (!finite) r.what = "non-finite request: braking";
  // A non-finite previous command cannot be a reference for the acceleration
  // limit; treat it as rest (the only state a guarded loop could be in).
  const bool prev_finite = v_prev.allFinite();
  v.resize(n);
  for (int i = 0; i < n; ++i) {
    const robot::Dof& dof = model.dofs[i];
    const double dv = dof.a_max * Ts;
    const double prev = prev_finite ? v_prev[i] : 0.0;
    const double want = finite ? requested[i] : (prev > 0 ? std::max(prev - dv, 0.0) : std::min(prev + dv, 0.0));
    // Acceleration, then velocity, then the position limits' braking room.
    double lo = prev - dv, hi = prev + dv;
    const double vlo = -dof.v_max, vhi = dof.v_max;
    double plo = -dof.v_max, phi = dof.v_max;
    if (std::isfinite(q[i])) {
      const double room_up = dof.q_max - q[i], room_down = q[i] - dof.q_min;
      phi = room_up >= 0 ? MaxSpeedForRoom(room_up, dof.a_max, Ts, dof.v_max) : room_up / Ts;
      plo = room_down >= 0 ? -MaxSpeedForRoom(room_down, dof.a_max, Ts, dof.v_max) : -room_down / Ts;
    }
    const double other_lo = std::max(vlo, plo), other_hi = std::min(vhi, phi);
    double value;
    if (std::max(lo, other_lo) <= std::min(hi, other_hi)) {
      value = std::clamp(want, std::max(lo, other_lo), std::min(hi, other_hi));
    } else {
      // No value meets every limit: stay within the acceleration limit, as
      // near the others as it allows.
      r.infeasible_state = true;
      const double target = other_lo <= other_hi ? std::clamp(want, other_lo, other_hi)
                                                 : 0.5 * (other_lo + other_hi);
      value = std::clamp(target, lo, hi);
    }
    if (finite && std::abs(value - requested[i]) > 1e-9) {
      if (!r.clamped && r.what.empty()) {
        std::ostringstream what;
        what << "joint " << dof.name << ": " << requested[i] << " limited to " << value;
        r.what = what.str();
      }
      r.clamped = true;
    }
    v[i] = value;
  }
}

Eigen::VectorXd BrakingVelocity(const robot::Model& model, const Eigen::VectorXd& q,
                                const Eigen::VectorXd& v_prev, double Ts, GuardReport* report) {
  // The request is "stop now"; the acceleration limit turns it into braking.
  return SafeVelocity(model, q, v_prev, Eigen::VectorXd::Zero(model.num_dofs()), Ts, report);
}

PlatformVelocity PlatformCommand(double yaw, double v1, double v2, double v3) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * v1 + s * v2, -s * v1 + c * v2, v3};  // eq. (24)
}

}  // namespace vigil::safety
