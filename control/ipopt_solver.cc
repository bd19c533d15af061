// The one file that includes Ipopt: a TNLP adapter over NmpcProblem.

#include "control/ipopt_solver.h"

#include <malloc.h>

#include <chrono>
#include <cmath>
#include <limits>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include "robot/errors.h"

namespace vigil::control {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kIpoptInfinity = 2e19;

double Finite(double v) {
  if (v == std::numeric_limits<double>::infinity()) return kIpoptInfinity;
  if (v == -std::numeric_limits<double>::infinity()) return -kIpoptInfinity;
  return v;
}

class NmpcTnlp : public Ipopt::TNLP {
 public:
  /// Prepares a solve of `problem` from x0; returns whether the NLP has the
  /// previous solve's structure (the same problem, sizes, sparsity and
  /// fixed variables), so that Ipopt may reuse its symbolic factorisation.
  bool Prepare(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s) {
    std::vector<int> jac_rows, jac_cols, hess_rows, hess_cols;
    problem.JacobianStructure(jac_rows, jac_cols);
    problem.HessianStructure(hess_rows, hess_cols);
    CapacityVector lo, hi;
    problem.VariableBounds(lo, hi);
    std::vector<bool> fixed(lo.size());
    for (int i = 0; i < lo.size(); ++i) fixed[i] = lo[i] == hi[i];  // Ipopt removes these
    const bool same = problem_ == &problem && problem.num_constraints() == m_ && jac_rows == jac_rows_ &&
                      jac_cols == jac_cols_ && hess_rows == hess_rows_ && hess_cols == hess_cols_ &&
                      fixed == fixed_;
    problem_ = &problem;
    m_ = problem.num_constraints();
    jac_rows_ = std::move(jac_rows);
    jac_cols_ = std::move(jac_cols);
    hess_rows_ = std::move(hess_rows);
    hess_cols_ = std::move(hess_cols);
    fixed_ = std::move(fixed);
    x0_ = x0;
    x_.resize(0);
    budget_s_ = budget_s;
    start_ = Clock::now();
    iterations_ = 0;
    out_of_time_ = false;
    status_ = Ipopt::UNASSIGNED;
    objective_ = 0.0;
    return same;
  }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = problem_->num_variables();
    m = problem_->num_constraints();
    nnz_jac = static_cast<Ipopt::Index>(jac_rows_.size());
    nnz_h = static_cast<Ipopt::Index>(hess_rows_.size());
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    CapacityVector lo, hi;
    problem_->VariableBounds(lo, hi);
    for (int i = 0; i < n; ++i) {
      x_l[i] = Finite(lo[i]);
      x_u[i] = Finite(hi[i]);
    }
    problem_->ConstraintBounds(lo, hi);
    for (int i = 0; i < m; ++i) {
      g_l[i] = Finite(lo[i]);
      g_u[i] = Finite(hi[i]);
    }
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    if (init_x) Eigen::Map<Eigen::VectorXd>(x, n) = x0_;
    return true;
  }

  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = problem_->Objective(Eigen::Map<const Eigen::VectorXd>(x, n));
    return std::isfinite(f);
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    problem_->Gradient(Eigen::Map<const Eigen::VectorXd>(x, n), grad_);
    Eigen::Map<Eigen::VectorXd>(grad, n) = grad_;
    return grad_.allFinite();
  }

  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    problem_->Constraints(Eigen::Map<const Eigen::VectorXd>(x, n), g_);
    Eigen::Map<Eigen::VectorXd>(g, m) = g_;
    return g_.allFinite();
  }

  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index nele,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      for (int e = 0; e < nele; ++e) {
        rows[e] = jac_rows_[e];
        cols[e] = jac_cols_[e];
      }
      return true;
    }
    problem_->JacobianValues(Eigen::Map<const Eigen::VectorXd>(x, n), values_);
    std::copy(values_.begin(), values_.end(), values);
    return true;
  }

  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index m,
              const Ipopt::Number* lambda, bool, Ipopt::Index nele, Ipopt::Index* rows,
              Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      for (int e = 0; e < nele; ++e) {
        rows[e] = hess_rows_[e];
        cols[e] = hess_cols_[e];
      }
      return true;
    }
    problem_->HessianValues(Eigen::Map<const Eigen::VectorXd>(x, n), sigma,
                           Eigen::Map<const Eigen::VectorXd>(lambda, m), values_);
    std::copy(values_.begin(), values_.end(), values);
    return true;
  }

  // The wall-clock budget: Ipopt stops when this returns false.
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    if (budget_s_ > 0 && std::chrono::duration<double>(Clock::now() - start_).count() > budget_s_) {
      out_of_time_ = true;
      return false;
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    x_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    objective_ = obj;
  }

  NmpcProblem* problem_ = nullptr;
  int m_ = -1;
  std::vector<bool> fixed_;
  CapacityVector x0_, x_, grad_, g_;
  double budget_s_ = 0.0;
  Clock::time_point start_;
  std::vector<int> jac_rows_, jac_cols_, hess_rows_, hess_cols_;
  std::vector<double> values_;
  int iterations_ = 0;
  bool out_of_time_ = false;
  Ipopt::SolverReturn status_ = Ipopt::UNASSIGNED;
  double objective_ = 0.0;
};

}  // namespace

struct IpoptSolver::Impl {
  IpoptOptions options;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  /// One TNLP for every solve: Ipopt re-solves the same TNLP object with
  /// its NLP adapter's index maps kept (ReOptimizeTNLP,
  /// warm_start_same_structure) while the structure stays. Ipopt 3.11.9
  /// still repeats MUMPS's symbolic analysis on every solve (its MUMPS
  /// interface resets it on initialisation): 8% of static case 4's
  /// instructions (callgrind), which no option of 3.11 avoids.
  Ipopt::SmartPtr<NmpcTnlp> tnlp = new NmpcTnlp;
  bool solved_once = false;
};

namespace {

void TuneMalloc() {
  static const bool done = [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 128 << 20);
    mallopt(M_TOP_PAD, 16 << 20);
    return true;
  }();
  (void)done;
}

}  // namespace

IpoptSolver::IpoptSolver(const IpoptOptions& options) : impl_(new Impl) {
  if (options.tune_malloc) TuneMalloc();
  impl_->options = options;
  impl_->app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *impl_->app->Options();
  o.SetStringValue("sb", "yes");  // print_level 0 still prints the banner in 3.11
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("hessian_approximation", options.hessian);
  // The paper's weights: gradient-based scaling shrinks the objective ~80x
  // and lets the barrier dominate (BUILD-NOTES).
  o.SetStringValue("nlp_scaling_method", "none");
  o.SetIntegerValue("max_iter", options.max_iterations);
  o.SetNumericValue("tol", options.tolerance);
  o.SetStringValue("mu_strategy", options.mu_strategy);
  o.SetStringValue("mu_oracle", options.mu_oracle);
  o.SetNumericValue("mu_init", options.mu_init);
  o.SetNumericValue("bound_push", options.bound_push);
  o.SetNumericValue("bound_frac", options.bound_push);
  // Ipopt's MUMPS interface scales every KKT matrix (ICNTL(8) = 77,
  // automatic); Vigil's KKT systems are already well scaled (Qe, Qv and
  // the metre-sized distances), and skipping it is ~15% of a step.
  o.SetIntegerValue("mumps_scaling", options.mumps_scaling);
  o.SetNumericValue("constr_mult_init_max", options.least_square_multipliers ? 1000.0 : 0.0);
  if (options.fast_steps) {
    o.SetStringValue("fast_step_computation", "yes");
    o.SetIntegerValue("min_refinement_steps", 0);
    o.SetIntegerValue("max_soc", 0);
  }
  if (!options.derivative_test_file.empty()) {
    o.SetStringValue("derivative_test", "second-order");
    o.SetNumericValue("derivative_test_tol", 1e-4);
    // At the given point: Ipopt's default random perturbation (radius 10)
    // lands in the barrier's Taylor branch, where the curvature 2c/δ³
    // swamps forward differences.
    o.SetNumericValue("point_perturbation_radius", 0.0);
    o.SetStringValue("output_file", options.derivative_test_file);
    o.SetIntegerValue("file_print_level", 5);
  }
  VIGIL_DEMAND(impl_->app->Initialize() == Ipopt::Solve_Succeeded, "Ipopt rejected Vigil's options");
}

const IpoptOptions& IpoptSolver::options() const { return impl_->options; }

IpoptSolver::~IpoptSolver() { delete impl_; }

SolveResult IpoptSolver::Solve(NmpcProblem& problem, const Eigen::Ref<const Eigen::VectorXd>& x0, double budget_s,
                               Start from) {
  const auto start = Clock::now();
  NmpcTnlp* tnlp = GetRawPtr(impl_->tnlp);
  const bool same = tnlp->Prepare(problem, x0, budget_s < 0 ? impl_->options.wall_budget_s : budget_s) &&
                    impl_->solved_once && impl_->options.reuse_structure;
  impl_->app->Options()->SetStringValue("warm_start_same_structure", same ? "yes" : "no");
  const IpoptOptions& o = impl_->options;
  impl_->app->Options()->SetNumericValue("mu_init", from == Start::kNearSolution ? o.mu_init
                                                    : from == Start::kResumed      ? o.resume_mu_init
                                                                                   : o.cold_mu_init);
  const Ipopt::SmartPtr<Ipopt::TNLP> as_tnlp(tnlp);
  const Ipopt::ApplicationReturnStatus status =
      same ? impl_->app->ReOptimizeTNLP(as_tnlp) : impl_->app->OptimizeTNLP(as_tnlp);
  impl_->solved_once = true;
  SolveResult result;
  result.status = static_cast<int>(status);
  result.converged = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  result.out_of_time = tnlp->out_of_time_;
  result.iterations = tnlp->iterations_;
  result.objective = tnlp->objective_;
  if (tnlp->x_.size()) {
    result.x = tnlp->x_;
  } else {
    result.x = x0;
  }
  result.wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  result.message = result.converged ? "converged" : (result.out_of_time ? "out of time" : "not converged");
  return result;
}

}  // namespace vigil::control
