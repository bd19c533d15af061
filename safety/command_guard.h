#pragma once
/// @file
/// The last line of defence between any controller and the robot: every
/// command passes through SafeVelocity before it is sent, whatever produced
/// it (an optimal solve, the previous plan, braking, a baseline). It keeps
/// each joint within its velocity limit, within a_max·Ts of the previous
/// command, and slow enough to stop at a_max before its position limit; it
/// replaces NaN by braking. And PlatformCommand turns the base's world-frame
/// joint velocities into the platform's own frame (eq. 24).

#include <string>

#include <Eigen/Core>

#include "robot/model.h"

namespace vigil::safety {

struct GuardReport {
  bool clamped = false;     ///< Some joint was moved by more than 1e-9.
  bool non_finite = false;  ///< The request held NaN or ±inf (replaced by braking).
  /// No velocity met every limit at once (a state already past a limit, or
  /// moving faster than v_max): the acceleration limit won, and each joint
  /// got the value nearest to its other limits.
  bool infeasible_state = false;
  std::string what;  ///< The first joint and limit that acted, for reports.
};

/// The velocity to command for the next Ts, as close to `requested` as the
/// limits allow, joint by joint:
///  - |v| ≤ v_max;
///  - |v − v_prev| ≤ a_max·Ts (v_prev: the command in force, i.e. the
///    measured velocity of a kinematically controlled robot);
///  - after this step, braking at a_max·Ts per step stops the joint inside
///    [q_min, q_max]: Ts·Σ_j max(|v| − j·a_max·Ts, 0) ≤ room to the limit.
/// Non-finite requests (or a non-finite q) brake.
Eigen::VectorXd SafeVelocity(const robot::Model& model, const Eigen::VectorXd& q,
                             const Eigen::VectorXd& v_prev, const Eigen::VectorXd& requested,
                             double Ts, GuardReport* report = nullptr);
/// The same into `v` (sized n; no allocation once it is, unless the report
/// names a clamped joint). Joint i's command depends on joint i's entries
/// only, so `v` may be `requested` itself.
void SafeVelocity(const robot::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                  const Eigen::Ref<const Eigen::VectorXd>& requested, double Ts, Eigen::VectorXd& v,
                  GuardReport* report = nullptr);

/// Braking at a_max: every joint's speed shrinks by a_max·Ts towards zero
/// (and the position rule above still holds).
Eigen::VectorXd BrakingVelocity(const robot::Model& model, const Eigen::VectorXd& q,
                                const Eigen::VectorXd& v_prev, double Ts,
                                GuardReport* report = nullptr);

/// The platform's command in its own frame (eq. 24): v_x, v_y from the
/// prismatic base joints' world-frame v1, v2 rotated by −q3, and ω = v3.
struct PlatformVelocity {
  double vx = 0, vy = 0, omega = 0;
};
PlatformVelocity PlatformCommand(double yaw, double v1, double v2, double v3);

}  // namespace vigil::safety
