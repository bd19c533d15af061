#include "robot/kinematics.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "robot/errors.h"
#include "robot/loader.h"
#include "robot/reference_kinematics.h"
#include "tests/default_robot.h"
#include "tests/robot/toy_robot.h"
#include "tests/test_utils.h"

namespace vigil::robot {
namespace {

using testing::TempDir;
using testing::ToyUrdf;

constexpr double kHalfPi = M_PI / 2;

Model LoadToy(const TempDir& dir, BaseType base) {
  UrdfRobotOptions options;
  options.end_effector = "ee";
  options.base = base;
  return LoadUrdfRobot(dir.Write("toy.urdf", ToyUrdf()), options);
}

Model LoadDefaultRobot() { return testing::DefaultRobotWithoutMeshes(); }

Eigen::VectorXd RandomConfiguration(const Model& model, std::mt19937_64& rng) {
  Eigen::VectorXd q(model.num_dofs());
  for (int d = 0; d < model.num_dofs(); ++d) {
    const double lo = std::max(model.dofs[d].q_min, -3.0);
    const double hi = std::min(model.dofs[d].q_max, 3.0);
    q[d] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

Eigen::Matrix3d Rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d Ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

// Poses worked out by hand for q = (π/2, π/2, 0.25); see toy_robot.h.
//   l1:     Rz(90°), at (0, 0, 1)
//   l2:     Rz(90°)·Ry(90°), at (0, 1, 1)
//   l3:     joint frame at (0, 1, 0.5), slides 0.25 along world -z: (0, 1, 0.25)
//   ee:     0.2 along l3's z, which is world +x: (0.2, 1, 0.25);
//           R = Rz(90°)·Ry(90°)·Rx(90°) = Ry(90°)
//   sensor: 0.3 along l1's y, which is world -x: (-0.3, 0, 1)
TEST(ForwardKinematicsTest, ToyRobotMatchesHandComputedPoses) {
  const TempDir dir;
  const Model model = LoadToy(dir, BaseType::kFixed);
  ASSERT_EQ(model.num_dofs(), 3);
  Data data(model);
  ForwardKinematics(model, data, Eigen::Vector3d(kHalfPi, kHalfPi, 0.25));

  const auto expect_pose = [&](const std::string& name, const Eigen::Vector3d& p,
                               const Eigen::Matrix3d& R) {
    const int l = model.FindLink(name);
    ASSERT_GE(l, 0) << name;
    EXPECT_LT((data.p_WL[l] - p).norm(), 1e-12)
        << name << ": " << data.p_WL[l].transpose() << " vs " << p.transpose();
    EXPECT_LT((data.R_WL[l] - R).norm(), 1e-12) << name << "\n" << data.R_WL[l];
    EXPECT_LT((data.quat_WL[l].toRotationMatrix() - R).norm(), 1e-12) << name;
  };
  expect_pose("root", Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  expect_pose("l1", {0, 0, 1}, Rz(kHalfPi));
  expect_pose("l2", {0, 1, 1}, Rz(kHalfPi) * Ry(kHalfPi));
  expect_pose("ee", {0.2, 1, 0.25}, Ry(kHalfPi));
  expect_pose("sensor", {-0.3, 0, 1}, Rz(kHalfPi));

  const Pose ee = EndEffectorPose(model, data);
  EXPECT_LT((ee.p - Eigen::Vector3d(0.2, 1, 0.25)).norm(), 1e-12);
  EXPECT_NEAR(std::abs(ee.quat.dot(Eigen::Quaterniond(Ry(kHalfPi)))), 1.0, 1e-12);
}

// The omni base rotates the whole toy by its yaw and shifts it by (x, y):
// ee = Rz(90°)·(0.2, 1, 0.25) + (1, 2, 0) = (0, 2.2, 0.25).
TEST(ForwardKinematicsTest, OmniBaseAddsPlanarJointsInTheWorldFrame) {
  const TempDir dir;
  const Model model = LoadToy(dir, BaseType::kOmni);
  ASSERT_EQ(model.num_dofs(), 6);
  EXPECT_EQ(model.dofs[0].name, "base_x");
  EXPECT_EQ(model.dofs[1].name, "base_y");
  EXPECT_EQ(model.dofs[2].name, "base_yaw");
  EXPECT_EQ(model.num_urdf_links(), 6);
  Data data(model);
  Eigen::VectorXd q(6);
  q << 1, 2, kHalfPi, kHalfPi, kHalfPi, 0.25;
  ForwardKinematics(model, data, q);
  const Pose ee = EndEffectorPose(model, data);
  EXPECT_LT((ee.p - Eigen::Vector3d(0, 2.2, 0.25)).norm(), 1e-12) << ee.p.transpose();
  EXPECT_LT((ee.quat.toRotationMatrix() - Rz(kHalfPi) * Ry(kHalfPi)).norm(), 1e-12);
  const int root = model.FindLink("root");
  EXPECT_LT((data.p_WL[root] - Eigen::Vector3d(1, 2, 0)).norm(), 1e-12);
}

TEST(ForwardKinematicsTest, DefaultRobotAgreesWithReference) {
  const Model model = LoadDefaultRobot();
  Data data(model);
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = RandomConfiguration(model, rng);
    ComputeAllKinematics(model, data, q);
    const ReferenceKinematics ref = ComputeReferenceKinematics(model, q);
    for (int l = 0; l < model.num_links(); ++l) {
      EXPECT_LT((data.p_WL[l] - ref.X_WL[l].translation()).norm(), 1e-12);
      EXPECT_LT((data.R_WL[l] - ref.X_WL[l].linear()).norm(), 1e-12);
    }
    for (int s = 0; s < model.num_spheres(); ++s) {
      EXPECT_LT((data.p_WS.col(s) - ref.p_WS.col(s)).norm(), 1e-12);
      EXPECT_LT((SphereJacobian(model, data, s) - ref.J_WS[s]).norm(), 1e-12);
    }
  }
}

using testing::NumericJacobian;

class DerivativeTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "default") {
      model_ = LoadDefaultRobot();
    } else {
      model_ = LoadToy(dir_, GetParam() == "toy_omni" ? BaseType::kOmni : BaseType::kFixed);
    }
    ASSERT_GT(model_.num_spheres(), 0);
  }
  TempDir dir_;
  Model model_;
};

TEST_P(DerivativeTest, SphereJacobiansMatchFiniteDifferences) {
  Data data(model_);
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = RandomConfiguration(model_, rng);
    ComputeAllKinematics(model_, data, q);
    for (int s = 0; s < model_.num_spheres(); ++s) {
      const Eigen::MatrixXd numeric = NumericJacobian(q, [&](const Eigen::VectorXd& x) {
        Data d(model_);
        ForwardKinematics(model_, d, x);
        ComputeSphereCentres(model_, d);
        return Eigen::VectorXd(d.p_WS.col(s));
      });
      EXPECT_LT((SphereJacobian(model_, data, s) - numeric).cwiseAbs().maxCoeff(), 1e-7)
          << "sphere " << s;
    }
  }
}

TEST_P(DerivativeTest, EndEffectorJacobianMatchesFiniteDifferences) {
  Data data(model_);
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = RandomConfiguration(model_, rng);
    ComputeAllKinematics(model_, data, q);
    const Eigen::MatrixXd numeric = NumericJacobian(q, [&](const Eigen::VectorXd& x) {
      Data d(model_);
      ForwardKinematics(model_, d, x);
      return Eigen::VectorXd(EndEffectorPoseVector(model_, d));
    });
    EXPECT_LT((Eigen::MatrixXd(data.J_ee) - numeric).cwiseAbs().maxCoeff(), 1e-7);
  }
}

// Σ_c w_c ∇²p_c against finite differences of wᵀJ.
TEST_P(DerivativeTest, PointHessiansMatchFiniteDifferences) {
  Data data(model_);
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal;
  const int n = model_.num_dofs();
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = RandomConfiguration(model_, rng);
    ComputeAllKinematics(model_, data, q);
    for (int s = 0; s < model_.num_spheres(); ++s) {
      const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
      AddPointHessian(model_, data, model_.spheres[s].link, data.p_WS.col(s), w, H);
      const Eigen::MatrixXd numeric = NumericJacobian(q, [&](const Eigen::VectorXd& x) {
        Data d(model_);
        ComputeAllKinematics(model_, d, x);
        return Eigen::VectorXd(SphereJacobian(model_, d, s).transpose() * w);
      });
      EXPECT_LT((H - numeric).cwiseAbs().maxCoeff(), 1e-6) << "sphere " << s;
      EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-15);
    }
  }
}

TEST_P(DerivativeTest, EndEffectorHessianMatchesFiniteDifferences) {
  Data data(model_);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal;
  const int n = model_.num_dofs();
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = RandomConfiguration(model_, rng);
    ComputeAllKinematics(model_, data, q);
    Eigen::Matrix<double, 7, 1> w;
    for (int i = 0; i < 7; ++i) w[i] = normal(rng);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    AddEndEffectorHessian(model_, data, w, H);
    const Eigen::MatrixXd numeric = NumericJacobian(q, [&](const Eigen::VectorXd& x) {
      Data d(model_);
      ComputeAllKinematics(model_, d, x);
      return Eigen::VectorXd(d.J_ee.transpose() * w);
    });
    EXPECT_LT((H - numeric).cwiseAbs().maxCoeff(), 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, DerivativeTest,
                         ::testing::Values("toy_fixed", "toy_omni", "default"));

// Along a long path (several full turns of the yaw and the wrist), the
// quaternion stays unit and never jumps: no sign flips.
TEST(EndEffectorQuaternionTest, UnitAndContinuousAlongAPath) {
  const Model model = LoadDefaultRobot();
  Data data(model);
  const int steps = 20000;
  Eigen::VectorXd q = model.home;
  Eigen::Quaterniond previous = Eigen::Quaterniond::Identity();
  double largest_jump = 0.0;
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    q = model.home;
    q[2] = 6 * M_PI * t;                       // base yaw: three full turns
    q[3] = 2.5 * std::sin(2 * M_PI * t);       // joint 1
    q[7] = 2.9 * std::sin(6 * M_PI * t);       // joint 5
    q[9] = -3.0 + 6.0 * t;                     // joint 7: nearly a full turn
    ForwardKinematics(model, data, q);
    const Eigen::Quaterniond quat = EndEffectorPose(model, data).quat;
    EXPECT_NEAR(quat.norm(), 1.0, 1e-12);
    if (i > 0) largest_jump = std::max(largest_jump, (quat.coeffs() - previous.coeffs()).norm());
    previous = quat;
  }
  // Each step moves every joint by < 0.004 rad, so the quaternion moves by
  // well under 0.01; a sign flip would jump by about 2.
  EXPECT_LT(largest_jump, 0.01);
}

TEST(CheckConfigurationTest, RejectsWrongSizeAndNonFiniteValues) {
  const TempDir dir;
  const Model model = LoadToy(dir, BaseType::kFixed);
  EXPECT_NO_THROW(CheckConfiguration(model, Eigen::Vector3d(0, 0, 0), "--q"));
  VIGIL_EXPECT_THROWS_MESSAGE(CheckConfiguration(model, Eigen::Vector2d(0, 0), "--q"),
                              InputError, "--q", "expected 3 joint values (j1, j2, j3), got 2");
  VIGIL_EXPECT_THROWS_MESSAGE(
      CheckConfiguration(model, Eigen::Vector3d(0, std::nan(""), 0), "--q"), InputError,
      "--q", "value 2 (j2) is nan");
  VIGIL_EXPECT_THROWS_MESSAGE(
      CheckConfiguration(model, Eigen::Vector3d(0, 0, INFINITY), "--q"), InputError,
      "value 3 (j3) is inf");
}

}  // namespace
}  // namespace vigil::robot
