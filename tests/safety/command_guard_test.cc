#include "safety/command_guard.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "tests/default_robot.h"

namespace vigil::safety {
namespace {

constexpr double kTs = 0.1;

// Checks one command against every limit, and that braking from it stops
// each joint inside its position limits.
void ExpectWithinLimits(const robot::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                        const Eigen::VectorXd& v) {
  ASSERT_TRUE(v.allFinite());
  for (int i = 0; i < model.num_dofs(); ++i) {
    const robot::Dof& dof = model.dofs[i];
    ASSERT_LE(std::abs(v[i]), dof.v_max + 1e-12) << dof.name;
    ASSERT_LE(std::abs(v[i] - v_prev[i]), dof.a_max * kTs + 1e-12) << dof.name;
    // Braking after this step, as the guard would command it.
    double qi = q[i] + kTs * v[i], vi = v[i];
    ASSERT_LE(qi, dof.q_max + 1e-9) << dof.name;
    ASSERT_GE(qi, dof.q_min - 1e-9) << dof.name;
    while (vi != 0.0) {
      vi = vi > 0 ? std::max(vi - dof.a_max * kTs, 0.0) : std::min(vi + dof.a_max * kTs, 0.0);
      qi += kTs * vi;
      ASSERT_LE(qi, dof.q_max + 1e-9) << dof.name;
      ASSERT_GE(qi, dof.q_min - 1e-9) << dof.name;
    }
  }
}

TEST(CommandGuardTest, RandomRequestsComeOutWithinEveryLimit) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const int n = model.num_dofs();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int clamped = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    // A state a guarded loop can be in: inside the limits, with a velocity
    // it can still brake from.
    Eigen::VectorXd q(n), v_prev = Eigen::VectorXd::Zero(n), request(n);
    for (int i = 0; i < n; ++i) {
      const robot::Dof& dof = model.dofs[i];
      const double lo = std::isfinite(dof.q_min) ? dof.q_min : -5.0;
      const double hi = std::isfinite(dof.q_max) ? dof.q_max : 5.0;
      q[i] = lo + (hi - lo) * (0.5 + 0.5 * unit(rng));
      request[i] = 3.0 * dof.v_max * unit(rng);
    }
    // Reach v_prev through the guard itself, from rest.
    for (int s = 0; s < 3; ++s) {
      Eigen::VectorXd r(n);
      for (int i = 0; i < n; ++i) r[i] = 2.0 * model.dofs[i].v_max * unit(rng);
      v_prev = SafeVelocity(model, q, v_prev, r, kTs);
    }
    GuardReport report;
    const Eigen::VectorXd v = SafeVelocity(model, q, v_prev, request, kTs, &report);
    ExpectWithinLimits(model, q, v_prev, v);
    EXPECT_FALSE(report.infeasible_state);
    clamped += report.clamped;
  }
  EXPECT_GT(clamped, 1000);  // the requests were mostly out of reach
}

TEST(CommandGuardTest, NearAJointLimitTheGuardBrakesInTime) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const int n = model.num_dofs();
  const int j = 4;  // iiwa_joint_2, limit ±2.094 rad
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd request = Eigen::VectorXd::Zero(n);
  request[j] = model.dofs[j].v_max;  // run into the limit
  for (int step = 0; step < 60; ++step) {
    const Eigen::VectorXd next = SafeVelocity(model, q, v, request, kTs);
    ExpectWithinLimits(model, q, v, next);
    v = next;
    q += kTs * v;
  }
  EXPECT_LE(q[j], model.dofs[j].q_max);
  EXPECT_GT(q[j], model.dofs[j].q_max - 0.2);  // and it did get there
  EXPECT_NEAR(v[j], 0.0, 1e-12);
}

TEST(CommandGuardTest, NonFiniteRequestsBrake) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const int n = model.num_dofs();
  Eigen::VectorXd v_prev = 0.5 * model.v_max();
  Eigen::VectorXd request = Eigen::VectorXd::Zero(n);
  request[3] = std::numeric_limits<double>::quiet_NaN();
  GuardReport report;
  const Eigen::VectorXd v = SafeVelocity(model, model.home, v_prev, request, kTs, &report);
  EXPECT_TRUE(report.non_finite);
  ExpectWithinLimits(model, model.home, v_prev, v);
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(v[i], std::max(v_prev[i] - model.dofs[i].a_max * kTs, 0.0), 1e-12) << i;
  }
  // A non-finite joint state brakes too, and never yields NaN.
  Eigen::VectorXd q = model.home;
  q[5] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(SafeVelocity(model, q, v_prev, v_prev, kTs).allFinite());
}

TEST(CommandGuardTest, AnInfeasibleStateKeepsTheAccelerationLimit) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  // Twice the velocity limit (an external push): slowing down is all that
  // the acceleration limit allows.
  const Eigen::VectorXd v_prev = 2.0 * model.v_max();
  GuardReport report;
  const Eigen::VectorXd v = BrakingVelocity(model, model.home, v_prev, kTs, &report);
  EXPECT_TRUE(report.infeasible_state);
  for (int i = 0; i < model.num_dofs(); ++i) {
    EXPECT_LE(std::abs(v[i] - v_prev[i]), model.dofs[i].a_max * kTs + 1e-12);
    EXPECT_LT(v[i], v_prev[i]);
  }
}

TEST(CommandGuardTest, PlatformCommandRotatesIntoTheBaseFrame) {
  // Eq. (24): facing +y (q3 = 90°), a world +x motion is the base's −y.
  const PlatformVelocity p = PlatformCommand(M_PI / 2, 1.0, 0.0, 0.3);
  EXPECT_NEAR(p.vx, 0.0, 1e-12);
  EXPECT_NEAR(p.vy, -1.0, 1e-12);
  EXPECT_EQ(p.omega, 0.3);
  const PlatformVelocity q = PlatformCommand(0.4, std::cos(0.4), std::sin(0.4), 0.0);
  EXPECT_NEAR(q.vx, 1.0, 1e-12);  // along the heading
  EXPECT_NEAR(q.vy, 0.0, 1e-12);
}

}  // namespace
}  // namespace vigil::safety
