#include "control/horizon_qp.h"

#include <algorithm>
#include <cmath>

#include "robot/errors.h"

namespace vigil::control {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kStartSlack = 1e-3;
// The corrector's complementarity target, at least this fraction of the
// tolerance (Solve).
constexpr double kTargetFloor = 1e-2;

template <typename V>
V& Fit(V& v, int size) {
  if (v.size() != size) v.resize(size);
  return v;
}

}  // namespace

void HorizonQp::Resize(int Np_, int n_, int S_, int num_acc, int num_rows) {
  VIGIL_DEMAND(Np_ >= 1 && n_ >= 1 && S_ >= 0 && num_acc >= 0 && num_rows >= 0, "horizon QP sizes");
  Np = Np_;
  n = n_;
  S = S_;
  const int N = Np * n;
  Fit(h_v, N);
  H.resize(Np);
  for (auto& h : H) {
    if (h.rows() != n || h.cols() != n) h.resize(n, n);
  }
  Fit(h_s, S);
  Fit(c_v, N);
  Fit(c_s, S);
  Fit(lv, N);
  Fit(uv, N);
  Fit(ls, S);
  Fit(us, S);
  Fit(lq, N);
  Fit(uq, N);
  acc_index.resize(num_acc);
  Fit(la, num_acc);
  Fit(ua, num_acc);
  rows.resize(num_rows);
  if (row_gradients.rows() != n || row_gradients.cols() != num_rows) row_gradients.resize(n, num_rows);
}

double HorizonQpObjective(const HorizonQp& qp, const Eigen::Ref<const Eigen::VectorXd>& dv,
                          const Eigen::Ref<const Eigen::VectorXd>& ds, CapacityVector& q) {
  const int N = qp.N(), n = qp.n;
  q.resize(N);
  HorizonTimesT(qp.Np, n, qp.Ts, dv, q);
  double f = 0.5 * dv.dot(qp.h_v.cwiseProduct(dv)) + 0.5 * ds.dot(qp.h_s.cwiseProduct(ds)) + qp.c_v.dot(dv) +
             qp.c_s.dot(ds);
  for (int k = 0; k < qp.Np; ++k) f += 0.5 * q.segment(k * n, n).dot(qp.H[k].lazyProduct(q.segment(k * n, n)));
  return f;
}

// The constraint list: [0, N) velocity box, [N, N+S) slack box, [N+S,
// 2N+S) joint limits on Δq, then the acceleration rows, then the distance
// rows.
void HorizonQpSolver::Forward(const HorizonQp& qp, const CapacityVector& dv, const CapacityVector& ds,
                              CapacityVector& w) {
  const int N = qp.N(), S = qp.S, n = qp.n;
  w.head(N) = dv;
  w.segment(N, S) = ds;
  auto q = w.segment(N + S, N);
  HorizonTimesT(qp.Np, n, qp.Ts, dv, q);
  int j = 2 * N + S;
  for (int c : qp.acc_index) w[j++] = dv[c + n] - dv[c];
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    const HorizonDistanceRow& row = qp.rows[r];
    double value = qp.row_gradients.col(r).dot(q.segment((row.k - 1) * n, n));
    if (row.slack >= 0) value += row.slack_coefficient * ds[row.slack];
    w[j++] = value;
  }
}

void HorizonQpSolver::Adjoint(const HorizonQp& qp, const CapacityVector& y, CapacityVector& g_v,
                              CapacityVector& g_s) {
  const int N = qp.N(), S = qp.S, n = qp.n;
  g_v += y.head(N);
  g_s += y.segment(N, S);
  Fit(qbuf_, N) = y.segment(N + S, N);
  int j = 2 * N + S;
  for (int c : qp.acc_index) {
    g_v[c + n] += y[j];
    g_v[c] -= y[j];
    ++j;
  }
  for (size_t r = 0; r < qp.rows.size(); ++r, ++j) {
    const HorizonDistanceRow& row = qp.rows[r];
    qbuf_.segment((row.k - 1) * n, n) += y[j] * qp.row_gradients.col(r);
    if (row.slack >= 0) g_s[row.slack] += y[j] * row.slack_coefficient;
  }
  HorizonAddTransposeT(qp.Np, n, qp.Ts, qbuf_, g_v);
}

void HorizonQpSolver::HessianTimes(const HorizonQp& qp, const CapacityVector& dv, const CapacityVector& ds,
                                   CapacityVector& hv, CapacityVector& hs) {
  const int N = qp.N(), n = qp.n;
  hv = qp.h_v.cwiseProduct(dv);
  hs = qp.h_s.cwiseProduct(ds);
  Fit(qbuf_, N);
  HorizonTimesT(qp.Np, n, qp.Ts, dv, qbuf_);
  for (int k = 0; k < qp.Np; ++k) {
    Fit(block_, n).noalias() = qp.H[k] * qbuf_.segment(k * n, n);
    qbuf_.segment(k * n, n) = block_;
  }
  HorizonAddTransposeT(qp.Np, n, qp.Ts, qbuf_, hv);
}

void BandCholesky::Reset(int N, int p) {
  VIGIL_DEMAND(N >= 0 && p >= 0, "band matrix sizes");
  N_ = N;
  p_ = std::min(p, std::max(N - 1, 0));
  if (band_.rows() != p_ + 1 || band_.cols() != N_) band_.resize(p_ + 1, N_);
  band_.setZero();
}

bool BandCholesky::Factorise() {
  length_.resize(N_);
  // Right-looking, by columns: column j of L, then the rank-1 update of the
  // trailing band it touches (rows and columns j+1 … j+p). A column's
  // trailing zeros are cut off, and its zero entries update nothing: the
  // horizon's band is not full (a joint without acceleration rows couples
  // q(k) with q(k±1) only), and its factor keeps those zeros (the
  // envelope of each row is kept by Cholesky).
  for (int j = 0; j < N_; ++j) {
    const double pivot = band_(0, j);
    if (!(pivot > 0) || !std::isfinite(pivot)) return false;
    const double l = std::sqrt(pivot);
    double* col = band_.col(j).data();
    int len = std::min(p_, N_ - 1 - j);
    while (len > 0 && col[len] == 0.0) --len;
    length_[j] = len;
    col[0] = l;
    for (int i = 1; i <= len; ++i) col[i] /= l;
    for (int c = 1; c <= len; ++c) {
      const double f = col[c];
      if (f == 0.0) continue;
      // Column j + c from its diagonal, less column j's rows j + c … j + len.
      double* __restrict target = band_.col(j + c).data();
      const double* __restrict source = col + c;
      for (int i = 0; i <= len - c; ++i) target[i] -= source[i] * f;
    }
  }
  return true;
}

void BandCholesky::SolveInPlace(Eigen::Ref<Eigen::VectorXd> x) const {
  double* __restrict y = x.data();
  for (int j = 0; j < N_; ++j) {  // L·z = x
    const double* __restrict col = band_.col(j).data();
    const double z = y[j] / col[0];
    y[j] = z;
    const int len = length_[j];
    for (int i = 1; i <= len; ++i) y[j + i] -= col[i] * z;
  }
  for (int j = N_ - 1; j >= 0; --j) {  // Lᵀ·y = z: column j's dot product, in two sums
    const double* __restrict col = band_.col(j).data();
    const int len = length_[j];
    double even = 0.0, odd = 0.0;
    int i = 1;
    for (; i + 1 <= len; i += 2) {
      even += col[i] * y[j + i];
      odd += col[i + 1] * y[j + i + 1];
    }
    if (i <= len) even += col[i] * y[j + i];
    y[j] = (y[j] - even - odd) / col[0];
  }
}

bool HorizonQpSolver::Factorise(const HorizonQp& qp, const CapacityVector& D, bool regularise) {
  const int N = qp.N(), S = qp.S;
  const int acc0 = 2 * N + S, row0 = acc0 + static_cast<int>(qp.acc_index.size());
  // The slacks' diagonal, with their rows' terms.
  Fit(slack_diag_, S) = qp.h_s + D.segment(N, S);
  Fit(slack_coupling_, S).setZero();
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    const HorizonDistanceRow& row = qp.rows[r];
    if (row.slack < 0) continue;
    const double d = D[row0 + r];
    slack_diag_[row.slack] += d * row.slack_coefficient * row.slack_coefficient;
    slack_coupling_[row.slack] = d * row.slack_coefficient;
  }
  if (S > 0 && !(slack_diag_.minCoeff() > 0)) return false;
  // Each distance row's weight left after eliminating its slack (both
  // factorisations add it to its step's q-block).
  Fit(row_weight_, static_cast<int>(qp.rows.size()));
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    const HorizonDistanceRow& row = qp.rows[r];
    row_weight_[r] = D[row0 + r];
    if (row.slack >= 0) row_weight_[r] -= slack_coupling_[row.slack] * slack_coupling_[row.slack] / slack_diag_[row.slack];
  }
  if (!dense_) {
    FormBand(qp, D);
    if (M_q_.Factorise()) return true;
    // Rounding broke a pivot (the huge terms cancel in q-space: SolveRefined):
    // this QP goes on densely.
    dense_ = true;
  }
  return FactoriseDense(qp, D, regularise);
}

void HorizonQpSolver::FormBand(const HorizonQp& qp, const CapacityVector& D) {
  const int N = qp.N(), S = qp.S, n = qp.n, Np = qp.Np;
  const int acc0 = 2 * N + S;
  // M_q = W + T⁻ᵀBT⁻¹ (the file's comment), lower band, q(k) in block k − 1.
  M_q_.Reset(N, 2 * n);
  // W: each step's Hessian block, its joint-limit terms and its rows, each
  // with the weight left after eliminating its slack.
  for (int k = 0; k < Np; ++k) {
    const Eigen::MatrixXd& H = qp.H[k];
    for (int j = 0; j < n; ++j) {
      for (int i = j; i < n; ++i) M_q_.at(k * n + i, k * n + j) = H(i, j);
      M_q_.at(k * n + j, k * n + j) += D[N + S + k * n + j];
    }
  }
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    const double d = row_weight_[r];
    if (d <= 0) continue;
    const auto g = qp.row_gradients.col(r);
    const int o = (qp.rows[r].k - 1) * n;
    for (int j = 0; j < n; ++j) {
      const double dj = d * g[j];
      for (int i = j; i < n; ++i) M_q_.at(o + i, o + j) += dj * g[i];
    }
  }
  // B's velocity diagonal: b·Δv(j)² = (b/Ts²)·(Δq(j+1) − Δq(j))², with
  // Δq(0) = 0 (velocity block j is q-block j minus q-block j − 1).
  const double inv_Ts2 = 1.0 / (qp.Ts * qp.Ts);
  for (int c = 0; c < N; ++c) {
    const double b = (qp.h_v[c] + D[c]) * inv_Ts2;
    M_q_.at(c, c) += b;
    if (c >= n) {
      M_q_.at(c - n, c - n) += b;
      M_q_.at(c, c - n) -= b;
    }
  }
  // An acceleration row Δv_i(j+1) − Δv_i(j) = (Δq(j+2) − 2Δq(j+1) + Δq(j))/Ts:
  // d/Ts²·uuᵀ with u = (1, −2, 1) on q-blocks j+1, j, j−1 (the last absent for j = 0).
  int row = acc0;
  for (int c : qp.acc_index) {
    const double d = D[row++] * inv_Ts2;
    M_q_.at(c + n, c + n) += d;
    M_q_.at(c, c) += 4 * d;
    M_q_.at(c + n, c) -= 2 * d;
    if (c >= n) {
      M_q_.at(c - n, c - n) += d;
      M_q_.at(c, c - n) -= 2 * d;
      M_q_.at(c + n, c - n) += d;
    }
  }
}

bool HorizonQpSolver::FactoriseDense(const HorizonQp& qp, const CapacityVector& D, bool regularise) {
  const int N = qp.N(), S = qp.S, n = qp.n, Np = qp.Np;
  const int acc0 = 2 * N + S;
  // W_k: the step's Hessian block, its joint-limit terms and its rows, each
  // with the weight left after eliminating its slack.
  W_.resize(Np);
  for (int k = 0; k < Np; ++k) {
    W_[k] = qp.H[k];
    W_[k].diagonal() += D.segment(N + S + k * n, n);
  }
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    if (row_weight_[r] <= 0) continue;
    W_[qp.rows[r].k - 1].selfadjointView<Eigen::Lower>().rankUpdate(qp.row_gradients.col(r), row_weight_[r]);
  }
  // Suffix sums in place: W_[a] becomes Σ_{k ≥ a} W_[k], and block (a, b ≤ a)
  // of TᵀWT (velocity steps a, b; W_[k] belongs to q(k + 1)) is Ts²·W_[a].
  for (int k = Np - 2; k >= 0; --k) W_[k].triangularView<Eigen::Lower>() += W_[k + 1];
  if (M_.rows() != N) M_.resize(N, N);
  const double Ts2 = qp.Ts * qp.Ts;
  for (int a = 0; a < Np; ++a) {
    const Eigen::MatrixXd& P = W_[a];
    for (int b = 0; b < a; ++b) {
      // The full block below the diagonal (P is symmetric: its lower triangle mirrored).
      M_.block(a * n, b * n, n, n) = P.selfadjointView<Eigen::Lower>();
      M_.block(a * n, b * n, n, n) *= Ts2;
    }
    M_.block(a * n, a * n, n, n).triangularView<Eigen::Lower>() = Ts2 * P;
  }
  M_.diagonal() += qp.h_v + D.head(N);
  int j = acc0;
  for (int c : qp.acc_index) {
    const double d = D[j++];
    M_(c + n, c + n) += d;
    M_(c, c) += d;
    M_(c + n, c) -= d;
  }
  llt_.compute(M_);
  // Near the solution D spans many orders of magnitude (multiplier/slack
  // ratios up to ~1e18) and rounding can make the factorisation fail: a
  // primal regularisation, growing from 1e-14 of the largest diagonal
  // entry, perturbs the direction only (the residuals stay exact).
  const double scale = M_.diagonal().cwiseAbs().maxCoeff();
  for (double delta = 1e-14; regularise && llt_.info() != Eigen::Success && delta <= 1e-8; delta *= 100) {
    M_.diagonal().array() += delta * scale;
    llt_.compute(M_);
  }
  return llt_.info() == Eigen::Success;
}

void HorizonQpSolver::SolveNormal(const HorizonQp& qp, const CapacityVector& rv, const CapacityVector& rs,
                                  CapacityVector& dv, CapacityVector& ds) {
  const int N = qp.N(), S = qp.S, n = qp.n, Np = qp.Np;
  // The velocity system M·dv = rv − Tᵀ·g, g the slacks' terms in q-space
  // (g_s = D_r·c_r/Dss·rs_s on its row's gradient); qbuf_ = −g.
  Fit(qbuf_, N).setZero();
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    const HorizonDistanceRow& row = qp.rows[r];
    if (row.slack < 0) continue;
    const double f = slack_coupling_[row.slack] * rs[row.slack] / slack_diag_[row.slack];
    qbuf_.segment((row.k - 1) * n, n) -= f * qp.row_gradients.col(r);
  }
  Fit(dv, N);
  if (dense_) {
    dv = rv;
    HorizonAddTransposeT(Np, n, qp.Ts, qbuf_, dv);
    llt_.solveInPlace(dv);
    HorizonTimesT(Np, n, qp.Ts, dv, qbuf_);  // Δq
  } else {
    // With Δq = T·dv: M_q·Δq = T⁻ᵀ·rv − g, (T⁻ᵀr)(j) = (r(j) − r(j+1))/Ts.
    const double inv_Ts = 1.0 / qp.Ts;
    for (int c = 0; c < N; ++c) qbuf_[c] += (rv[c] - (c + n < N ? rv[c + n] : 0.0)) * inv_Ts;
    M_q_.SolveInPlace(qbuf_);  // Δq
    // dv = T⁻¹·Δq: dv(j) = (Δq(j+1) − Δq(j))/Ts, Δq(0) = 0.
    for (int c = 0; c < N; ++c) dv[c] = (qbuf_[c] - (c >= n ? qbuf_[c - n] : 0.0)) * inv_Ts;
  }
  // Back-substitution: ds_s = (rs_s − B_sᵀ·dv)/Dss_s.
  ds = rs;
  for (size_t r = 0; r < qp.rows.size(); ++r) {
    const HorizonDistanceRow& row = qp.rows[r];
    if (row.slack < 0) continue;
    ds[row.slack] -= slack_coupling_[row.slack] * qp.row_gradients.col(r).dot(qbuf_.segment((row.k - 1) * n, n));
  }
  for (int s = 0; s < S; ++s) ds[s] /= slack_diag_[s];
}

void HorizonQpSolver::SolveRefined(const HorizonQp& qp, const CapacityVector& rv, const CapacityVector& rs,
                                   double target, CapacityVector& dv, CapacityVector& ds) {
  // Iterative refinement: the residual of (H + CᵀDC)·d = r with the exact
  // operators, corrected with the same factorisation while it halves.
  // Near a solution D spans many orders of magnitude (multiplier/slack
  // ratios of 1e12 and more): the q-space band adds the huge velocity and
  // acceleration terms to entries where they cancel, and its digits go. If
  // refinement cannot recover them, the QP goes on with the dense
  // velocity-space factorisation, where the velocity box's terms stay on
  // the diagonal. The solve with the smallest residual is returned, from
  // either (a non-finite one never is, unless no solve was finite).
  double best = std::numeric_limits<double>::infinity();
  for (;;) {
    SolveNormal(qp, rv, rs, dv, ds);
    double last = std::numeric_limits<double>::infinity();
    for (int refinement = 0;; ++refinement) {
      HessianTimes(qp, dv, ds, res_v_, res_s_);
      Forward(qp, dv, ds, cw_);
      cw_.array() *= D_.array();
      Adjoint(qp, cw_, res_v_, res_s_);
      res_v_ = rv - res_v_;
      res_s_ = rs - res_s_;
      const double residual = std::max(res_v_.size() ? res_v_.lpNorm<Eigen::Infinity>() : 0.0,
                                       res_s_.size() ? res_s_.lpNorm<Eigen::Infinity>() : 0.0);
      if (residual <= target) return;
      if (residual < best) {
        best = residual;
        best_dv_ = dv;
        best_ds_ = ds;
      }
      if (!(residual < 0.5 * last) || refinement == kMaxRefinements) break;
      last = residual;
      SolveNormal(qp, res_v_, res_s_, cdv_, cds_);
      dv += cdv_;
      ds += cds_;
    }
    if (dense_ || !FactoriseDense(qp, D_)) break;
    dense_ = true;  // for the rest of this QP
  }
  if (best < std::numeric_limits<double>::infinity()) {
    dv = best_dv_;
    ds = best_ds_;
  }
}

bool HorizonQpSolver::HessianIsPositiveDefinite(const HorizonQp& qp) {
  const int m = 2 * qp.N() + qp.S + static_cast<int>(qp.acc_index.size() + qp.rows.size());
  Fit(D_, m).setZero();
  dense_ = !options_.band;
  // Without the regularisation: an indefinite Hessian would otherwise pass
  // once its diagonal had grown by up to 1e-8 of its largest entry (after
  // four more 100×100 factorisations).
  return Factorise(qp, D_, false);  // with D = 0 it also demands h_s > 0
}

bool HorizonQpSolver::SolveNormalEquations(const HorizonQp& qp, const Eigen::VectorXd& D, bool band,
                                           const Eigen::VectorXd& rv, const Eigen::VectorXd& rs, CapacityVector& dv,
                                           CapacityVector& ds) {
  VIGIL_DEMAND(D.size() == 2 * qp.N() + qp.S + static_cast<int>(qp.acc_index.size() + qp.rows.size()) &&
                   rv.size() == qp.N() && rs.size() == qp.S,
               "normal equations sized for the QP");
  D_ = D;
  dense_ = !band;
  if (!Factorise(qp, D_) || dense_ != !band) return false;
  rv_ = rv;
  rs_ = rs;
  SolveNormal(qp, rv_, rs_, dv, ds);
  return true;
}

HorizonQpResidual HorizonQpSolver::ResidualAtZero(const HorizonQp& qp, const HorizonQpSolution& mult) {
  const int N = qp.N(), S = qp.S;
  const int A = static_cast<int>(qp.acc_index.size()), R = static_cast<int>(qp.rows.size());
  VIGIL_DEMAND(mult.lambda_v.size() == N && mult.lambda_s.size() == S && mult.lambda_q.size() == N &&
                   mult.lambda_a.size() == A && mult.lambda_r.size() == R,
               "multipliers sized for the QP");
  const int m = 2 * N + S + A + R;
  Fit(y_, m) << mult.lambda_v, mult.lambda_s, mult.lambda_q, mult.lambda_a, mult.lambda_r;
  Fit(gv_, N) = -qp.c_v;
  Fit(gs_, S) = -qp.c_s;
  Adjoint(qp, y_, gv_, gs_);
  HorizonQpResidual r;
  r.stationarity = std::max(N ? gv_.lpNorm<Eigen::Infinity>() : 0.0, S ? gs_.lpNorm<Eigen::Infinity>() : 0.0);
  const auto side = [&](double lo, double hi, double lambda) {
    // At d = 0 the constraint's value is 0: lo ≤ 0 ≤ hi when met.
    r.primal = std::max({r.primal, lo, -hi});
    if (lambda > 0) r.complementarity = std::max(r.complementarity, lambda * std::abs(lo));
    if (lambda < 0) r.complementarity = std::max(r.complementarity, -lambda * std::abs(hi));
  };
  int j = 0;
  for (int i = 0; i < N; ++i) side(qp.lv[i], qp.uv[i], y_[j++]);
  for (int i = 0; i < S; ++i) side(qp.ls[i], qp.us[i], y_[j++]);
  for (int i = 0; i < N; ++i) side(qp.lq[i], qp.uq[i], y_[j++]);
  for (int i = 0; i < A; ++i) side(qp.la[i], qp.ua[i], y_[j++]);
  for (int i = 0; i < R; ++i) side(qp.rows[i].lower, kInf, y_[j++]);
  return r;
}

const HorizonQpSolution& HorizonQpSolver::Solve(const HorizonQp& qp, double tolerance) {
  const int N = qp.N(), S = qp.S, n = qp.n, Np = qp.Np;
  const int A = static_cast<int>(qp.acc_index.size()), R = static_cast<int>(qp.rows.size());
  VIGIL_DEMAND(qp.h_v.size() == N && static_cast<int>(qp.H.size()) == Np && qp.h_s.size() == S &&
                   qp.c_v.size() == N && qp.c_s.size() == S && qp.lv.size() == N && qp.uv.size() == N &&
                   qp.ls.size() == S && qp.us.size() == S && qp.lq.size() == N && qp.uq.size() == N &&
                   qp.la.size() == A && qp.ua.size() == A && qp.row_gradients.rows() == n &&
                   qp.row_gradients.cols() == R,
               "horizon QP sized consistently");
  const int m = 2 * N + S + A + R;
  HorizonQpSolution& sol = solution_;
  sol.iterations = 0;
  sol.dense_iterations = 0;
  dense_ = !options_.band;
  Fit(sol.dv, N).setZero();
  Fit(sol.ds, S).setZero();

  // Bounds of the constraint list, and which sides exist.
  Fit(lo_, m);
  Fit(hi_, m);
  lo_.head(N) = qp.lv;
  hi_.head(N) = qp.uv;
  lo_.segment(N, S) = qp.ls;
  hi_.segment(N, S) = qp.us;
  lo_.segment(N + S, N) = qp.lq;
  hi_.segment(N + S, N) = qp.uq;
  lo_.segment(2 * N + S, A) = qp.la;
  hi_.segment(2 * N + S, A) = qp.ua;
  hi_.tail(R).setConstant(kInf);
  slack_row_.assign(S, -1);
  for (int r = 0; r < R; ++r) {
    const HorizonDistanceRow& row = qp.rows[r];
    VIGIL_DEMAND(row.k >= 1 && row.k <= Np && row.slack < S, "horizon QP row indices");
    if (row.slack >= 0) {
      VIGIL_DEMAND(slack_row_[row.slack] < 0, "a slack in at most one row");
      slack_row_[row.slack] = r;
    }
    lo_[2 * N + S + A + r] = row.lower;
  }
  Fit(has_lo_, m);
  Fit(has_hi_, m);
  int sides = 0;
  double bound_scale = 0.0;
  for (int j = 0; j < m; ++j) {
    if (lo_[j] > hi_[j] || std::isnan(lo_[j]) || std::isnan(hi_[j])) {
      sol.status = QpStatus::kInfeasible;  // a constraint with no feasible value
      return sol;
    }
    has_lo_[j] = std::isfinite(lo_[j]) ? 1.0 : 0.0;
    has_hi_[j] = std::isfinite(hi_[j]) ? 1.0 : 0.0;
    sides += static_cast<int>(has_lo_[j] + has_hi_[j]);
    if (has_lo_[j] > 0) bound_scale = std::max(bound_scale, std::abs(lo_[j]));
    if (has_hi_[j] > 0) bound_scale = std::max(bound_scale, std::abs(hi_[j]));
    if (has_lo_[j] == 0) lo_[j] = 0.0;  // finite values for the masked arithmetic
    if (has_hi_[j] == 0) hi_[j] = 0.0;
  }
  const double cost_scale = std::max(qp.c_v.size() ? qp.c_v.lpNorm<Eigen::Infinity>() : 0.0,
                                     qp.c_s.size() ? qp.c_s.lpNorm<Eigen::Infinity>() : 0.0);

  // Start: d = 0, each side's slack its distance to the bound but at least
  // kStartSlack, its multiplier kStartSlack/slack (centred: every product
  // is kStartSlack; an infeasible start where d = 0 breaks a bound, which
  // the residuals carry). In an SQP d = 0 is the current iterate, and a
  // side nearly active there starts nearly active: this start instead of
  // slacks of at least 1 and multipliers 1 took the bench's static case 4
  // from 12.9 to 8.1 interior-point iterations per step, case 1 from 58.8
  // to 49.1, with the same errors and clearances (a floor of 1e-3 with
  // multipliers 1 failed on random QPs: not centred).
  Fit(w_, m);
  Forward(qp, sol.dv, sol.ds, w_);
  Fit(tl_, m) = ((w_ - lo_).cwiseMax(kStartSlack).array() * has_lo_.array() + (1.0 - has_lo_.array())).matrix();
  Fit(tu_, m) = ((hi_ - w_).cwiseMax(kStartSlack).array() * has_hi_.array() + (1.0 - has_hi_.array())).matrix();
  Fit(zl_, m) = (kStartSlack * tl_.cwiseInverse()).cwiseProduct(has_lo_);
  Fit(zu_, m) = (kStartSlack * tu_.cwiseInverse()).cwiseProduct(has_hi_);
  for (auto* v : {&D_, &y_, &rpl_, &rpu_, &rcl_, &rcu_, &dtl_, &dtu_, &dzl_, &dzu_, &cw_}) Fit(*v, m);
  for (auto* v : {&ddv_, &rv_, &hv_, &gv_, &res_v_, &cdv_}) Fit(*v, N);
  for (auto* v : {&dds_, &rs_, &hs_, &gs_, &res_s_, &cds_}) Fit(*v, S);

  sol.status = QpStatus::kMaxIterations;
  double mu = 0.0;
  // The normal equations' residual becomes the next iterate's stationarity
  // error: solved to well below the tolerance.
  const double refinement_target = 1e-2 * tolerance * (1.0 + cost_scale);
  // Solves for a direction, given the complementarity targets rcl_, rcu_;
  // fills ddv_, dds_, dtl_, dtu_, dzl_, dzu_. gv_, gs_: −r_d on entry.
  const auto direction = [&]() {
    // rhs = −r_d + Cᵀ[(rcl − zl·rpl)/tl − (rcu − zu·rpu)/tu]
    y_ = ((rcl_ - zl_.cwiseProduct(rpl_)).cwiseQuotient(tl_).cwiseProduct(has_lo_) -
          (rcu_ - zu_.cwiseProduct(rpu_)).cwiseQuotient(tu_).cwiseProduct(has_hi_));
    rv_ = gv_;
    rs_ = gs_;
    Adjoint(qp, y_, rv_, rs_);
    SolveRefined(qp, rv_, rs_, refinement_target, ddv_, dds_);
    Forward(qp, ddv_, dds_, y_);  // y_ = C·Δd
    dtl_ = (y_ + rpl_).cwiseProduct(has_lo_);
    dtu_ = (rpu_ - y_).cwiseProduct(has_hi_);
    dzl_ = (rcl_ - zl_.cwiseProduct(dtl_)).cwiseQuotient(tl_).cwiseProduct(has_lo_);
    dzu_ = (rcu_ - zu_.cwiseProduct(dtu_)).cwiseQuotient(tu_).cwiseProduct(has_hi_);
  };
  const auto max_step = [&](const CapacityVector& v, const CapacityVector& dv) {
    double alpha = 1.0;
    for (int j = 0; j < m; ++j) {
      if (dv[j] < 0) alpha = std::min(alpha, -v[j] / dv[j]);
    }
    return alpha;
  };
  const auto step_length = [&]() {
    return std::min({max_step(tl_, dtl_), max_step(tu_, dtu_), max_step(zl_, dzl_), max_step(zu_, dzu_)});
  };

  for (int it = 0;; ++it) {
    sol.iterations = it;
    // Residuals at the current point.
    Forward(qp, sol.dv, sol.ds, w_);
    rpl_ = (w_ - lo_ - tl_).cwiseProduct(has_lo_);
    rpu_ = (hi_ - w_ - tu_).cwiseProduct(has_hi_);
    HessianTimes(qp, sol.dv, sol.ds, hv_, hs_);
    y_ = zl_ - zu_;
    gv_ = -hv_ - qp.c_v;  // −r_d = −(H·d + c − Cᵀy)
    gs_ = -hs_ - qp.c_s;
    Adjoint(qp, y_, gv_, gs_);
    mu = sides > 0 ? (zl_.dot(tl_.cwiseProduct(has_lo_)) + zu_.dot(tu_.cwiseProduct(has_hi_))) / sides : 0.0;
    sol.dual_residual = std::max(gv_.size() ? gv_.lpNorm<Eigen::Infinity>() : 0.0,
                                 gs_.size() ? gs_.lpNorm<Eigen::Infinity>() : 0.0);
    sol.primal_residual = std::max(rpl_.lpNorm<Eigen::Infinity>(), rpu_.lpNorm<Eigen::Infinity>());
    // The largest product, not the average μ (a KKT point needs each).
    sol.complementarity = std::max(zl_.cwiseProduct(tl_).cwiseProduct(has_lo_).maxCoeff(),
                                   zu_.cwiseProduct(tu_).cwiseProduct(has_hi_).maxCoeff());
    if (!std::isfinite(sol.dual_residual) || !std::isfinite(sol.primal_residual) || !std::isfinite(mu)) {
      sol.status = QpStatus::kNumerical;
      break;
    }
    if (sol.dual_residual <= tolerance * (1.0 + cost_scale) &&
        sol.primal_residual <= tolerance * (1.0 + bound_scale) &&
        sol.complementarity <= tolerance) {
      sol.status = QpStatus::kSolved;
      break;
    }
    // Infeasible: the multipliers grow without bound while the primal
    // residual stays (a point meeting every constraint would bound them).
    const double z_max = std::max(zl_.lpNorm<Eigen::Infinity>(), zu_.lpNorm<Eigen::Infinity>());
    if (z_max > 1e10 * (1.0 + cost_scale) && sol.primal_residual > tolerance * (1.0 + bound_scale)) {
      sol.status = QpStatus::kInfeasible;
      break;
    }
    if (it >= options_.max_iterations) break;

    D_ = zl_.cwiseQuotient(tl_).cwiseProduct(has_lo_) + zu_.cwiseQuotient(tu_).cwiseProduct(has_hi_);
    if (!Factorise(qp, D_)) {
      sol.status = QpStatus::kNumerical;
      break;
    }
    // Predictor (affine scaling).
    rcl_ = -zl_.cwiseProduct(tl_).cwiseProduct(has_lo_);
    rcu_ = -zu_.cwiseProduct(tu_).cwiseProduct(has_hi_);
    direction();
    const double alpha_aff = step_length();
    const double mu_aff = sides > 0 ? ((zl_ + alpha_aff * dzl_).dot((tl_ + alpha_aff * dtl_).cwiseProduct(has_lo_)) +
                                       (zu_ + alpha_aff * dzu_).dot((tu_ + alpha_aff * dtu_).cwiseProduct(has_hi_))) /
                                          sides
                                    : 0.0;
    const double centring = mu > 0 ? std::pow(std::clamp(mu_aff / mu, 0.0, 1.0), 3) : 0.0;
    // Corrector: the centring target and the predictor's second-order term.
    // The target stays at or above 1e-2 of the tolerance (Ipopt's mu_min):
    // products far below it buy no accuracy, while the ratios z/t they
    // leave grow without bound and the normal equations lose the digits
    // the stationarity still needs (the dual residual then diverges).
    const double target = std::max(centring * mu, kTargetFloor * tolerance);
    rcl_ = (Eigen::VectorXd::Constant(m, target) - zl_.cwiseProduct(tl_) - dzl_.cwiseProduct(dtl_))
               .cwiseProduct(has_lo_);
    rcu_ = (Eigen::VectorXd::Constant(m, target) - zu_.cwiseProduct(tu_) - dzu_.cwiseProduct(dtu_))
               .cwiseProduct(has_hi_);
    direction();
    sol.dense_iterations += dense_;  // this iteration's solves ended on the dense system
    const double alpha = std::min(1.0, options_.step_fraction * step_length());
    sol.dv += alpha * ddv_;
    sol.ds += alpha * dds_;
    tl_ += alpha * dtl_;
    tu_ += alpha * dtu_;
    zl_ += alpha * dzl_;
    zu_ += alpha * dzu_;  // masked sides stay at slack 1, multiplier 0: their steps are 0
  }

  // Multipliers, split by kind (lower side positive, upper negative).
  y_ = zl_ - zu_;
  sol.lambda_v = y_.head(N);
  sol.lambda_s = y_.segment(N, S);
  sol.lambda_q = y_.segment(N + S, N);
  sol.lambda_a = y_.segment(2 * N + S, A);
  sol.lambda_r = y_.tail(R);
  sol.objective = HorizonQpObjective(qp, sol.dv, sol.ds, qbuf_);
  return sol;
}

}  // namespace vigil::control
