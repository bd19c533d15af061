#pragma once
/// @file
/// Solves an NmpcProblem with Ipopt (MUMPS). This header does not include
/// Ipopt; control/ipopt_solver.cc is the one file that does.

#include <string>

#include <Eigen/Core>

#include "control/nmpc_problem.h"

namespace vigil::control {

struct IpoptOptions {
  int max_iterations = 100;
  double tolerance = 1e-6;
  /// Wall-clock budget per solve [s], enforced from Ipopt's intermediate
  /// callback (Ipopt 3.11 has no max_wall_time); <= 0: none.
  double wall_budget_s = 0.08;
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

  /// Solves from the initial guess x0 (a shifted previous plan warm-starts).
  SolveResult Solve(NmpcProblem& problem, const Eigen::VectorXd& x0);

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace vigil::control
