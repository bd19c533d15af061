#include "control/baselines.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Dense>

#include "robot/errors.h"

namespace vigil::control {

namespace {

using Clock = std::chrono::steady_clock;

Eigen::Quaterniond Quat(const Eigen::Matrix<double, 7, 1>& y) {
  return Eigen::Quaterniond(y[3], y[4], y[5], y[6]).normalized();
}

// The rotation from `from` to `to` as a rotation vector's first-order form
// 2·vec(to ⊗ from⁻¹), on the short way round.
Eigen::Vector3d OrientationError(const Eigen::Quaterniond& to, const Eigen::Quaterniond& from) {
  Eigen::Quaterniond d = to * from.conjugate();
  if (d.w() < 0) d.coeffs() *= -1.0;
  return 2.0 * d.vec();
}

bool Usable(const ControllerInput& input, int n) {
  return input.q.size() == n && input.v.size() == n && input.q.allFinite() && ReferenceUsable(input.y_ref);
}

ControlCommand Brake(const robot::Model& model, const ControllerInput& input, double Ts) {
  ControlCommand command;
  const Eigen::VectorXd v_prev = input.v.allFinite() ? input.v : Eigen::VectorXd::Zero(model.num_dofs());
  command.proposal = ProposalKind::kBraking;
  command.reason = "unusable input";
  FinishCommand(model, input.q, v_prev, Eigen::VectorXd::Zero(model.num_dofs()), Ts, command);
  return command;
}

}  // namespace

Eigen::Matrix<double, 6, Eigen::Dynamic> GeometricJacobian(const robot::Model& model,
                                                           const robot::Data& data) {
  const int n = model.num_dofs();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, n);
  J.topRows<3>() = data.J_ee.topRows<3>();
  for (int dof : model.links[model.ee_link].support) {
    if (model.dofs[dof].type == robot::DofType::kRevolute) J.block<3, 1>(3, dof) = data.axis_W.col(dof);
  }
  return J;
}

Eigen::VectorXd TrackingVelocity(const robot::Model& model, const robot::Data& data,
                                 const ControllerInput& input, const TrackerGains& gains,
                                 const Eigen::VectorXd& secondary) {
  const int n = model.num_dofs();
  const robot::Pose pose = robot::EndEffectorPose(model, data);
  const Eigen::Matrix<double, 7, 1>& target = input.y_ref[0];
  Eigen::Matrix<double, 6, 1> xdot;
  xdot.head<3>() = gains.k_position * (target.head<3>() - pose.p);
  xdot.tail<3>() = gains.k_orientation * OrientationError(Quat(target), pose.quat);
  if (input.y_ref.size() >= 2) {  // the reference's own velocity
    const Eigen::Matrix<double, 7, 1>& next = input.y_ref[1];
    xdot.head<3>() += (next.head<3>() - target.head<3>()) / gains.Ts;
    xdot.tail<3>() += OrientationError(Quat(next), Quat(target)) / gains.Ts;
  }
  const Eigen::Matrix<double, 6, Eigen::Dynamic> J = GeometricJacobian(model, data);
  const Eigen::Matrix<double, 6, 6> JJt =
      J * J.transpose() + gains.damping * gains.damping * Eigen::Matrix<double, 6, 6>::Identity();
  const Eigen::MatrixXd J_pinv = J.transpose() * JJt.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
  const Eigen::MatrixXd N = Eigen::MatrixXd::Identity(n, n) - J_pinv * J;
  return J_pinv * xdot + N * secondary;
}

namespace {

// The null-space pull towards home (arm joints only: the base may roam).
Eigen::VectorXd HomePull(const robot::Model& model, const Eigen::VectorXd& q, double k) {
  Eigen::VectorXd pull = k * (model.home - q);
  if (robot::HasPlanarBase(model.base)) pull.head(3).setZero();
  return pull;
}

}  // namespace

PotentialFieldController::PotentialFieldController(const robot::Model& model,
                                                   const PotentialFieldOptions& options)
    : model_(model), options_(options), data_(model) {
  VIGIL_DEMAND(options.rho0_m > 0 && options.eta >= 0, "potential field needs rho0 > 0, eta >= 0");
}

ControlCommand PotentialFieldController::Step(const ControllerInput& input) {
  const auto start = Clock::now();
  const double Ts = options_.tracker.Ts;
  if (!Usable(input, model_.num_dofs())) return Brake(model_, input, Ts);
  robot::ComputeAllKinematics(model_, data_, input.q);
  Eigen::VectorXd secondary = HomePull(model_, input.q, options_.tracker.k_home);
  if (input.obstacles && !input.obstacles->obstacles().empty()) {
    for (const fusion::SpherePair& pair : input.obstacles->PerSphere(model_, data_)) {
      if (pair.obstacle < 0 || pair.distance_m >= options_.rho0_m) continue;
      const double d = std::max(pair.distance_m, 1e-3);
      Eigen::Vector3d away = data_.p_WS.col(pair.robot_sphere) - input.obstacles->obstacles()[pair.obstacle].p_W;
      if (away.norm() < 1e-9) continue;
      away.normalize();
      const double magnitude = options_.eta * (1.0 / d - 1.0 / options_.rho0_m) / (d * d);
      secondary += robot::SphereJacobian(model_, data_, pair.robot_sphere).transpose() * (magnitude * away);
    }
  }
  ControlCommand command;
  FinishCommand(model_, input.q, input.v, TrackingVelocity(model_, data_, input, options_.tracker, secondary),
                Ts, command);
  command.step_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return command;
}

SeparationMonitoringController::SeparationMonitoringController(const robot::Model& model,
                                                               const SeparationMonitoringOptions& options)
    : model_(model), options_(options), data_(model) {
  VIGIL_DEMAND(options.d_slow_m > options.d_stop_m, "separation monitoring needs d_slow > d_stop");
}

ControlCommand SeparationMonitoringController::Step(const ControllerInput& input) {
  const auto start = Clock::now();
  const double Ts = options_.tracker.Ts;
  if (!Usable(input, model_.num_dofs())) return Brake(model_, input, Ts);
  robot::ComputeAllKinematics(model_, data_, input.q);
  double scale = 1.0;
  if (input.obstacles && !input.obstacles->obstacles().empty()) {
    const double d = MinimumClearance(model_, data_, *input.obstacles);
    scale = std::clamp((d - options_.d_stop_m) / (options_.d_slow_m - options_.d_stop_m), 0.0, 1.0);
  }
  const Eigen::VectorXd v = TrackingVelocity(model_, data_, input, options_.tracker,
                                             HomePull(model_, input.q, options_.tracker.k_home));
  ControlCommand command;
  FinishCommand(model_, input.q, input.v, scale * v, Ts, command);
  command.step_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return command;
}

}  // namespace vigil::control
