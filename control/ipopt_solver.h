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
  /// Iterations per solve at most; in the loop the wall-clock budget
  /// binds first. A cold start from inside an obstacle's safety distance
  /// took up to 262 (tests/control/controller_test.cc).
  int max_iterations = 300;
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
  /// The barrier parameter's update, "monotone" (Fiacco-McCormick) or
  /// "adaptive". Monotone, together with mu_init, bound_push and
  /// fast_steps below: the warm start already sits near the solution, and
  /// a monotone μ from 1e-3 needs no extra backsolves per iteration for an
  /// oracle (the adaptive quality function makes several, each a MUMPS call
  /// with its fixed cost). On `vigil bench control`'s static case 4, the
  /// four together against Ipopt's adaptive defaults in the same process:
  /// 1.58× per step over the whole run (4.1 vs 4.3 iterations), 1.72× over
  /// its first 60 steps (3.53 vs 3.25 iterations), the same error and
  /// clearance; each alone is a variant there.
  std::string mu_strategy = "monotone";
  /// The adaptive strategy's oracle: "quality-function" (Ipopt's default),
  /// "probing" or "loqo".
  std::string mu_oracle = "quality-function";
  /// The barrier parameter's start for a warm start (Ipopt's default 0.1).
  /// Below 4.4e-4 the monotone update's first step, μ^1.5 (Ipopt's
  /// mu_superlinear_decrease_power), lands on its floor tol/(barrier_tol_factor
  /// + 1) = 9.1e-6 at once: one barrier subproblem fewer than from 1e-3,
  /// which passes through 3.2e-5 first. On `vigil bench control`, 3e-4
  /// against 1e-3 in the same session: static case 4 3.65 vs 4.33 Ipopt
  /// iterations per step, cases 1–3 11.9 / 11.9 / 7.3 vs 12.4 / 12.4 / 8.0,
  /// the approach 2.89 vs 2.88, the same largest error (0.32 / 3.9 cm) and
  /// clearance; 1e-4 and 2e-4 start too far from the warm start's central
  /// path (3.84 / 3.74 iterations, no faster). Variant mu_init_1e-3.
  double mu_init = 3e-4;
  /// ... for a start from a plan more than one step old, from where an
  /// unconverged solve left off, or a re-solve from a solution that breaks
  /// rows just added: further from the solution. With mu_init
  /// there, a base driving at a wall faster than it can brake outside d_s
  /// (tests/control/controller_test.cc) solved none of its 8 steps, with
  /// 1e-3 one.
  double resume_mu_init = 1e-3;
  /// ... and for a cold start (no previous plan), far from the solution.
  double cold_mu_init = 0.1;
  /// How far Ipopt moves a start off its bounds (bound_push, bound_frac);
  /// Ipopt's default 0.01 moves a warm start away from its active bounds.
  double bound_push = 1e-6;
  /// fast_step_computation, no iterative refinement, no second-order
  /// corrections.
  bool fast_steps = true;
  /// Keep freed memory in the process instead of returning it to the
  /// kernel (glibc mallopt: mmap threshold 32 MiB, trim threshold 128 MiB,
  /// top pad 16 MiB): MUMPS allocates and frees its work arrays on every
  /// factorisation, and the page faults cost ~15% of a step (measured with
  /// the same settings as GLIBC_TUNABLES: 10.9 → 9.4 ms median, `vigil
  /// bench control` static case 4). Process-wide, once, on the first solver.
  bool tune_malloc = true;
  /// MUMPS's scaling of each KKT matrix (Ipopt's mumps_scaling; Ipopt's
  /// default 77 is automatic, 0 none). 0: the same iterations on every
  /// `vigil bench control` run and 15–20% less time per step (variant
  /// mumps_scaling_77: 0.80–0.86×).
  int mumps_scaling = 0;
  /// Re-solve with Ipopt's objects kept while the NLP's structure (sizes,
  /// sparsity, fixed variables) is unchanged (ReOptimizeTNLP with
  /// warm_start_same_structure). Measured 0.83–1.12× (variant
  /// no_structure_reuse): within this machine's noise. It keeps only the
  /// NLP adapter's index maps: Ipopt 3.11.9 repeats MUMPS's symbolic
  /// analysis on every solve all the same (callgrind: under ReOptimizeTNLP
  /// on 198 of static case 4's 200 steps).
  bool reuse_structure = true;
  /// Ipopt's least-squares estimate of the constraint multipliers at the
  /// start of every solve (constr_mult_init_max: Ipopt's 1000 when on, 0
  /// off: they start at zero). The estimate is one more factorisation of an
  /// augmented system of its own, with its own symbolic analysis: 11% of
  /// the instructions of `vigil bench control` static case 4 (callgrind,
  /// 9.42 → 8.36 G), for the same iterations and the same steps — Ipopt had
  /// discarded the estimates as larger than 1000. Variant
  /// least_square_multipliers.
  bool least_square_multipliers = false;
  /// Run Ipopt's second-order derivative checker on every solve and write
  /// its report (and Ipopt's log) to this file; empty: off.
  std::string derivative_test_file;
};

class IpoptSolver {
 public:
  explicit IpoptSolver(const IpoptOptions& options = {});
  ~IpoptSolver();
  IpoptSolver(const IpoptSolver&) = delete;
  IpoptSolver& operator=(const IpoptSolver&) = delete;

  /// Where a solve starts, which sets Ipopt's mu_init.
  enum class Start {
    kNearSolution,  ///< The last step's solution one step on: mu_init.
    kResumed,       ///< An older plan, an iterate that did not converge, or a re-solve
                    ///< with rows added that the start breaks: resume_mu_init.
    kCold,          ///< No plan: cold_mu_init.
  };
  /// Solves from the initial guess x0 (a shifted previous plan warm-starts)
  /// within budget_s of wall time (< 0: the options' budget; 0: none).
  SolveResult Solve(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s = -1.0,
                    Start start = Start::kNearSolution);

  const IpoptOptions& options() const;

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace vigil::control
