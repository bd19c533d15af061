#include "control/nmpc_problem.h"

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

TEST_F(NmpcProblemTest, SizesAndPruning) {
  const int n = model_.num_dofs();
  EXPECT_EQ(problem_->num_variables(), 2 * 3 * n);
  EXPECT_EQ(problem_->num_self_collision_constraints(), 3 * 1044);
  // Eq. (23) with Ts = 0.1, T_safety = 0.2: T_O = 0 constrains k = 1..3,
  // T_O = 0.35 only k = 2, 3.
  EXPECT_EQ(problem_->num_obstacle_constraints(), 3 + 2 + 3);
  EXPECT_EQ(problem_->num_constraints(), 3 * n + 3 * 1044 + 8);
  std::vector<int> rows, cols;
  problem_->JacobianStructure(rows, cols);
  std::vector<double> values;
  problem_->JacobianValues(problem_->InitialGuess(), values);
  EXPECT_EQ(rows.size(), values.size());
}

TEST_F(NmpcProblemTest, VelocityBoundsRampFromTheMeasuredVelocity) {
  Eigen::VectorXd lo, hi;
  problem_->VariableBounds(lo, hi);
  const int n = model_.num_dofs();
  for (int i = 0; i < n; ++i) {
    // Eqs. (9)-(10) with (k + 1)·Ts: the applied v(0) is within Ts·a_max of v0.
    const double a = model_.dofs[i].a_max, vm = model_.dofs[i].v_max;
    EXPECT_NEAR(lo[problem_->v_index(0) + i], std::max(-vm, 0.05 - 0.1 * a), 1e-12);
    EXPECT_NEAR(hi[problem_->v_index(0) + i], std::min(vm, 0.05 + 0.1 * a), 1e-12);
    EXPECT_NEAR(hi[problem_->v_index(1) + i], std::min(vm, 0.05 + 0.2 * a), 1e-12);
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
    Eigen::VectorXd grad;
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
    Eigen::VectorXd g;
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
    Eigen::VectorXd grad;
    problem_->Gradient(y, grad);
    grad *= sigma;
    problem_->JacobianValues(y, jv);
    for (size_t e = 0; e < jv.size(); ++e) grad[jc[e]] += lambda[jr[e]] * jv[e];
    return grad;
  });
  // Entries span 1e-2 … 1e9 (the barrier's Taylor branch of the overlapping
  // pair): compare each entry to its own size. Measured worst error 0.016.
  for (int i = 0; i < H.rows(); ++i) {
    for (int j = 0; j < H.cols(); ++j) {
      ASSERT_LE(std::abs(H(i, j) - expected(i, j)), 1e-7 * std::abs(expected(i, j)) + 0.1)
          << "entry " << i << ", " << j << ": " << H(i, j) << " vs " << expected(i, j);
    }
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
