#include "control/nmpc_problem.h"

#include <functional>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/default_robot.h"
#include "tests/test_utils.h"

namespace vigil::control {
namespace {

// A short horizon keeps the finite differences cheap; obstacles near the
// arm make the barrier, and one overlapping pair its Taylor branch, matter.
class NmpcProblemTest : public ::testing::Test {
 protected:
  NmpcProblemTest() : model_(testing::DefaultRobotWithoutMeshes()) {
    settings_.Np = 3;
    settings_.row_activation_m = -1.0;  // every row: the derivatives of all of them
    problem_ = std::make_unique<NmpcProblem>(model_, settings_);
    robot::Data data(model_);
    robot::ForwardKinematics(model_, data, model_.home);
    robot::ComputeSphereCentres(model_, data);
    input_.q0 = model_.home;
    input_.v0 = Eigen::VectorXd::Constant(model_.num_dofs(), 0.05);
    const Eigen::Matrix<double, 7, 1> y0 = robot::EndEffectorPoseVector(model_, data);
    for (int k = 1; k <= settings_.Np; ++k) {
      Eigen::Matrix<double, 7, 1> y = y0;
      y[0] += 0.02 * k;
      input_.y_ref.push_back(y);
    }
    const int tip = model_.num_spheres() - 1;
    input_.obstacles.push_back({tip, data.p_WS.col(tip) + Eigen::Vector3d(0.25, 0, 0), 0.0866, 0.0});
    input_.obstacles.push_back({20, data.p_WS.col(20) + Eigen::Vector3d(0, 0.3, 0.1), 0.0866, 0.35});
    input_.obstacles.push_back({5, data.p_WS.col(5) + Eigen::Vector3d(0.05, 0, 0), 0.0866, 0.0});  // overlapping
    problem_->SetInput(input_);
  }

  Eigen::VectorXd RandomX(std::mt19937_64& rng) const {
    std::normal_distribution<double> noise(0.0, 0.05);
    Eigen::VectorXd x = problem_->InitialGuess();
    for (int i = 0; i < x.size(); ++i) x[i] += noise(rng);
    return x;
  }

  robot::Model model_;
  NmpcSettings settings_;
  NmpcInput input_;
  std::unique_ptr<NmpcProblem> problem_;
};

// WithSlacks writes `full`: an x that views full's storage would be moved
// or overwritten under it, and is refused. Fails if the check compared
// only the first entries' addresses (a segment of full starting later).
TEST_F(NmpcProblemTest, WithSlacksRefusesAViewOfItsOutput) {
  CapacityVector full = problem_->InitialGuess();
  const int traj = problem_->num_trajectory_variables();
  ASSERT_GT(full.size(), traj);
  EXPECT_DEATH(problem_->WithSlacks(full.segment(1, traj), full), "WithSlacks into its own argument");
  CapacityVector other;
  problem_->WithSlacks(full, other);  // distinct storage: fine
  EXPECT_EQ(Eigen::VectorXd(other), Eigen::VectorXd(full));
}

TEST_F(NmpcProblemTest, SizesAndPruning) {
  const int n = model_.num_dofs();
  EXPECT_EQ(problem_->num_trajectory_variables(), 2 * 3 * n);
  EXPECT_EQ(problem_->num_variables(), 2 * 3 * n + 8);  // a slack per obstacle row
  EXPECT_EQ(problem_->num_self_collision_constraints(), 3 * 1044);
  // Eq. (23) with Ts = 0.1, T_safety = 0.2: T_O = 0 constrains k = 1..3,
  // T_O = 0.35 only k = 2, 3.
  EXPECT_EQ(problem_->num_obstacle_constraints(), 3 + 2 + 3);
  // Every row (row_activation_m < 0): the acceleration rows of k = 1, 2.
  EXPECT_EQ(problem_->num_acceleration_constraints(), 2 * n);
  EXPECT_EQ(problem_->num_constraints(), 3 * n + 2 * n + 3 * 1044 + 8);
  std::vector<int> rows, cols;
  problem_->JacobianStructure(rows, cols);
  std::vector<double> values;
  problem_->JacobianValues(problem_->InitialGuess(), values);
  EXPECT_EQ(rows.size(), values.size());
  // With activation, a joint's rows enter once an iterate moves it faster
  // than 0.4·a_max·Ts (the fixture's v0 = 0.05 is slower for every joint).
  NmpcSettings lazy = settings_;
  lazy.row_activation_m = 0.02;
  NmpcProblem problem(model_, lazy);
  problem.SetInput(input_);
  // The base joints (a_max·Ts = 0.1 m/s; v0 = 0.05 > 0.04) from the start.
  EXPECT_EQ(problem.num_acceleration_constraints(), 3 * 2);
  Eigen::VectorXd x = problem.InitialGuess();
  x[problem.v_index(1) + 4] = 0.5 * 0.1 * model_.dofs[4].a_max;
  const NmpcProblem::RowCheck check = problem.ActivateRows(x);
  EXPECT_EQ(problem.num_acceleration_constraints(), 3 * 2 + 2);  // and joint 4's two
  EXPECT_EQ(check.violated, 0);
  x[problem.v_index(1) + 4] = 1.01 * 0.1 * model_.dofs[4].a_max;
  EXPECT_EQ(problem.ActivateRows(x).violated, 2);
}

// A new input starts from no active row: rows active in the last step's
// NLP are gone when nothing is near this step's initial guess, and after
// SetInput(…, false) until ActivateRows. Catches: the active lists rebuilt
// only when a row is added (the last step's obstacle rows stayed in the
// NLP, their indices into this step's candidates, and out of range when
// there are fewer: 3 obstacle rows here for none).
TEST_F(NmpcProblemTest, ANewInputStartsWithoutTheLastStepsRows) {
  NmpcSettings lazy = settings_;
  lazy.row_activation_m = 0.02;
  NmpcProblem problem(model_, lazy);
  NmpcInput near = input_;
  near.v0.setZero();
  problem.SetInput(near);
  ASSERT_GT(problem.num_obstacle_constraints(), 0);  // the overlapping pair's rows
  NmpcInput far = near;
  far.obstacles.clear();
  problem.SetInput(far);
  EXPECT_EQ(problem.num_obstacle_constraints(), 0);
  EXPECT_EQ(problem.num_self_collision_constraints(), 0);  // home: no pair within 2 cm
  EXPECT_EQ(problem.num_acceleration_constraints(), 0);    // at rest
  EXPECT_EQ(problem.num_constraints(), lazy.Np * model_.num_dofs());
  // Deferred activation: nothing until the caller's ActivateRows.
  problem.SetInput(near, false);
  EXPECT_EQ(problem.num_constraints(), lazy.Np * model_.num_dofs());
  problem.ActivateRows(problem.InitialGuess());
  EXPECT_GT(problem.num_obstacle_constraints(), 0);
}

// ActivateRows' broad phase (link pairs, then spheres, by the triangle
// inequality) against every self-collision pair's distance from the
// robot's own kinematics: the same rows become active and the same are
// counted violated, over folded random configurations where many pairs
// come near. Mutations that fail it: a link's radius left out of either
// skip test (the sphere test without B's radius: 99 rows active instead of
// 111 in trial 5; the link test without A's: none), or the skip compared
// against the group's smallest bound instead of its largest (127 for 129).
TEST_F(NmpcProblemTest, SelfCollisionRowsActivateAsTheirDistancesSay) {
  const int n = model_.num_dofs();
  NmpcSettings lazy = settings_;
  lazy.row_activation_m = 0.02;
  NmpcInput input = input_;
  input.obstacles.clear();
  input.v0.setZero();  // the initial guess stays at q0; no acceleration row is near
  std::mt19937_64 rng(11);
  std::normal_distribution<double> fold(0.0, 0.9);
  robot::Data data(model_);
  const auto distances = [&](const Eigen::VectorXd& q) {
    robot::ForwardKinematics(model_, data, q);
    robot::ComputeSphereCentres(model_, data);
    std::vector<double> d;
    for (const robot::SelfCollisionPair& pair : model_.self_collision_pairs) {
      d.push_back((data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm());
    }
    return d;
  };
  int near_rows = 0, violated_rows = 0;
  for (int trial = 0; trial < 20; ++trial) {
    input.q0 = model_.home;
    for (int i = 3; i < n; ++i) input.q0[i] += fold(rng);
    input.q0 = input.q0.cwiseMax(model_.q_min()).cwiseMin(model_.q_max());
    NmpcProblem problem(model_, lazy);
    problem.SetInput(input);
    Eigen::VectorXd x = problem.InitialGuess().head(problem.num_trajectory_variables());
    for (int k = 1; k <= lazy.Np; ++k) {
      Eigen::VectorXd q = input.q0;
      for (int i = 3; i < n; ++i) q[i] += 0.3 * fold(rng);
      x.segment(problem.q_index(k), n) = q.cwiseMax(model_.q_min()).cwiseMin(model_.q_max());
    }
    // Brute force: a row's bound is min(min_distance, its distance at q0);
    // it is active when within 2 cm of it at q0 (the initial guess) or at
    // x, and violated when more than 1e-4 below it at x.
    const std::vector<double> now = distances(input.q0);
    int expected_active = 0, expected_violated = 0;
    for (int k = 1; k <= lazy.Np; ++k) {
      const std::vector<double> d = distances(x.segment(problem.q_index(k), n));
      for (size_t p = 0; p < d.size(); ++p) {
        const double bound = std::min(model_.self_collision_pairs[p].min_distance, now[p]);
        expected_active += now[p] - bound < 0.02 || d[p] - bound < 0.02;
        expected_violated += d[p] < bound - 1e-4;
      }
    }
    const NmpcProblem::RowCheck check = problem.ActivateRows(x);
    EXPECT_EQ(problem.num_self_collision_constraints(), expected_active) << "trial " << trial;
    EXPECT_EQ(check.violated, expected_violated) << "trial " << trial;
    near_rows += expected_active;
    violated_rows += expected_violated;
  }
  // The configurations do bring pairs near (else the test shows nothing).
  EXPECT_GT(near_rows, 200);
  EXPECT_GT(violated_rows, 20);
}

TEST_F(NmpcProblemTest, VelocityBoundsRampFromTheMeasuredVelocity) {
  CapacityVector lo, hi;
  problem_->VariableBounds(lo, hi);
  const int n = model_.num_dofs();
  for (int i = 0; i < n; ++i) {
    // Eqs. (9)-(10) with (k + 1)·Ts: the applied v(0) is within Ts·a_max of
    // v0; the terminal condition |v(k)| ≤ (Np − k)·a_max·Ts (Np = 3).
    const double a = model_.dofs[i].a_max, vm = model_.dofs[i].v_max;
    EXPECT_NEAR(lo[problem_->v_index(0) + i], std::max({-vm, -0.3 * a, 0.05 - 0.1 * a}), 1e-12);
    EXPECT_NEAR(hi[problem_->v_index(0) + i], std::min({vm, 0.3 * a, 0.05 + 0.1 * a}), 1e-12);
    EXPECT_NEAR(hi[problem_->v_index(1) + i], std::min({vm, 0.2 * a, 0.05 + 0.2 * a}), 1e-12);
    EXPECT_NEAR(hi[problem_->v_index(2) + i], std::min({vm, 0.1 * a, 0.05 + 0.3 * a}), 1e-12);
    EXPECT_NEAR(lo[problem_->v_index(2) + i], std::max({-vm, -0.1 * a, 0.05 - 0.3 * a}), 1e-12);
    EXPECT_EQ(lo[problem_->q_index(1) + i], model_.dofs[i].q_min);
  }
  // A measured velocity beyond the limit cannot invert the bounds.
  NmpcInput fast = input_;
  fast.v0 = 2.0 * model_.v_max();
  problem_->SetInput(fast);
  problem_->VariableBounds(lo, hi);
  EXPECT_TRUE((lo.array() <= hi.array()).all());
  EXPECT_TRUE((hi.head(n).array() <= model_.v_max().array()).all());
}

using testing::NumericJacobian;

TEST_F(NmpcProblemTest, GradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd x = RandomX(rng);
    CapacityVector grad;
    problem_->Gradient(x, grad);
    const Eigen::MatrixXd numeric = NumericJacobian(x, [&](const Eigen::VectorXd& y) {
      return Eigen::VectorXd::Constant(1, problem_->Objective(y));
    });
    // Entry by entry: the overlapping pair's barrier makes some entries
    // huge, and the objective's size leaves ~3e-3 of round-off in the differences.
    for (int i = 0; i < grad.size(); ++i) {
      ASSERT_LE(std::abs(grad[i] - numeric(0, i)), 1e-6 * std::abs(numeric(0, i)) + 1e-2) << "entry " << i;
    }
  }
}

TEST_F(NmpcProblemTest, JacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(2);
  const Eigen::VectorXd x = RandomX(rng);
  std::vector<int> rows, cols;
  std::vector<double> values;
  problem_->JacobianStructure(rows, cols);
  problem_->JacobianValues(x, values);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(problem_->num_constraints(), problem_->num_variables());
  for (size_t e = 0; e < values.size(); ++e) J(rows[e], cols[e]) += values[e];
  const Eigen::MatrixXd numeric = NumericJacobian(x, [&](const Eigen::VectorXd& y) {
    CapacityVector g;
    problem_->Constraints(y, g);
    return g;
  });
  EXPECT_LT((J - numeric).cwiseAbs().maxCoeff(), 1e-6);
}

// σ∇²f + Σλ∇²g against finite differences of σ∇f + Jᵀλ.
TEST_F(NmpcProblemTest, HessianMatchesFiniteDifferences) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  const Eigen::VectorXd x = RandomX(rng);
  Eigen::VectorXd lambda(problem_->num_constraints());
  for (int i = 0; i < lambda.size(); ++i) lambda[i] = normal(rng);
  const double sigma = 0.7;
  std::vector<int> rows, cols, jr, jc;
  std::vector<double> values, jv;
  problem_->HessianStructure(rows, cols);
  problem_->HessianValues(x, sigma, lambda, values);
  ASSERT_EQ(rows.size(), values.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(problem_->num_variables(), problem_->num_variables());
  for (size_t e = 0; e < values.size(); ++e) {
    ASSERT_GE(rows[e], cols[e]);  // lower triangle
    H(rows[e], cols[e]) += values[e];
    if (rows[e] != cols[e]) H(cols[e], rows[e]) += values[e];
  }
  problem_->JacobianStructure(jr, jc);
  const Eigen::MatrixXd expected = NumericJacobian(x, [&](const Eigen::VectorXd& y) {
    CapacityVector grad;
    problem_->Gradient(y, grad);
    grad *= sigma;
    problem_->JacobianValues(y, jv);
    for (size_t e = 0; e < jv.size(); ++e) grad[jc[e]] += lambda[jr[e]] * jv[e];
    return grad;
  });
  // Entries span many orders of magnitude (the barrier's Taylor branch of
  // the overlapping pair, the slacks' L2 term): compare each entry to its
  // own size.
  for (int i = 0; i < H.rows(); ++i) {
    for (int j = 0; j < H.cols(); ++j) {
      ASSERT_LE(std::abs(H(i, j) - expected(i, j)), 1e-7 * std::abs(expected(i, j)) + 0.1)
          << "entry " << i << ", " << j << ": " << H(i, j) << " vs " << expected(i, j);
    }
  }
}

// Each cost term alone (every other weight zero), and each constraint
// kind alone (σ = 0, random multipliers on its rows only), against finite
// differences with a tolerance relative to the largest entry (1e-5): a
// term whose gradient or Hessian is dropped leaves the analytic side zero
// and fails. The fixture's deep overlap (its Taylor branch dominates the
// entries) is left out, so every term's entries are of moderate size.
// Mutations tried (each failed here): the home-posture term dropped from
// the gradient, and from the Hessian; the terminal factor R_e dropped from
// the pose Hessian; the slack's L2 term dropped from the Hessian; the
// obstacle rows' second-derivative term dropped; and, of the barrier in
// distance units, each of its three Hessian terms dropped (φ''∇h∇hᵀ, the
// tangential φ'·Jᵀ(I − nnᵀ)J/|Δ|, the kinematic φ'·Σ n_c∇²p_c; each also
// fails HessianMatchesFiniteDifferences).
TEST_F(NmpcProblemTest, EveryTermsDerivativesAloneMatchFiniteDifferences) {
  struct Term {
    const char* name;
    std::function<void(NmpcSettings&)> keep;
  };
  const auto none = [](NmpcSettings& s) {
    s.Qv = s.Qq = s.Qq_base = s.Qe_position = s.Qe_orientation = s.Re_factor = s.Rq = 0.0;
    s.c_obstacle = s.slack_l1 = s.slack_l2 = 0.0;
  };
  const std::vector<Term> terms = {
      {"velocity", [](NmpcSettings& s) { s.Qv = 5.0; }},
      {"home posture", [](NmpcSettings& s) { s.Qq = 0.01; }},
      {"position", [](NmpcSettings& s) { s.Qe_position = 200.0; }},
      {"orientation", [](NmpcSettings& s) { s.Qe_orientation = 150.0; }},
      {"terminal pose", [](NmpcSettings& s) { s.Qe_position = 200.0, s.Re_factor = 100.0; }},
      {"terminal posture", [](NmpcSettings& s) { s.Rq = 0.5; }},
      {"obstacle cost", [](NmpcSettings& s) { s.c_obstacle = 0.1; }},
      {"slack", [](NmpcSettings& s) { s.slack_l1 = 1e3, s.slack_l2 = 1e4; }},
  };
  NmpcInput input = input_;
  input.obstacles.pop_back();  // the deep overlap
  // Close enough that the barrier and the soft rows act.
  input.obstacles[0].p_O -= Eigen::Vector3d(0.08, 0, 0);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  const auto compare = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const std::string& what) {
    const double scale = b.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 1e-8) << what << ": the term is zero here (the test would be vacuous)";
    EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-5 * scale) << what;
  };
  for (const Term& term : terms) {
    NmpcSettings settings = settings_;
    none(settings);
    term.keep(settings);
    NmpcProblem problem(model_, settings);
    problem.SetInput(input);
    Eigen::VectorXd x = problem.InitialGuess();
    for (int i = 0; i < x.size(); ++i) x[i] += 0.05 * normal(rng);
    for (int i = problem.num_trajectory_variables(); i < x.size(); ++i) x[i] = 0.01 + 0.01 * std::abs(normal(rng));
    CapacityVector grad;
    problem.Gradient(x, grad);
    compare(grad.transpose(), NumericJacobian(x, [&](const Eigen::VectorXd& y) {
              return Eigen::VectorXd::Constant(1, problem.Objective(y));
            }),
            std::string(term.name) + " gradient");
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(problem.num_constraints());
    std::vector<int> rows, cols;
    std::vector<double> values;
    problem.HessianStructure(rows, cols);
    problem.HessianValues(x, 1.0, zero, values);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(x.size(), x.size());
    for (size_t e = 0; e < values.size(); ++e) {
      H(rows[e], cols[e]) += values[e];
      if (rows[e] != cols[e]) H(cols[e], rows[e]) += values[e];
    }
    compare(H, NumericJacobian(x, [&](const Eigen::VectorXd& y) {
              CapacityVector g;
              problem.Gradient(y, g);
              return g;
            }),
            std::string(term.name) + " Hessian");
  }
  // Each constraint kind's curvature: multipliers on its rows only.
  NmpcProblem problem(model_, settings_);
  problem.SetInput(input);
  Eigen::VectorXd x = problem.InitialGuess();
  for (int i = 0; i < x.size(); ++i) x[i] += 0.05 * normal(rng);
  const int first_distance = problem.distance_row_offset();
  const int self_rows = problem.num_self_collision_constraints();
  struct Kind {
    const char* name;
    int begin, end;
  };
  for (const Kind& kind : {Kind{"self-collision rows", first_distance, first_distance + self_rows},
                           Kind{"obstacle rows", first_distance + self_rows, problem.num_constraints()}}) {
    Eigen::VectorXd lambda = Eigen::VectorXd::Zero(problem.num_constraints());
    for (int r = kind.begin; r < kind.end; ++r) lambda[r] = normal(rng);
    std::vector<int> rows, cols, jr, jc;
    std::vector<double> values, jv;
    problem.HessianStructure(rows, cols);
    problem.HessianValues(x, 0.0, lambda, values);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(x.size(), x.size());
    for (size_t e = 0; e < values.size(); ++e) {
      H(rows[e], cols[e]) += values[e];
      if (rows[e] != cols[e]) H(cols[e], rows[e]) += values[e];
    }
    problem.JacobianStructure(jr, jc);
    compare(H, NumericJacobian(x, [&](const Eigen::VectorXd& y) {
              Eigen::VectorXd g = Eigen::VectorXd::Zero(y.size());
              problem.JacobianValues(y, jv);
              for (size_t e = 0; e < jv.size(); ++e) g[jc[e]] += lambda[jr[e]] * jv[e];
              return g;
            }),
            kind.name);
  }
}

TEST_F(NmpcProblemTest, ShiftedPlanMovesEveryStepOneEarlier) {
  std::mt19937_64 rng(4);
  const Eigen::VectorXd x = RandomX(rng);
  const Eigen::VectorXd shifted = problem_->ShiftedPlan(x);
  const int n = model_.num_dofs();
  for (int k = 0; k < settings_.Np; ++k) {
    const int from = std::min(k + 1, settings_.Np - 1);
    EXPECT_EQ(shifted.segment(problem_->v_index(k), n), x.segment(problem_->v_index(from), n));
  }
  for (int k = 1; k <= settings_.Np; ++k) {
    const int from = std::min(k + 1, settings_.Np);
    EXPECT_EQ(shifted.segment(problem_->q_index(k), n), x.segment(problem_->q_index(from), n));
  }
}

TEST(ObstacleBarrierTest, TheRangedCostEndsWithZeroValueAndSlope) {
  const double c = 0.1, s_min = 1e-3, s_range = 0.2;
  const Barrier inside = ObstacleBarrier(s_range - 1e-9, c, s_min, s_range);
  EXPECT_NEAR(inside.value, 0.0, 1e-9);
  EXPECT_NEAR(inside.d1, 0.0, 1e-6);
  const Barrier beyond = ObstacleBarrier(s_range + 1e-9, c, s_min, s_range);
  EXPECT_EQ(beyond.value, 0.0);
  EXPECT_EQ(beyond.d1, 0.0);
  // Below the range it falls monotonically, as c/s does.
  double last = std::numeric_limits<double>::infinity();
  for (double s = -0.01; s < s_range; s += 0.001) {
    const Barrier b = ObstacleBarrier(s, c, s_min, s_range);
    EXPECT_LT(b.value, last) << s;
    EXPECT_LE(b.d1, 0.0) << s;
    last = b.value;
  }
  // And its derivatives are those of its value.
  for (double s : {-0.005, 0.0005, 0.01, 0.1}) {
    const double h = 1e-7;
    const Barrier b = ObstacleBarrier(s, c, s_min, s_range);
    EXPECT_NEAR(b.d1, (ObstacleBarrier(s + h, c, s_min, s_range).value - ObstacleBarrier(s - h, c, s_min, s_range).value) / (2 * h),
                1e-5 * std::abs(b.d1) + 1e-6) << s;
    EXPECT_NEAR(b.d2, (ObstacleBarrier(s + h, c, s_min, s_range).d1 - ObstacleBarrier(s - h, c, s_min, s_range).d1) / (2 * h),
                1e-5 * std::abs(b.d2) + 1e-4) << s;
  }
}

TEST(ObstacleBarrierTest, SmoothThroughTheTaylorSwitchAndRisingIntoViolation) {
  const double c = 0.1, s_min = 1e-3;
  const Barrier below = ObstacleBarrier(s_min - 1e-12, c, s_min);
  const Barrier above = ObstacleBarrier(s_min + 1e-12, c, s_min);
  EXPECT_NEAR(below.value, above.value, 1e-6);
  EXPECT_NEAR(below.d1, above.d1, 1e-2);
  EXPECT_NEAR(below.d2, above.d2, 1e2);
  EXPECT_GT(ObstacleBarrier(-0.01, c, s_min).value, ObstacleBarrier(0.0, c, s_min).value);
  EXPECT_LT(ObstacleBarrier(-0.01, c, s_min).d1, 0.0);
  EXPECT_DOUBLE_EQ(ObstacleBarrier(0.5, c, s_min).value, 0.2);
}

TEST_F(NmpcProblemTest, ReferenceQuaternionSignDoesNotMatter) {
  NmpcInput flipped = input_;
  for (auto& y : flipped.y_ref) y.tail<4>() *= -1.0;
  const Eigen::VectorXd x = problem_->InitialGuess();
  const double f = problem_->Objective(x);
  problem_->SetInput(flipped);
  EXPECT_NEAR(problem_->Objective(x), f, 1e-9 * std::abs(f));
}

}  // namespace
}  // namespace vigil::control
