#include "control/horizon_qp.h"

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

namespace vigil::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The QP written out densely from its definition (horizon_qp.h), with no
// use of the solver's structure: z = [Δv, Δσ], constraint rows C·z in the
// solver's order (velocity box, slack box, Δq box, acceleration rows,
// distance rows).
struct DenseForm {
  Eigen::MatrixXd H, C;
  Eigen::VectorXd c, lo, hi;
};

DenseForm Densify(const HorizonQp& qp) {
  const int N = qp.N(), S = qp.S, n = qp.n, A = static_cast<int>(qp.acc_index.size());
  const int R = static_cast<int>(qp.rows.size());
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(N, N);
  for (int k = 1; k <= qp.Np; ++k) {
    for (int j = 0; j < k; ++j) T.block((k - 1) * n, j * n, n, n) = qp.Ts * Eigen::MatrixXd::Identity(n, n);
  }
  Eigen::MatrixXd Hq = Eigen::MatrixXd::Zero(N, N);
  for (int k = 0; k < qp.Np; ++k) Hq.block(k * n, k * n, n, n) = qp.H[k];
  DenseForm d;
  d.H = Eigen::MatrixXd::Zero(N + S, N + S);
  d.H.topLeftCorner(N, N) = Eigen::MatrixXd(qp.h_v.asDiagonal()) + T.transpose() * Hq * T;
  d.H.bottomRightCorner(S, S) = qp.h_s.asDiagonal();
  d.c.resize(N + S);
  d.c << qp.c_v, qp.c_s;
  const int m = 2 * N + S + A + R;
  d.C = Eigen::MatrixXd::Zero(m, N + S);
  d.lo.resize(m);
  d.hi.resize(m);
  d.C.topLeftCorner(N + S, N + S).setIdentity();
  d.C.block(N + S, 0, N, N) = T;
  d.lo << qp.lv, qp.ls, qp.lq, qp.la, Eigen::VectorXd::Zero(R);
  d.hi << qp.uv, qp.us, qp.uq, qp.ua, Eigen::VectorXd::Constant(R, kInf);
  for (int a = 0; a < A; ++a) {
    d.C(2 * N + S + a, qp.acc_index[a] + n) = 1.0;
    d.C(2 * N + S + a, qp.acc_index[a]) = -1.0;
  }
  for (int r = 0; r < R; ++r) {
    const int row = 2 * N + S + A + r;
    d.C.row(row).head(N) = qp.row_gradients.col(r).transpose() * T.middleRows((qp.rows[r].k - 1) * n, n);
    if (qp.rows[r].slack >= 0) d.C(row, N + qp.rows[r].slack) = qp.rows[r].slack_coefficient;
    d.lo[row] = qp.rows[r].lower;
  }
  return d;
}

// A random instance that is feasible by construction: the bounds are set
// around a random point z*, some of them absent.
HorizonQp RandomQp(std::mt19937& rng, int Np, int n, int S, int A, int R) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.05, 1.0);
  HorizonQp qp;
  qp.Resize(Np, n, S, A, R);
  qp.Ts = 0.1;
  const int N = qp.N();
  for (int j = 0; j < N; ++j) qp.h_v[j] = 0.5 + pos(rng);
  for (int k = 0; k < Np; ++k) {
    Eigen::MatrixXd B(n, n);
    for (int i = 0; i < n * n; ++i) B.data()[i] = u(rng);
    qp.H[k] = 30.0 * B * B.transpose();  // PSD, and singular for n > rank
    if (k % 2) qp.H[k].col(0).setZero(), qp.H[k].row(0).setZero();
  }
  for (int s = 0; s < S; ++s) qp.h_s[s] = s % 2 ? 0.0 : 2e4;
  Eigen::VectorXd v_star(N), s_star(S);
  for (int j = 0; j < N; ++j) qp.c_v[j] = 3.0 * u(rng), v_star[j] = u(rng);
  for (int s = 0; s < S; ++s) qp.c_s[s] = 1e3, s_star[s] = 0.5 * pos(rng);
  const auto around = [&](double x, double& lo, double& hi) {
    lo = u(rng) < -0.6 ? -kInf : x - 0.3 * pos(rng);
    hi = u(rng) < -0.6 ? kInf : x + 0.3 * pos(rng);
  };
  for (int j = 0; j < N; ++j) around(v_star[j], qp.lv[j], qp.uv[j]);
  for (int s = 0; s < S; ++s) qp.ls[s] = 0.0, qp.us[s] = s_star[s] + pos(rng);
  Eigen::VectorXd q_star(N);
  q_star.head(n) = qp.Ts * v_star.head(n);
  for (int k = 1; k < Np; ++k) q_star.segment(k * n, n) = q_star.segment((k - 1) * n, n) + qp.Ts * v_star.segment(k * n, n);
  for (int j = 0; j < N; ++j) around(q_star[j], qp.lq[j], qp.uq[j]);
  std::uniform_int_distribution<int> acc(0, (Np - 1) * n - 1);
  for (int a = 0; a < A; ++a) {
    qp.acc_index[a] = acc(rng);
    const double w = v_star[qp.acc_index[a] + n] - v_star[qp.acc_index[a]];
    around(w, qp.la[a], qp.ua[a]);
  }
  for (int r = 0; r < R; ++r) {
    HorizonDistanceRow& row = qp.rows[r];
    row.k = 1 + r % Np;
    row.slack = r < S ? r : -1;
    row.slack_coefficient = row.slack >= 0 ? 0.5 + pos(rng) : 0.0;
    for (int i = 0; i < n; ++i) qp.row_gradients(i, r) = u(rng);
    double w = qp.row_gradients.col(r).dot(q_star.segment((row.k - 1) * n, n));
    if (row.slack >= 0) w += row.slack_coefficient * s_star[row.slack];
    // Rows that the unconstrained optimum would break: lower bounds above
    // the random point's value by up to its slack's reach.
    row.lower = w - 0.02 * pos(rng);
  }
  return qp;
}

struct KktError {
  double stationarity = 0, primal = 0, sign = 0, complementarity = 0;
};

// The KKT conditions of the convex QP, from the dense form: they prove the
// point optimal, whichever method found it. Complementarity is λ·gap
// relative to max(1, |λ|): the gap itself where multipliers are large.
KktError Kkt(const DenseForm& d, const HorizonQpSolution& sol) {
  Eigen::VectorXd z(sol.dv.size() + sol.ds.size()), lambda(d.C.rows());
  z << sol.dv, sol.ds;
  lambda << sol.lambda_v, sol.lambda_s, sol.lambda_q, sol.lambda_a, sol.lambda_r;
  const Eigen::VectorXd w = d.C * z;
  KktError e;
  e.stationarity = (d.H * z + d.c - d.C.transpose() * lambda).lpNorm<Eigen::Infinity>();
  for (int j = 0; j < w.size(); ++j) {
    e.primal = std::max({e.primal, d.lo[j] - w[j], w[j] - d.hi[j]});
    // λ > 0 only with the lower side (finite and active), λ < 0 the upper.
    if (lambda[j] > 0) {
      e.sign = std::max(e.sign, std::isfinite(d.lo[j]) ? 0.0 : lambda[j]);
      if (std::isfinite(d.lo[j])) {
        e.complementarity = std::max(e.complementarity, lambda[j] * (w[j] - d.lo[j]) / std::max(1.0, lambda[j]));
      }
    } else if (lambda[j] < 0) {
      e.sign = std::max(e.sign, std::isfinite(d.hi[j]) ? 0.0 : -lambda[j]);
      if (std::isfinite(d.hi[j])) {
        e.complementarity = std::max(e.complementarity, -lambda[j] * (d.hi[j] - w[j]) / std::max(1.0, -lambda[j]));
      }
    }
  }
  return e;
}

// Random feasible instances of the NMPC's size and smaller: the solution
// meets the KKT conditions of the dense form of the same QP to 1e-7.
// Fails if the slack elimination, the q-space band T⁻ᵀBT⁻¹ (a velocity's
// or an acceleration row's coupling), or the adjoint's transposition is
// wrong (each was checked by breaking it: a missing Ts² factor left
// stationarity errors of ~1e-1; the acceleration row's (j+1, j−1) entry
// dropped, ~1e-2). Both factorisations: the q-space band (with its dense
// switch) and the dense velocity system throughout.
TEST(HorizonQpTest, RandomInstancesMeetTheKktConditionsOfTheirDenseForm) {
  for (const bool band : {true, false}) {
    std::mt19937 rng(7);
    HorizonQpOptions options;
    options.band = band;
    HorizonQpSolver solver(options);
    int solved = 0, total = 0, iterations = 0;
    for (const auto [Np, n, S, A, R] : {std::array{3, 2, 1, 2, 3}, std::array{4, 3, 2, 4, 5},
                                        std::array{10, 10, 8, 20, 16}, std::array{10, 10, 0, 0, 0}}) {
      for (int trial = 0; trial < 20; ++trial) {
        const HorizonQp qp = RandomQp(rng, Np, n, S, A, R);
        const HorizonQpSolution& sol = solver.Solve(qp);
        ++total;
        ASSERT_EQ(sol.status, QpStatus::kSolved) << "Np " << Np << " n " << n << " trial " << trial;
        ++solved;
        iterations += sol.iterations;
        const KktError e = Kkt(Densify(qp), sol);
        const double scale = 1.0 + qp.c_v.lpNorm<Eigen::Infinity>() + 1e3;
        EXPECT_LT(e.stationarity, 1e-7 * scale) << Np << "x" << n << " trial " << trial;
        EXPECT_LT(e.primal, 1e-7) << Np << "x" << n << " trial " << trial;
        EXPECT_EQ(e.sign, 0.0) << Np << "x" << n << " trial " << trial;
        EXPECT_LT(e.complementarity, 1e-7) << Np << "x" << n << " trial " << trial;
        EXPECT_TRUE(std::isfinite(sol.objective));
      }
    }
    std::printf("%s: %d of %d solved, %.1f iterations each\n", band ? "band" : "dense", solved, total,
                double(iterations) / total);
  }
}

// The band factorisation against Eigen's dense Cholesky on random
// positive definite band matrices, bandwidth 0 to beyond the size: the
// solutions agree to 1e-10 (relative), and an indefinite band matrix is
// refused. Fails if the trailing update stops one entry short of the band
// (checked).
TEST(HorizonQpTest, TheBandCholeskySolvesAsTheDenseOne) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  BandCholesky band;
  for (const auto [N, p] : {std::array{1, 0}, std::array{5, 0}, std::array{6, 2}, std::array{20, 4},
                            std::array{100, 20}, std::array{7, 12}}) {
    Eigen::MatrixXd G(N, N);
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < N; ++j) G(i, j) = std::abs(i - j) <= p / 2 ? normal(rng) : 0.0;
    }
    // GGᵀ has half-bandwidth 2·(p/2) ≤ p; the identity makes it definite.
    const Eigen::MatrixXd A = G * G.transpose() + Eigen::MatrixXd::Identity(N, N);
    band.Reset(N, p);
    for (int j = 0; j < N; ++j) {
      for (int i = j; i < N && i - j <= band.bandwidth(); ++i) band.at(i, j) = A(i, j);
    }
    ASSERT_TRUE(band.Factorise()) << N << " " << p;
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(N, [&] { return normal(rng); });
    Eigen::VectorXd x = b;
    band.SolveInPlace(x);
    const Eigen::VectorXd reference = A.llt().solve(b);
    EXPECT_LT((x - reference).norm(), 1e-10 * (1.0 + reference.norm())) << N << " " << p;
  }
  band.Reset(3, 1);
  band.at(0, 0) = 1.0;
  band.at(1, 0) = 2.0;  // [[1, 2], [2, 1]] is indefinite
  band.at(1, 1) = 1.0;
  band.at(2, 2) = 1.0;
  EXPECT_FALSE(band.Factorise());
}

// The normal equations (H + CᵀDC)·z = r of random QPs and weights D, solved
// once on the q-space band and once on the dense velocity system, against
// the test's own dense form (Densify): both within 1e-9 (relative). The
// interior-point method refines each solve and switches to the dense system
// where the band fails, so its KKT test above passes even with a wrong
// band; this one does not: dropping the acceleration row's (j+1, j−1) entry
// of the band, or its velocity coupling, fails here.
TEST(HorizonQpTest, TheBandAndTheDenseSystemSolveTheNormalEquations) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> weight(0.1, 10.0);
  std::normal_distribution<double> normal;
  HorizonQpSolver solver;
  for (const auto [Np, n, S, A, R] : {std::array{3, 2, 1, 2, 3}, std::array{10, 10, 8, 20, 16}}) {
    for (int trial = 0; trial < 5; ++trial) {
      const HorizonQp qp = RandomQp(rng, Np, n, S, A, R);
      const DenseForm d = Densify(qp);
      const int m = static_cast<int>(d.C.rows()), N = qp.N();
      Eigen::VectorXd D = Eigen::VectorXd::NullaryExpr(m, [&] { return weight(rng); });
      for (int j = 0; j < m; ++j) {
        if (!std::isfinite(d.lo[j]) && !std::isfinite(d.hi[j])) D[j] = 0.0;  // no side: no weight
      }
      const Eigen::VectorXd r = Eigen::VectorXd::NullaryExpr(N + S, [&] { return normal(rng); });
      const Eigen::MatrixXd K = d.H + d.C.transpose() * D.asDiagonal() * d.C;
      const Eigen::VectorXd reference = K.ldlt().solve(r);
      for (const bool band : {true, false}) {
        CapacityVector dv, ds;
        ASSERT_TRUE(solver.SolveNormalEquations(qp, D, band, r.head(N), r.tail(S), dv, ds));
        Eigen::VectorXd z(N + S);
        z << dv, ds;
        EXPECT_LT((z - reference).norm(), 1e-9 * (1.0 + reference.norm()))
            << (band ? "band " : "dense ") << Np << "x" << n << " trial " << trial;
      }
    }
  }
}

// Bounds that no point meets: Δq(1) = Ts·Δv(0) ≥ 1 with Δv(0) ≤ 5 at Ts
// 0.1. The solver says infeasible instead of returning a point.
TEST(HorizonQpTest, InfeasibleBoundsAreReported) {
  std::mt19937 rng(3);
  HorizonQp qp = RandomQp(rng, 3, 2, 0, 0, 0);
  qp.lv.setConstant(-kInf);
  qp.uv.setConstant(kInf);
  qp.lq.setConstant(-kInf);
  qp.uq.setConstant(kInf);
  qp.uv[0] = 5.0;
  qp.lq[0] = 1.0;
  HorizonQpSolver solver;  // the solution lives in the solver (a temporary's would dangle: ASan)
  const HorizonQpSolution& sol = solver.Solve(qp);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible);
}

}  // namespace
}  // namespace vigil::control
