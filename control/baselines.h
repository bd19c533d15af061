#pragma once
/// @file
/// The two controllers the NMPC is compared with, behind the same
/// interface (control/controller.h) and the same command guard.
///
/// Both track the end-effector reference with resolved-rate control: a task
/// velocity ẋ = K·e + feed-forward, with e the position error and the
/// orientation error 2·vec(q_t ⊗ q⁻¹), mapped to joints by the damped
/// pseudo-inverse of the 6×n geometric Jacobian, and a secondary motion in
/// its null space N = I − J⁺J.
///  - PotentialFieldController (Khatib's artificial potential fields with
///    redundancy): the null space carries the repulsion of every robot
///    sphere from its nearest obstacle sphere, F = η(1/d − 1/ρ0)/d² along
///    the separating direction for d < ρ0, mapped by the sphere's Jacobian
///    transpose, plus a pull towards the home posture.
///  - SeparationMonitoringController (speed and separation monitoring, the
///    paper's [1]): the same tracker with no avoidance, scaled by
///    clamp((d − d_stop)/(d_slow − d_stop), 0, 1) with d the robot's
///    smallest clearance: slows down, then stops, as an obstacle nears.

#include "control/controller.h"

namespace vigil::control {

struct TrackerGains {
  double Ts = 0.1;
  double k_position = 2.0;     ///< [1/s]
  double k_orientation = 2.0;  ///< [1/s]
  double damping = 0.05;       ///< λ of J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹.
  double k_home = 0.5;         ///< Null-space pull towards home [1/s] (arm joints).
};

struct PotentialFieldOptions {
  TrackerGains tracker;
  double eta = 0.02;          ///< Repulsion gain η [m³/s].
  double rho0_m = 0.4;        ///< Influence distance ρ0 [m].
};

struct SeparationMonitoringOptions {
  TrackerGains tracker;
  double d_stop_m = 0.1;  ///< At or below this clearance: stop.
  double d_slow_m = 0.5;  ///< Full speed from this clearance on.
};

/// Resolved-rate tracking of y_ref[0] (the pose one step ahead), with the
/// feed-forward (y_ref[1] − y_ref[0])/Ts when there are two; the
/// secondary joint velocity goes through the null space. Returns the joint
/// velocity request (before the guard).
Eigen::VectorXd TrackingVelocity(const robot::Model& model, const robot::Data& data,
                                 const ControllerInput& input, const TrackerGains& gains,
                                 const Eigen::VectorXd& secondary);

/// The 6×n geometric Jacobian of the end-effector (linear; angular, world
/// frame) at `data` (after ComputeAllKinematics).
Eigen::Matrix<double, 6, Eigen::Dynamic> GeometricJacobian(const robot::Model& model,
                                                           const robot::Data& data);

class PotentialFieldController : public Controller {
 public:
  PotentialFieldController(const robot::Model& model, const PotentialFieldOptions& options = {});
  std::string_view name() const override { return "potential_field"; }
  int horizon() const override { return 2; }
  double Ts() const override { return options_.tracker.Ts; }
  ControlCommand Step(const ControllerInput& input) override;

 private:
  const robot::Model& model_;
  PotentialFieldOptions options_;
  robot::Data data_;
};

class SeparationMonitoringController : public Controller {
 public:
  SeparationMonitoringController(const robot::Model& model,
                                 const SeparationMonitoringOptions& options = {});
  std::string_view name() const override { return "separation_monitoring"; }
  int horizon() const override { return 2; }
  double Ts() const override { return options_.tracker.Ts; }
  ControlCommand Step(const ControllerInput& input) override;

 private:
  const robot::Model& model_;
  SeparationMonitoringOptions options_;
  robot::Data data_;
};

}  // namespace vigil::control
