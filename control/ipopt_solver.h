#pragma once
/// @file
/// Solves an NmpcProblem with Ipopt (MUMPS). This header does not include
/// Ipopt; control/ipopt_solver.cc is the one file that does.

#include <string>

#include <Eigen/Core>

#include "control/nmpc_problem.h"

namespace vigil::control {

/// Ipopt's options as Vigil sets them. The defaults are the tuned ones;
/// `vigil bench control` measures each choice against its alternative.
struct IpoptOptions {
  int max_iterations = 100;
  /// Ipopt's tol. 1e-4 rather than Ipopt's 1e-8 or 1e-6: on `vigil bench
  /// control` static case 4 it saves ~1 iteration per step (4.3 vs 5.3)
  /// with the same largest position error (22.7 mm) and clearance (150 mm)
  /// to the 0.1 mm over the whole run.
  double tolerance = 1e-4;
  /// Wall-clock budget per solve [s], enforced from Ipopt's intermediate
  /// callback (Ipopt 3.11 has no max_wall_time); <= 0: none.
  double wall_budget_s = 0.08;
  /// "exact" or "limited-memory" (BFGS).
  std::string hessian = "exact";
  /// "adaptive" or "monotone".
  std::string mu_strategy = "adaptive";
  /// The barrier parameter's start (Ipopt's default 0.1). A warm start sits
  /// near the solution; a small μ keeps Ipopt from pushing it away.
  double mu_init = 0.1;
  /// How far Ipopt moves a start off its bounds (bound_push, bound_frac);
  /// Ipopt's default 0.01.
  double bound_push = 0.01;
  /// fast_step_computation, no iterative refinement, no second-order
  /// corrections (BUILD-NOTES: ~10%).
  bool fast_steps = false;
  /// Keep freed memory in the process instead of returning it to the
  /// kernel (glibc mallopt: mmap threshold 32 MiB, trim threshold 128 MiB,
  /// top pad 16 MiB): MUMPS allocates and frees its work arrays on every
  /// factorisation, and the page faults cost ~15% of a step (measured with
  /// the same settings as GLIBC_TUNABLES: 10.9 → 9.4 ms median, `vigil
  /// bench control` static case 4). Process-wide, once, on the first solver.
  bool tune_malloc = true;
  /// Run Ipopt's second-order derivative checker on every solve and write
  /// its report (and Ipopt's log) to this file; empty: off.
  std::string derivative_test_file;
};

struct SolveResult {
  bool converged = false;  ///< Ipopt reported success.
  bool out_of_time = false;
  int status = 0;          ///< Ipopt's ApplicationReturnStatus / SolverReturn.
  int iterations = 0;
  double wall_ms = 0.0;
  double objective = 0.0;
  Eigen::VectorXd x;       ///< The last iterate (check converged before use).
  std::string message;
};

class IpoptSolver {
 public:
  explicit IpoptSolver(const IpoptOptions& options = {});
  ~IpoptSolver();
  IpoptSolver(const IpoptSolver&) = delete;
  IpoptSolver& operator=(const IpoptSolver&) = delete;

  /// Solves from the initial guess x0 (a shifted previous plan warm-starts)
  /// within budget_s of wall time (< 0: the options' budget; 0: none).
  SolveResult Solve(NmpcProblem& problem, const Eigen::VectorXd& x0, double budget_s = -1.0);

  const IpoptOptions& options() const;

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace vigil::control
