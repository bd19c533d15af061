#include "control/sqp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "robot/errors.h"

namespace vigil::control {

namespace {
using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// Ipopt's s_max for the scaled KKT error (its implementation paper, eq. 5).
constexpr double kScaleMax = 100.0;
// A QP solved again for a step with no descent goes to 1e-2 of its
// tolerance, but not below this (rounding stalls the interior point there).
constexpr double kTightestQpTolerance = 1e-10;
}  // namespace

void SqpSolver::Integrate(const NmpcProblem& problem, CapacityVector& x) const {
  const int n = problem.input().q0.size(), Np = problem.settings().Np;
  const double Ts = problem.settings().Ts;
  Eigen::Ref<Eigen::VectorXd> q1 = x.segment(problem.q_index(1), n);
  q1 = problem.input().q0 + Ts * x.segment(problem.v_index(0), n);
  for (int k = 2; k <= Np; ++k) {
    x.segment(problem.q_index(k), n) = x.segment(problem.q_index(k - 1), n) + Ts * x.segment(problem.v_index(k - 1), n);
  }
}

double SqpSolver::Violation(NmpcProblem& problem, const CapacityVector& x) {
  problem.Constraints(x, g_trial_);
  double total = 0.0;
  for (int r = 0; r < g_trial_.size(); ++r) {
    if (row_kind_[r] == RowKind::kDynamics) continue;  // met exactly: q follows v
    total += std::max({0.0, gl_[r] - g_trial_[r], g_trial_[r] - gu_[r]});
  }
  const int n = problem.input().q0.size(), Np = problem.settings().Np;
  for (int j = problem.q_index(1); j < problem.q_index(1) + Np * n; ++j) {
    total += std::max({0.0, xl_[j] - x[j], x[j] - xu_[j]});
  }
  return total;
}

void SqpSolver::BuildQp(NmpcProblem& problem) {
  const int n = problem.input().q0.size(), Np = problem.settings().Np, N = Np * n;
  const int traj = problem.num_trajectory_variables(), S = problem.num_obstacle_constraints();
  const double Ts = problem.settings().Ts;
  problem.Gradient(x_, grad_);
  problem.Constraints(x_, g_);
  problem.JacobianValues(x_, jac_values_);

  // The gradient in the condensed variables: c_v = ∇_v f + Tᵀ∇_q f.
  qp_.c_v = grad_.head(N);
  q_grad_ = grad_.segment(N, N);
  HorizonAddTransposeT(Np, n, Ts, q_grad_, qp_.c_v);
  qp_.c_s = grad_.tail(S);
  // Bounds, relative to x.
  qp_.lv = xl_.head(N) - x_.head(N);
  qp_.uv = xu_.head(N) - x_.head(N);
  qp_.lq = xl_.segment(N, N) - x_.segment(N, N);
  qp_.uq = xu_.segment(N, N) - x_.segment(N, N);
  qp_.ls = xl_.tail(S) - x_.tail(S);
  qp_.us = xu_.tail(S) - x_.tail(S);
  for (int r = 0; r < g_.size(); ++r) {
    if (row_kind_[r] == RowKind::kAcceleration) {
      qp_.la[row_index_[r]] = gl_[r] - g_[r];
      qp_.ua[row_index_[r]] = gu_[r] - g_[r];
    } else if (row_kind_[r] == RowKind::kDistance) {
      qp_.rows[row_index_[r]].lower = gl_[r] - g_[r];
    }
  }
  // The distance rows' gradients in q(k), and their slacks' coefficients.
  qp_.row_gradients.setZero();
  for (size_t e = 0; e < jac_values_.size(); ++e) {
    const int r = jac_rows_[e];
    if (row_kind_[r] != RowKind::kDistance) continue;
    const int d = row_index_[r], c = jac_cols_[e];
    if (c >= traj) {
      qp_.rows[d].slack_coefficient = jac_values_[e];
    } else {
      qp_.row_gradients((c - N) % n, d) = jac_values_[e];
    }
  }
}

void SqpSolver::BuildQpHessian(NmpcProblem& problem) {
  const int n = problem.input().q0.size(), N = problem.settings().Np * n;
  const int traj = problem.num_trajectory_variables();
  problem.HessianValues(x_, 1.0, lambda_g_, hess_values_);

  // The Hessian: the velocities' diagonal, each step's block, the slacks'
  // diagonal (NmpcProblem::HessianStructure).
  qp_.h_v.setZero();
  qp_.h_s.setZero();
  for (auto& h : qp_.H) h.setZero();
  for (size_t e = 0; e < hess_values_.size(); ++e) {
    const int r = hess_rows_[e], c = hess_cols_[e];
    const double value = hess_values_[e];
    if (r < N) {
      qp_.h_v[r] += value;  // diagonal (checked in Solve)
    } else if (r < traj) {
      const int k = (r - N) / n, i = (r - N) % n, j = (c - N) % n;
      qp_.H[k](i, j) += value;
      if (i != j) qp_.H[k](j, i) += value;
    } else {
      qp_.h_s[r - traj] += value;
    }
  }
  // Convexify where needed: the condensed Hessian is often positive
  // definite with indefinite blocks (the velocity weights dominate Ts²·H_k);
  // otherwise each block that is not gets its negative eigenvalues clipped
  // to zero.
  convexified_ = 0;
  if (!qp_solver_.HessianIsPositiveDefinite(qp_)) {
    for (auto& h : qp_.H) {
      block_llt_.compute(h);
      if (block_llt_.info() == Eigen::Success) continue;
      // h = V·max(Λ, 0)·Vᵀ. Eigen's eigensolver allocates a workspace per
      // call for a dynamic size; its fixed-capacity instance does not.
      const auto clip = [&](auto& eigen) {
        eigen.compute(h);
        block_work_.noalias() = eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).asDiagonal();
        h.noalias() = block_work_.lazyProduct(eigen.eigenvectors().transpose());
      };
      if (h.rows() <= kSmallBlock) {
        clip(small_eigen_);
      } else {
        clip(block_eigen_);
      }
      ++convexified_;
    }
  }
}

SolveResult SqpSolver::Solve(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s) {
  SolveResult result;
  Solve(problem, x0, budget_s, result);
  return result;
}

void SqpSolver::Solve(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s,
                      SolveResult& result) {
  const auto start = Clock::now();
  {
    // A fresh result that keeps x's and the message's storage.
    CapacityVector x = std::move(result.x);
    std::string message = std::move(result.message);
    result = SolveResult();
    result.x = std::move(x);
    result.message = std::move(message);
  }
  const int n = problem.input().q0.size(), Np = problem.settings().Np, N = Np * n;
  const int traj = problem.num_trajectory_variables(), S = problem.num_obstacle_constraints();
  const int nx = problem.num_variables(), m = problem.num_constraints();
  if (budget_s < 0) budget_s = options_.wall_budget_s;
  const auto finish = [&](SqpStatus status, const char* message) {
    result.status = static_cast<int>(status);
    result.converged = status == SqpStatus::kConverged;
    result.out_of_time = status == SqpStatus::kOutOfTime;
    result.message = message;
    result.x = x_;
    result.wall_ms = 1e3 * Seconds(start);
  };
  VIGIL_DEMAND(x0.size() == nx, "SQP start sized as the NLP");
  lambda_g_.setZero(m);  // no multipliers of an earlier solve survive an early return
  lambda_x_.setZero(nx);
  x_ = x0;
  if (problem.num_nonholonomic_constraints() > 0) {
    return finish(SqpStatus::kUnsupported, "the SQP backend does not support differential-drive bases (use ipopt)");
  }
  if (!x_.allFinite()) return finish(SqpStatus::kNonFinite, "non-finite start");

  problem.VariableBounds(xl_, xu_);
  problem.ConstraintBounds(gl_, gu_);
  // Start inside the boxes (the steps keep it there), with q following v.
  x_ = x_.cwiseMax(xl_).cwiseMin(xu_);
  Integrate(problem, x_);

  // The rows: dynamics (eliminated), acceleration, distance (in that order,
  // nmpc_problem.h), and their structure.
  problem.JacobianStructure(jac_rows_, jac_cols_);
  problem.HessianStructure(hess_rows_, hess_cols_);
  const int acc0 = N + problem.num_nonholonomic_constraints(), dist0 = problem.distance_row_offset();
  const int A = dist0 - acc0, R = m - dist0;
  qp_.Resize(Np, n, S, A, R);
  qp_.Ts = problem.settings().Ts;
  row_kind_.assign(m, RowKind::kDynamics);
  row_index_.assign(m, -1);
  for (int r = acc0; r < m; ++r) {
    row_kind_[r] = r < dist0 ? RowKind::kAcceleration : RowKind::kDistance;
    row_index_[r] = r < dist0 ? r - acc0 : r - dist0;
    if (r >= dist0) {
      VIGIL_DEMAND(gu_[r] == kInf, "distance rows are bounded below only");
      qp_.rows[r - dist0].slack = -1;
    }
  }
  for (size_t e = 0; e < jac_rows_.size(); ++e) {
    const int r = jac_rows_[e], c = jac_cols_[e];
    if (row_kind_[r] == RowKind::kDistance) {
      HorizonDistanceRow& row = qp_.rows[row_index_[r]];
      if (c >= traj) {
        row.slack = c - traj;
      } else {
        VIGIL_DEMAND(c >= N, "distance rows depend on positions and slacks only");
        row.k = (c - N) / n + 1;
      }
    }
  }
  // An acceleration row's columns are v_i(k) and v_i(k − 1): the QP
  // indexes it by the lower.
  for (int a = 0; a < A; ++a) qp_.acc_index[a] = traj;
  for (size_t e = 0; e < jac_rows_.size(); ++e) {
    const int r = jac_rows_[e];
    if (row_kind_[r] == RowKind::kAcceleration) {
      qp_.acc_index[row_index_[r]] = std::min(qp_.acc_index[row_index_[r]], jac_cols_[e]);
    }
  }
  for (size_t e = 0; e < hess_rows_.size(); ++e) {
    const int r = hess_rows_[e], c = hess_cols_[e];
    const bool same_block = (r < N && c == r) || (r >= traj && c == r) ||
                            (r >= N && r < traj && c >= N && (r - N) / n == (c - N) / n);
    VIGIL_DEMAND(same_block, "the NLP's Hessian is block-diagonal per step");
  }

  // The merit's two terms at x_, kept as x_ moves (the line search
  // evaluates them at each trial point).
  double f = problem.Objective(x_), violation = Violation(problem, x_);
  bool have_multipliers = false;
  double kkt_error = kInf;  // at x_, once there are multipliers to test it with
  double nu = 0.0;  // the merit's penalty
  for (int it = 0;; ++it) {
    BuildQp(problem);
    if (!grad_.allFinite() || !g_.allFinite()) return finish(SqpStatus::kNonFinite, "non-finite NLP values");
    if (have_multipliers) {
      // The NLP's KKT conditions at x with the last QP's multipliers
      // (stationarity and complementarity scaled as Ipopt scales them).
      const HorizonQpResidual e = qp_solver_.ResidualAtZero(qp_, multipliers_);
      const double l1 = lambda_g_.lpNorm<1>() + lambda_x_.lpNorm<1>();
      const double s_d = std::max(kScaleMax, l1 / (m + nx)) / kScaleMax;
      const double s_c = std::max(kScaleMax, lambda_x_.lpNorm<1>() / nx) / kScaleMax;
      const double error = std::max({e.stationarity / s_d, e.primal, e.complementarity / s_c});
      kkt_error = error;
      if (error <= options_.tolerance) {
        result.objective = f;
        return finish(SqpStatus::kConverged, "converged");
      }
    }
    // After the KKT test: an iterate that has just converged is kept.
    if (budget_s > 0 && Seconds(start) > budget_s) return finish(SqpStatus::kOutOfTime, "out of time");
    if (it >= options_.max_iterations) return finish(SqpStatus::kMaxIterations, "maximum iterations");

    BuildQpHessian(problem);  // only for a QP to solve: the KKT test needs none
    // The QP's step, and the merit's slope along it. An exact QP step is a
    // descent direction of the merit (slope ≤ −dᵀHd); near a solution the
    // slope is below the QP's own accuracy and can come out ≥ 0, and no
    // step length then decreases the merit: the QP is solved again, to
    // 1e-2 of its tolerance.
    double slope = 0.0, phi0 = 0.0;
    for (int attempt = 0; attempt < 2; ++attempt) {
      // Inexact SQP (SqpOptions::qp_tolerance_ratio): the first QP, with no
      // KKT error to scale by, to the QP's own tolerance.
      const double first_tolerance =
          std::isfinite(kkt_error) ? std::clamp(options_.qp_tolerance_ratio * kkt_error, options_.qp.tolerance,
                                                std::max(options_.qp_tolerance_max, options_.qp.tolerance))
                                   : options_.qp.tolerance;
      const double qp_tolerance = attempt == 0 ? first_tolerance
                                               : std::max(1e-2 * options_.qp.tolerance, kTightestQpTolerance);
      const HorizonQpSolution& sol = qp_solver_.Solve(qp_, qp_tolerance);
      ++result.iterations;
      result.qp_iterations += sol.iterations;
      result.qp_dense_iterations += sol.dense_iterations;
      if (attempt == 1 && sol.status != QpStatus::kSolved) break;  // the first solve's step stands
      if (sol.status == QpStatus::kInfeasible) return finish(SqpStatus::kQpInfeasible, "QP infeasible");
      if (sol.status != QpStatus::kSolved) {
        return finish(SqpStatus::kQpFailed, sol.status == QpStatus::kMaxIterations ? "QP: maximum iterations"
                                                                                    : "QP: numerical failure");
      }
      multipliers_ = sol;  // kept: the KKT test, and the step if the re-solve fails
      have_multipliers = true;
      // The step projected onto the boxes (an interior point meets them
      // only to its tolerance): the line search moves along what it
      // executes. Unprojected, a slack at 0 that the QP pushed 1e-9 below
      // it carried most of the predicted decrease (slack_l1 = 1e3 of cost
      // per metre) and no step length could find it.
      step_v_ = sol.dv.cwiseMax(qp_.lv).cwiseMin(qp_.uv);
      step_s_ = sol.ds.cwiseMax(qp_.ls).cwiseMin(qp_.us);
      for (int r = 0; r < m; ++r) {
        if (row_kind_[r] == RowKind::kAcceleration) lambda_g_[r] = -sol.lambda_a[row_index_[r]];
        if (row_kind_[r] == RowKind::kDistance) lambda_g_[r] = -sol.lambda_r[row_index_[r]];
      }
      lambda_x_ << sol.lambda_v, sol.lambda_q, sol.lambda_s;
      const double y_max = std::max({sol.lambda_q.size() ? sol.lambda_q.lpNorm<Eigen::Infinity>() : 0.0,
                                     sol.lambda_a.size() ? sol.lambda_a.lpNorm<Eigen::Infinity>() : 0.0,
                                     sol.lambda_r.size() ? sol.lambda_r.lpNorm<Eigen::Infinity>() : 0.0});
      nu = std::max(nu, 1.1 * y_max);
      phi0 = f + nu * violation;
      slope = qp_.c_v.dot(step_v_) + qp_.c_s.dot(step_s_) - nu * violation;
      if (slope < 0 || attempt == 1) break;
      if (budget_s > 0 && Seconds(start) > budget_s) return finish(SqpStatus::kOutOfTime, "out of time");
      ++result.qp_resolves;
    }
    // Line search on f + ν·violation along the last QP's step (the one
    // solved to its tolerance; multipliers_ holds its multipliers).
    double row_scale = 1.0;
    for (int r = 0; r < g_.size(); ++r) row_scale += row_kind_[r] == RowKind::kDynamics ? 0.0 : std::abs(g_[r]);
    double alpha = 1.0;
    for (;;) {
      x_trial_ = x_;
      x_trial_.head(N) += alpha * step_v_;
      x_trial_.tail(S) += alpha * step_s_;
      x_trial_ = x_trial_.cwiseMax(xl_).cwiseMin(xu_);  // rounding only: the QP keeps the boxes
      Integrate(problem, x_trial_);
      const double f_trial = problem.Objective(x_trial_), violation_trial = Violation(problem, x_trial_);
      const double phi = f_trial + nu * violation_trial;
      // Armijo, with room for rounding in φ itself: near the solution the
      // predicted decrease is below φ's last digits, and ν times the
      // rounding of the active rows' values.
      const double noise = 100 * std::numeric_limits<double>::epsilon() * (std::abs(phi0) + nu * row_scale);
      if (std::isfinite(phi) && phi <= phi0 + options_.armijo * alpha * std::min(slope, 0.0) + noise) {
        f = f_trial;
        violation = violation_trial;
        break;
      }
      alpha *= 0.5;
      if (alpha < options_.min_step) return finish(SqpStatus::kLineSearchFailed, "line search failed");
    }
    x_ = x_trial_;
  }
}

}  // namespace vigil::control
