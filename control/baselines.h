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
///    the separating direction for d < ρ0, damped by k_d times the speed at
///    which the sphere approaches it, mapped by the sphere's Jacobian
///    transpose, plus a pull towards the home posture. The secondary joint
///    velocity is bounded (its largest joint at max_secondary), and the
///    command is saturated by task priority (as the SNS algorithm does for
///    velocity limits): the secondary motion is scaled down first until
///    every joint is within v_max, then, if the task alone exceeds it, the
///    task by one common factor — its direction is kept, never clamped
///    joint by joint. The shipped gains were tuned on random layouts
///    (data/scenarios/random.yaml), not on the scenarios it is judged on.
///  - SeparationMonitoringController (speed and separation monitoring, the
///    paper's [1], as ISO/TS 15066 defines it): the same tracker with no
///    avoidance, its velocity scaled by the largest α ∈ [0, 1] whose
///    protective separation distance
///      S_p(α) = S_h + S_r + S_s + C + Z_d + Z_r
///    the robot's smallest clearance d still covers (SeparationDistance):
///    S_h = v_h·(T_r + T_s) the person walking at v_h while the robot
///    reacts and stops, S_r = v_r·T_r the robot's motion while it reacts,
///    S_s = v_r·T_s/2 its stopping distance, C the intrusion distance, Z_d
///    and Z_r the sensing and robot position uncertainties. v_r = α·(the
///    fastest robot sphere's speed), T_s = α·max_i |v_i|/a_max,i + Ts (the
///    stop along the path, rounded up to a step), T_r = Ts unless given.
///    Every obstacle counts as a person (SSM knows no static obstacles): it
///    slows down, then stops, as any obstacle nears, and never steers.

#include <utility>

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
  double eta = 0.01;          ///< Repulsion gain η [m³/s] (tuned: data/controllers/potential_field.yaml).
  double rho0_m = 0.4;        ///< Influence distance ρ0 [m].
  double k_damping = 0.0;     ///< k_d: added repulsion per approach speed [1/s] (tuned to 0).
  double max_secondary = 0.5; ///< Bound on the secondary joint velocity's largest joint [rad/s, m/s].
};

/// Task-priority saturation within |v_i| ≤ v_max,i: v_task + s·v_null with
/// the largest s ∈ [0, 1] that fits; if v_task alone does not fit, v_task
/// scaled by the largest common factor that does (and s = 0).
Eigen::VectorXd SaturateByPriority(const robot::Model& model, const Eigen::VectorXd& v_task,
                                   const Eigen::VectorXd& v_null);

struct SeparationMonitoringOptions {
  TrackerGains tracker;
  double human_speed_mps = 1.6;  ///< v_h (ISO 13855's walking speed).
  double reaction_time_s = -1;   ///< T_r [s]; < 0: one control period.
  double intrusion_m = 0.0;      ///< C: 0, the obstacle spheres already contain their cells.
  double sensing_uncertainty_m = 0.02;  ///< Z_d (the depth noise at the range of the rig).
  double robot_uncertainty_m = 0.01;    ///< Z_r.
};

/// ISO/TS 15066's protective separation distance S_p = S_h + S_r + S_s +
/// C + Z_d + Z_r for a robot whose fastest sphere moves at v_r [m/s] and
/// that stops within T_s [s] (file comment).
double SeparationDistance(const SeparationMonitoringOptions& options, double Ts, double v_r, double T_s);

/// Resolved-rate tracking of y_ref[0] (the pose one step ahead), with the
/// feed-forward (y_ref[1] − y_ref[0])/Ts when there are two; the
/// secondary joint velocity goes through the null space. Returns the joint
/// velocity request (before the guard).
Eigen::VectorXd TrackingVelocity(const robot::Model& model, const robot::Data& data,
                                 const ControllerInput& input, const TrackerGains& gains,
                                 const Eigen::VectorXd& secondary);
/// The same in its two parts: J⁺·ẋ (first) and N·secondary (second).
std::pair<Eigen::VectorXd, Eigen::VectorXd> TrackingVelocityParts(const robot::Model& model, const robot::Data& data,
                                                                  const ControllerInput& input,
                                                                  const TrackerGains& gains,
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
  using Controller::Step;  // the one into a command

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
  using Controller::Step;  // the one into a command

 private:
  const robot::Model& model_;
  SeparationMonitoringOptions options_;
  robot::Data data_;
};

}  // namespace vigil::control
