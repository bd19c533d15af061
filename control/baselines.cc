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
  const auto [task, null] = TrackingVelocityParts(model, data, input, gains, secondary);
  return task + null;
}

Eigen::VectorXd SaturateByPriority(const robot::Model& model, const Eigen::VectorXd& v_task,
                                   const Eigen::VectorXd& v_null) {
  const int n = model.num_dofs();
  double task_scale = 1.0;
  for (int i = 0; i < n; ++i) {
    if (std::abs(v_task[i]) > model.dofs[i].v_max) task_scale = std::min(task_scale, model.dofs[i].v_max / std::abs(v_task[i]));
  }
  if (task_scale < 1.0) return task_scale * v_task;
  double s = 1.0;  // largest s with |v_task_i + s·v_null_i| ≤ v_max,i for every i
  for (int i = 0; i < n; ++i) {
    const double total = v_task[i] + v_null[i];
    if (std::abs(total) <= model.dofs[i].v_max || v_null[i] == 0.0) continue;
    const double bound = total > 0 ? model.dofs[i].v_max : -model.dofs[i].v_max;
    s = std::min(s, std::max(0.0, (bound - v_task[i]) / v_null[i]));
  }
  return v_task + s * v_null;
}

std::pair<Eigen::VectorXd, Eigen::VectorXd> TrackingVelocityParts(const robot::Model& model, const robot::Data& data,
                                                                  const ControllerInput& input,
                                                                  const TrackerGains& gains,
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
  return {J_pinv * xdot, N * secondary};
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
  VIGIL_DEMAND(options.rho0_m > 0 && options.eta >= 0 && options.k_damping >= 0 && options.max_secondary > 0,
               "potential field needs rho0 > 0, eta >= 0, k_damping >= 0, max_secondary > 0");
}

ControlCommand PotentialFieldController::Step(const ControllerInput& input) {
  const auto start = Clock::now();
  const double Ts = options_.tracker.Ts;
  if (!Usable(input, model_.num_dofs())) return Brake(model_, input, Ts);
  robot::ComputeAllKinematics(model_, data_, input.q);
  Eigen::VectorXd secondary = HomePull(model_, input.q, options_.tracker.k_home);
  const Eigen::VectorXd v_now = input.v.allFinite() ? input.v : Eigen::VectorXd::Zero(model_.num_dofs());
  if (input.obstacles && !input.obstacles->obstacles().empty()) {
    for (const fusion::SpherePair& pair : input.obstacles->PerSphere(model_, data_)) {
      if (pair.obstacle < 0 || pair.distance_m >= options_.rho0_m) continue;
      const double d = std::max(pair.distance_m, 1e-3);
      Eigen::Vector3d away = data_.p_WS.col(pair.robot_sphere) - input.obstacles->obstacles()[pair.obstacle].p_W;
      if (away.norm() < 1e-9) continue;
      away.normalize();
      const auto J_s = robot::SphereJacobian(model_, data_, pair.robot_sphere);
      // Damping: more push the faster the sphere approaches (ḋ < 0).
      const double approach = std::max(0.0, -away.dot(J_s * v_now));
      const double magnitude =
          options_.eta * (1.0 / d - 1.0 / options_.rho0_m) / (d * d) + options_.k_damping * approach;
      secondary += J_s.transpose() * (magnitude * away);
    }
  }
  auto [task, null] = TrackingVelocityParts(model_, data_, input, options_.tracker, secondary);
  const double largest = null.cwiseAbs().maxCoeff();
  if (largest > options_.max_secondary) null *= options_.max_secondary / largest;
  ControlCommand command;
  FinishCommand(model_, input.q, input.v, SaturateByPriority(model_, task, null), Ts, command);
  command.step_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return command;
}

double SeparationDistance(const SeparationMonitoringOptions& o, double Ts, double v_r, double T_s) {
  const double T_r = o.reaction_time_s >= 0 ? o.reaction_time_s : Ts;
  const double S_h = o.human_speed_mps * (T_r + T_s);
  const double S_r = v_r * T_r;
  const double S_s = 0.5 * v_r * T_s;  // decelerating uniformly to rest
  return S_h + S_r + S_s + o.intrusion_m + o.sensing_uncertainty_m + o.robot_uncertainty_m;
}

SeparationMonitoringController::SeparationMonitoringController(const robot::Model& model,
                                                               const SeparationMonitoringOptions& options)
    : model_(model), options_(options), data_(model) {
  VIGIL_DEMAND(options.human_speed_mps >= 0 && options.intrusion_m >= 0 && options.sensing_uncertainty_m >= 0 &&
                   options.robot_uncertainty_m >= 0,
               "separation monitoring needs non-negative speeds and distances");
}

ControlCommand SeparationMonitoringController::Step(const ControllerInput& input) {
  const auto start = Clock::now();
  const double Ts = options_.tracker.Ts;
  const int n = model_.num_dofs();
  if (!Usable(input, n)) return Brake(model_, input, Ts);
  robot::ComputeAllKinematics(model_, data_, input.q);
  Eigen::VectorXd v = TrackingVelocity(model_, data_, input, options_.tracker,
                                       HomePull(model_, input.q, options_.tracker.k_home));
  // Within v_max by one common factor (the tracker's direction kept).
  double over = 1.0;
  for (int i = 0; i < n; ++i) over = std::max(over, std::abs(v[i]) / model_.dofs[i].v_max);
  v /= over;
  double scale = 1.0;
  if (input.obstacles && !input.obstacles->obstacles().empty()) {
    const double d = MinimumClearance(model_, data_, *input.obstacles);
    // At α = 1: the fastest sphere's speed and the stop's duration; both
    // scale with α, so S_p(α) is a quadratic in α, increasing on [0, 1].
    double v_r = 0.0, T_stop = 0.0;
    for (int s = 0; s < model_.num_spheres(); ++s) {
      v_r = std::max(v_r, (robot::SphereJacobian(model_, data_, s) * v).norm());
    }
    for (int i = 0; i < n; ++i) T_stop = std::max(T_stop, std::abs(v[i]) / model_.dofs[i].a_max);
    const auto S_p = [&](double a) { return SeparationDistance(options_, Ts, a * v_r, a * T_stop + Ts); };
    if (!(d > S_p(0.0))) {
      scale = 0.0;
    } else if (d < S_p(1.0)) {
      double lo = 0.0, hi = 1.0;  // S_p(lo) < d ≤ S_p(hi)
      for (int it = 0; it < 40; ++it) ((S_p(0.5 * (lo + hi)) < d) ? lo : hi) = 0.5 * (lo + hi);
      scale = lo;
    }
  }
  ControlCommand command;
  FinishCommand(model_, input.q, input.v, scale * v, Ts, command);
  command.step_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return command;
}

}  // namespace vigil::control
