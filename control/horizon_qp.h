#pragma once
/// @file
/// The quadratic program of one SQP iteration of the NMPC (control/
/// sqp_solver.h), in the horizon's own structure, and a primal–dual
/// interior-point method written for it.
///
/// Variables: the velocity steps Δv(0) … Δv(Np−1) (n each, N = Np·n) and
/// S soft-margin slacks Δσ. The positions are eliminated exactly (the
/// condensed form): Δq(k) = Ts·Σ_{j<k} Δv(j), k = 1 … Np, the linearised
/// dynamics (6) (which are linear, so this is no approximation). Written
/// T for this map, Δq = T·Δv.
///
///   min ½ Δvᵀ(diag(h_v) + Tᵀ blockdiag(H_1 … H_Np) T)Δv + ½ Σ h_σ Δσ² + c_vᵀΔv + c_σᵀΔσ
///   s.t. lv ≤ Δv ≤ uv, lσ ≤ Δσ ≤ uσ                  (boxes: velocity, ramps, terminal; slack range)
///        lq ≤ T·Δv ≤ uq                                (joint limits on q(k), eq. 7)
///        la ≤ Δv_i(k) − Δv_i(k−1) ≤ ua                 (acceleration rows along the plan)
///        aᵣᵀΔq(kᵣ) + cᵣ·Δσ_{sᵣ} ≥ lᵣ                    (linearised distance rows, eqs. 14–19)
///
/// Each H_k is the n×n block of step k (the whole Hessian must be positive
/// definite: HorizonQpSolver::HessianIsPositiveDefinite), each distance row
/// depends on one step's Δq(k) and at most one slack, and each slack on at
/// most one row.
///
/// The method solves its normal equations in q-space. Eliminating the
/// slacks row by row leaves the velocity system M = B + TᵀWT, with B the
/// velocity terms (diagonal, plus the acceleration rows: bidiagonal per
/// joint) and W = blockdiag(W_1 … W_Np) the q(k) terms (H_k, the joint
/// limits, the distance rows). M is dense, but with Δq = T·Δv it becomes
///   M_q = T⁻ᵀ·M·T⁻¹ = W + T⁻ᵀBT⁻¹,
/// and T⁻¹ is a difference (Δv(j) = (Δq(j+1) − Δq(j))/Ts): a velocity's
/// term couples q(j) with q(j+1), an acceleration row q(j−1), q(j), q(j+1).
/// So M_q is banded with half-bandwidth 2n (block pentadiagonal, its
/// off-diagonal blocks diagonal), and its Cholesky factor keeps that band:
/// O(N·(2n)²) per factorisation instead of O(N³/3) for the dense M — 2
/// solves per iteration (Mehrotra's predictor and corrector) on one
/// factorisation, each checked against the exact operators and refined.
///
/// The band has a price near a QP's solution, where the multiplier/slack
/// ratios D reach 1e12 and more: an active velocity bound's D, diagonal in
/// v-space, is a difference in q-space, and adding it to q(j)'s entries
/// rounds away what is left of them after it cancels. When a band pivot
/// fails or refinement cannot bring a solve's residual below 1e-2 of the
/// tolerance, that QP goes on with the dense velocity system (Cholesky of
/// the N×N M, built from suffix sums of W: block (a, b) of TᵀWT is
/// Ts²·Σ_{k>max(a,b)} W_k), where the velocity bounds stay on the diagonal.
/// In `vigil bench control` 0.1% of the interior-point iterations or fewer
/// run densely (`sqp_*_qp_dense_iteration_percent`). All storage is kept
/// between solves, the vectors sized by the rows and slacks included
/// (control/capacity_vector.h): a QP no larger than one solved before
/// allocates nothing.

#include <limits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "control/capacity_vector.h"

namespace vigil::control {

/// One linearised distance row: aᵀΔq(k) + c·Δσ_s ≥ lower (s < 0: no slack).
struct HorizonDistanceRow {
  int k = 1;  ///< Step 1 … Np.
  int slack = -1;
  double slack_coefficient = 0.0;
  double lower = 0.0;
};

/// The QP's data. Sizes are set by Resize; vectors hold ±infinity for an
/// absent bound.
struct HorizonQp {
  int Np = 0, n = 0, S = 0;
  double Ts = 0.0;
  CapacityVector h_v;               ///< N: the velocity Hessian's diagonal (> 0).
  std::vector<Eigen::MatrixXd> H;   ///< Np blocks n×n: H[k − 1] for q(k), symmetric.
  CapacityVector h_s;               ///< S: the slacks' Hessian diagonal (≥ 0).
  CapacityVector c_v, c_s;          ///< N, S: the linear cost, in the variables' own space.
  CapacityVector lv, uv, ls, us;    ///< Boxes on Δv (N) and Δσ (S).
  CapacityVector lq, uq;            ///< N: bounds on Δq = T·Δv; q(k) is block k − 1 (k = 1 … Np).
  /// Acceleration rows: index (k − 1)·n + i for Δv_i(k) − Δv_i(k−1), k = 1 … Np−1.
  std::vector<int> acc_index;
  CapacityVector la, ua;            ///< Per acceleration row.
  std::vector<HorizonDistanceRow> rows;
  CapacityMatrix row_gradients;     ///< n × rows: aᵣ in column r.

  int N() const { return Np * n; }
  /// Sets the sizes, keeping storage (no allocation for a size seen before).
  void Resize(int Np, int n, int S, int num_acc, int num_rows);
};

struct HorizonQpOptions {
  int max_iterations = 60;
  /// Converged when the residuals of stationarity and feasibility (scaled
  /// by 1 + the data's size) and the average complementarity are below.
  double tolerance = 1e-8;
  /// Fraction to the boundary for the step length.
  double step_fraction = 0.995;
  /// Start each QP on the q-space band (switching to the dense velocity
  /// system where the band loses its digits), or always dense (the
  /// reference, for tests and comparisons).
  bool band = true;
};

enum class QpStatus { kSolved, kInfeasible, kMaxIterations, kNumerical };

/// The solution: the step, and a multiplier per constraint, signed so that
/// the stationarity condition reads
///   H·d + c − (λ_v + Tᵀλ_q + Aᵀλ_a + Σ λ_r ∇rowᵣ) − λ_σ = 0,
/// positive where a lower bound is active and negative where an upper one is.
struct HorizonQpSolution {
  QpStatus status = QpStatus::kNumerical;
  int iterations = 0;
  int dense_iterations = 0;  ///< Iterations on the dense velocity system (the band's switch).
  CapacityVector dv, ds;
  CapacityVector lambda_v, lambda_s, lambda_q, lambda_a, lambda_r;
  double objective = 0.0;
  /// The final residuals (∞-norms): stationarity, feasibility, and the
  /// largest product of a multiplier and its slack.
  double dual_residual = 0.0, primal_residual = 0.0, complementarity = 0.0;
};

/// The KKT residuals (∞-norms) of the QP at d = 0 with given multipliers:
/// at an SQP iterate x, those of the NLP at x (control/sqp_solver.h).
struct HorizonQpResidual {
  double stationarity = 0.0;     ///< |c − Cᵀλ|
  double primal = 0.0;           ///< The largest bound that d = 0 breaks.
  double complementarity = 0.0;  ///< The largest |λ|·(distance to its bound).
};

/// The Cholesky factorisation L·Lᵀ of a symmetric positive definite band
/// matrix of half-bandwidth p (entries (i, j) with |i − j| > p are 0),
/// stored by columns: entry (i, j ≤ i) at band()(i − j, j). The factor
/// keeps the band. O(N·p²) per factorisation, O(N·p) per solve.
class BandCholesky {
 public:
  /// Sets the size and clears the matrix (storage kept for sizes seen before).
  void Reset(int N, int p);
  int size() const { return N_; }
  int bandwidth() const { return p_; }
  /// (p + 1) × N: the lower band, column by column; Factorise overwrites it
  /// with the factor.
  Eigen::MatrixXd& band() { return band_; }
  double& at(int i, int j) { return band_(i - j, j); }  ///< @pre 0 ≤ i − j ≤ p
  /// false (the matrix is left partly factorised) if a pivot is not > 0.
  bool Factorise();
  /// x ← (L·Lᵀ)⁻¹·x. @pre Factorise succeeded.
  void SolveInPlace(Eigen::Ref<Eigen::VectorXd> x) const;

 private:
  int N_ = 0, p_ = 0;
  Eigen::MatrixXd band_;
  std::vector<int> length_;  // per column of L: its last nonzero below the diagonal
};

class HorizonQpSolver {
 public:
  explicit HorizonQpSolver(const HorizonQpOptions& options = {}) : options_(options) {}
  /// @pre the QP's sizes are consistent (VIGIL_DEMAND) and each slack is in
  ///   at most one row.
  const HorizonQpSolution& Solve(const HorizonQp& qp) { return Solve(qp, options_.tolerance); }
  /// The same, to `tolerance` instead of the options'.
  const HorizonQpSolution& Solve(const HorizonQp& qp, double tolerance);
  const HorizonQpSolution& solution() const { return solution_; }
  /// Whether the QP's Hessian, diag(h_v) + TᵀHT with the slacks' diagonal,
  /// is positive definite (a Cholesky factorisation succeeds): then the QP
  /// is strictly convex even where some H_k are not.
  bool HessianIsPositiveDefinite(const HorizonQp& qp);
  /// Solves the normal equations (H + CᵀDC)·(dv, ds) = (rv, rs) of the
  /// constraint list's weights D (m ≥ 0, Solve's order) once: on the
  /// q-space band (no refinement, no switch) or on the dense velocity
  /// system. false if the factorisation fails. For tests of each.
  bool SolveNormalEquations(const HorizonQp& qp, const Eigen::VectorXd& D, bool band, const Eigen::VectorXd& rv,
                            const Eigen::VectorXd& rs, CapacityVector& dv, CapacityVector& ds);
  /// At d = 0 with the multipliers of `multipliers` (sized for this QP).
  HorizonQpResidual ResidualAtZero(const HorizonQp& qp, const HorizonQpSolution& multipliers);
  const HorizonQpOptions& options() const { return options_; }

 private:
  // The constraints as one list of m = 2N + S + A + R values w = C·d, with
  // lower and upper sides (absent sides are masked: slack 1, multiplier 0).
  void Forward(const HorizonQp& qp, const CapacityVector& dv, const CapacityVector& ds, CapacityVector& w);
  // g_v += Cᵀy (velocity part), g_s += Cᵀy (slack part).
  void Adjoint(const HorizonQp& qp, const CapacityVector& y, CapacityVector& g_v, CapacityVector& g_s);
  // H·d.
  void HessianTimes(const HorizonQp& qp, const CapacityVector& dv, const CapacityVector& ds, CapacityVector& hv,
                    CapacityVector& hs);
  // Factorises H + CᵀDC with the slacks eliminated (the q-space band, or
  // the dense velocity system once the band has failed in this QP); false
  // if not positive definite. `regularise`: the dense system may add a
  // growing primal regularisation where rounding breaks its Cholesky
  // (an interior-point direction), or not (a test of definiteness).
  bool Factorise(const HorizonQp& qp, const CapacityVector& D, bool regularise = true);
  void FormBand(const HorizonQp& qp, const CapacityVector& D);
  bool FactoriseDense(const HorizonQp& qp, const CapacityVector& D, bool regularise = true);
  // Solves (H + CᵀDC)(dv, ds) = (rv, rs) with the factorisation.
  void SolveNormal(const HorizonQp& qp, const CapacityVector& rv, const CapacityVector& rs, CapacityVector& dv,
                   CapacityVector& ds);

  // SolveNormal, then iterative refinement against the exact operators.
  // Stops when the residual's ∞-norm is below target; otherwise refines
  // while it halves (at most kMaxRefinements), then tries the dense system,
  // and returns the best solve.
  void SolveRefined(const HorizonQp& qp, const CapacityVector& rv, const CapacityVector& rs, double target,
                    CapacityVector& dv, CapacityVector& ds);
  static constexpr int kMaxRefinements = 3;

  HorizonQpOptions options_;
  HorizonQpSolution solution_;
  // Workspace, kept between solves.
  CapacityVector lo_, hi_, has_lo_, has_hi_;
  CapacityVector w_, tl_, tu_, zl_, zu_, D_, y_, rpl_, rpu_, rcl_, rcu_;
  CapacityVector dtl_, dtu_, dzl_, dzu_, ddv_, dds_, rv_, rs_, hv_, hs_, gv_, gs_;
  CapacityVector res_v_, res_s_, cdv_, cds_, cw_;  // the refinement's residual and correction
  CapacityVector best_dv_, best_ds_;               // its best solve so far
  CapacityVector slack_diag_, slack_coupling_;  // per slack: its diagonal, and its row's D·c
  CapacityVector row_weight_;                    // per distance row: D after its slack's elimination
  std::vector<int> slack_row_;                    // per slack: its row (−1: none)
  BandCholesky M_q_;                              // the normal equations in q-space
  bool dense_ = false;                            // this QP factorises densely (SolveRefined)
  std::vector<Eigen::MatrixXd> W_;                // per step: H_k + the q-space terms (dense)
  Eigen::MatrixXd M_;                             // the velocity system (dense)
  Eigen::LLT<Eigen::MatrixXd> llt_;
  CapacityVector qbuf_;                          // N: a q-space vector
  CapacityVector block_;                         // n: one step's product
};

/// Δq = T·dv: q's block k − 1 (for q(k)) is Ts·Σ_{j ≤ k−1} dv(j), the
/// prefix sums over the horizon (dv and q: Np·n, step-major).
template <typename In, typename Out>
void HorizonTimesT(int Np, int n, double Ts, const In& dv, Out&& q) {
  for (int i = 0; i < n; ++i) q[i] = Ts * dv[i];
  for (int k = 1; k < Np; ++k) {
    for (int i = 0; i < n; ++i) q[k * n + i] = q[(k - 1) * n + i] + Ts * dv[k * n + i];
  }
}

/// g_v += Tᵀ·g: block j of Tᵀg is Ts·Σ_{k ≥ j} g's block k (suffix sums).
/// g is overwritten by its suffix sums.
template <typename G, typename Out>
void HorizonAddTransposeT(int Np, int n, double Ts, G&& g, Out&& g_v) {
  for (int k = Np - 2; k >= 0; --k) {
    for (int i = 0; i < n; ++i) g[k * n + i] += g[(k + 1) * n + i];
  }
  for (int j = 0; j < Np * n; ++j) g_v[j] += Ts * g[j];
}

/// The QP's objective at (dv, ds); q_work holds T·dv after (no allocation
/// once it is sized N).
double HorizonQpObjective(const HorizonQp& qp, const Eigen::Ref<const Eigen::VectorXd>& dv,
                          const Eigen::Ref<const Eigen::VectorXd>& ds, CapacityVector& q_work);
inline double HorizonQpObjective(const HorizonQp& qp, const Eigen::Ref<const Eigen::VectorXd>& dv,
                                 const Eigen::Ref<const Eigen::VectorXd>& ds) {
  CapacityVector q_work;
  return HorizonQpObjective(qp, dv, ds, q_work);
}

}  // namespace vigil::control
