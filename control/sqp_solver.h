#pragma once
/// @file
/// Solves an NmpcProblem by sequential quadratic programming on the
/// condensed problem, the second backend beside Ipopt (control/
/// ipopt_solver.h, the reference). It is written for this NLP, not as a
/// general NLP solver: no packaged solver for Debian 12 exploits the
/// horizon's structure (no HPIPM, acados, qpOASES, OSQP).
///
/// Each iteration, at a point x whose positions follow its velocities
/// exactly (q(k) = q0 + Ts·Σ_{j<k} v(j): the dynamics (6) are linear, so
/// the condensed form drops them without approximation):
///  1. Evaluates the NLP's gradient, constraints, Jacobian and Lagrangian
///     Hessian (NmpcProblem, with the last QP's multipliers) and maps them
///     into the horizon QP (control/horizon_qp.h): the gradient and the
///     rows' q(k)-gradients as they are, the joint limits (7) as bounds on
///     Δq = T·Δv. The exact Hessian is kept where the condensed Hessian
///     is positive definite; where it is not, each step's n×n block that
///     is not gets its negative eigenvalues clipped to 0 (the barrier's
///     and the distance rows' curvature make blocks indefinite).
///  2. Tests the NLP's KKT conditions at x with those multipliers, in
///     Ipopt's scaled form (stationarity scaled by the multipliers' size,
///     s_max 100): below `tolerance`, x is returned converged — a KKT point
///     of the same NLP Ipopt solves, to the same tolerance.
///  3. Solves the QP (interior point) for the step d and its multipliers,
///     to a tolerance that tightens with the KKT error (inexact SQP,
///     SqpOptions::qp_tolerance_ratio);
///     a step along which the merit does not descend (near a solution the
///     slope falls below the QP's accuracy) is solved again, to 1e-2 of
///     the QP tolerance. The Hessian is evaluated for this step only (the
///     KKT test needs none).
///  4. Globalises with a backtracking line search on the ℓ1 merit function
///     f + ν·Σ|violations| (Armijo on its directional derivative along d
///     projected onto the variable boxes, which the QP's interior point
///     meets only to its tolerance; ν at least 1.1× the largest
///     multiplier).
/// Infeasible or failed QPs, a failed line search, iterations or time
/// running out: not converged (the controller then falls back; the shield
/// decides what runs).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "control/horizon_qp.h"
#include "control/nmpc_problem.h"

namespace vigil::control {

struct SqpOptions {
  /// SQP iterations per solve at most (each one QP, or two where its step
  /// is solved again); in the loop the wall-clock budget binds first.
  int max_iterations = 30;
  /// The NLP's KKT tolerance, as Ipopt's tol (control/ipopt_solver.h).
  double tolerance = 1e-4;
  /// Wall-clock budget per solve [s]; <= 0: none.
  double wall_budget_s = 0.08;
  /// Armijo's sufficient-decrease fraction, and the smallest step tried.
  double armijo = 1e-4;
  double min_step = 1e-4;
  /// Inexact SQP: a QP at an iterate whose KKT error is e is solved to
  /// qp_tolerance_ratio·e, between qp.tolerance and qp_tolerance_max (the
  /// first QP of a solve, with no multipliers to measure e, to
  /// qp.tolerance). Far from the solution a QP's last digits go into a
  /// step the next linearisation replaces; as the iterate converges e
  /// falls and the QPs tighten, and the KKT test that ends a solve is the
  /// same. 0: every QP to qp.tolerance. In `vigil bench control` static
  /// case 1 went from 20.9 to 17.4 interior-point iterations a step and
  /// its slowest step from 5.2-5.5 ms to 4.3 ms, static case 4 from 8.1 to
  /// 7.3 (2.01 to 2.22 SQP iterations), with the same largest errors to
  /// 1e-6 m and case 4's clearance, case 1's 0.0991 m instead of 0.1004 m
  /// (Ipopt's 0.0999 m; 1e-3 and 1e-2 with a cap of 1e-6 or 1e-5 saved
  /// less).
  double qp_tolerance_ratio = 1e-2;
  double qp_tolerance_max = 1e-4;
  HorizonQpOptions qp;
};

/// SolveResult::status of the SQP backend.
enum class SqpStatus {
  kConverged = 0,
  kMaxIterations = 1,
  kOutOfTime = 2,
  kQpInfeasible = 3,
  kQpFailed = 4,
  kLineSearchFailed = 5,
  kNonFinite = 6,
  kUnsupported = 7,
};

class SqpSolver {
 public:
  explicit SqpSolver(const SqpOptions& options = {}) : options_(options), qp_solver_(options.qp) {}

  /// Solves from x0 (its trajectory's velocities and its slacks; the
  /// positions are recomputed from the velocities) within budget_s of wall
  /// time (< 0: the options' budget; 0: none).
  SolveResult Solve(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s = -1.0);
  /// The same into `result`, whose storage it keeps: a solve of a problem
  /// no larger than one solved before allocates nothing
  /// (tests/control/allocation_test.cc).
  void Solve(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s,
             SolveResult& result);

  /// The constraint multipliers of the last solve, in the NLP's row order
  /// and Ipopt's sign convention (L = f + λᵀg: ≤ 0 at an active lower
  /// bound); the dynamics rows' are 0 (they are eliminated).
  const CapacityVector& constraint_multipliers() const { return lambda_g_; }
  /// The bound multipliers of the last solve per variable (lower active:
  /// > 0, upper active: < 0), the positions' from the joint-limit rows.
  const CapacityVector& bound_multipliers() const { return lambda_x_; }
  const SqpOptions& options() const { return options_; }

 private:
  // Fills the QP at x_ from the problem's first derivatives (gradient,
  // rows, bounds) and, in BuildQpHessian, its Lagrangian Hessian with the
  // multipliers lambda_g_ (convexified where needed).
  void BuildQp(NmpcProblem& problem);
  void BuildQpHessian(NmpcProblem& problem);
  // q(k) = q0 + Ts·Σ_{j<k} v(j) in x.
  void Integrate(const NmpcProblem& problem, CapacityVector& x) const;
  // The ℓ1 merit's violation term at x: rows and joint limits (g_trial_
  // holds the rows' values after).
  double Violation(NmpcProblem& problem, const CapacityVector& x);

  SqpOptions options_;
  HorizonQp qp_;
  HorizonQpSolver qp_solver_;
  HorizonQpSolution multipliers_;  // the last QP's, for the KKT test
  CapacityVector step_v_, step_s_;  // the QP's step, projected onto the boxes
  CapacityVector x_, x_trial_, grad_, g_, g_trial_, xl_, xu_, gl_, gu_, lambda_g_, lambda_x_, q_grad_;
  std::vector<int> jac_rows_, jac_cols_, hess_rows_, hess_cols_;
  std::vector<double> jac_values_, hess_values_;
  // Per NLP row: its kind and its index in the QP.
  enum class RowKind { kDynamics, kAcceleration, kDistance };
  std::vector<RowKind> row_kind_;
  std::vector<int> row_index_;
  Eigen::LLT<Eigen::MatrixXd> block_llt_;
  static constexpr int kSmallBlock = 16;  // DoFs up to which a block's eigensolver is fixed-capacity
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> block_eigen_;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kSmallBlock, kSmallBlock>>
      small_eigen_;
  Eigen::MatrixXd block_work_;  // V·max(Λ, 0) of a block being convexified
  int convexified_ = 0;  // blocks made PSD in the last QP
};

}  // namespace vigil::control
