#include "control/ipopt_solver.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "robot/kinematics.h"
#include "tests/default_robot.h"

namespace vigil::control {
namespace {

// Closed loop in free space, the robot integrated kinematically: the
// end-effector reaches a pose 7 cm away to within 1 mm, and no command
// breaks a velocity or acceleration limit.
TEST(IpoptSolverTest, FreeSpaceTrackingConvergesWithinTheLimits) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const NmpcSettings settings;  // the paper's Section V-A
  NmpcProblem problem(model, settings);
  IpoptOptions options;
  options.wall_budget_s = 0;  // tests measure no time
  IpoptSolver solver(options);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  Eigen::Matrix<double, 7, 1> target = robot::EndEffectorPoseVector(model, data);
  target.head<3>() += Eigen::Vector3d(0.05, -0.03, 0.04);

  const int n = model.num_dofs();
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd warm;
  int converged = 0, iterations = 0;
  double solve_ms = 0;
  for (int step = 0; step < 40; ++step) {
    NmpcInput input;
    input.q0 = q;
    input.v0 = v;
    input.y_ref.assign(settings.Np, target);
    problem.SetInput(input);
    const Eigen::VectorXd x0 = warm.size() ? problem.WithSlacks(warm) : Eigen::VectorXd(problem.InitialGuess());
    const SolveResult result = solver.Solve(problem, x0);
    converged += result.converged;
    iterations += result.iterations;
    solve_ms += result.wall_ms;
    ASSERT_TRUE(result.x.allFinite());
    const Eigen::VectorXd command = result.x.segment(problem.v_index(0), n);
    for (int i = 0; i < n; ++i) {
      ASSERT_LE(std::abs(command[i]), model.dofs[i].v_max + 1e-9) << "step " << step << " joint " << i;
      ASSERT_LE(std::abs(command[i] - v[i]), settings.Ts * model.dofs[i].a_max + 1e-9)
          << "step " << step << " joint " << i;
    }
    v = command;
    q += settings.Ts * v;
    warm = problem.ShiftedPlan(result.x);  // warm start: the plan one step on
  }
  robot::ForwardKinematics(model, data, q);
  const double error = (robot::EndEffectorPoseVector(model, data).head<3>() - target.head<3>()).norm();
  EXPECT_LT(error, 1e-3);
  EXPECT_GE(converged, 38);
  std::printf("final error %.2e m, %d of 40 solves converged, %.1f iterations and %.1f ms per solve\n", error,
              converged, iterations / 40.0, solve_ms / 40.0);
}

// A static obstacle sphere in the way of the straight path to the target:
// every obstacle constraint (19) holds at every step and every solve
// converges. (The tracking itself is not asserted: here the robot stops
// short of the target at the obstacle, a local minimum that issue 5's
// scenarios still have to address.)
TEST(IpoptSolverTest, StaticObstacleConstraintsHoldAtEveryStep) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcSettings settings;
  // One solve has no re-solve that adds the rows violated at its solution
  // (the controller's): every row within 10 cm of its bound enters the NLP,
  // more than a sphere moves in a step.
  settings.row_activation_m = 0.1;
  NmpcProblem problem(model, settings);
  IpoptOptions options;
  options.wall_budget_s = 0;
  IpoptSolver solver(options);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  const Eigen::Matrix<double, 7, 1> start = robot::EndEffectorPoseVector(model, data);
  Eigen::Matrix<double, 7, 1> target = start;
  target.head<3>() += Eigen::Vector3d(0.0, 0.48, 0.0);  // 48 cm to the left
  // The obstacle, a 10 cm cell's sphere, 24 cm along and 20 cm above the
  // end-effector point: on the wrist's straight path, clear of the start
  // and of the target.
  const Eigen::Vector3d p_O = start.head<3>() + Eigen::Vector3d(0.0, 0.24, 0.2);
  const double r_O = 0.5 * std::sqrt(3.0) * 0.1;

  const int n = model.num_dofs();
  // It starts outside d_s of the cell: the test is about keeping it.
  for (int s = 0; s < model.num_spheres(); ++s) {
    const double d_min = model.spheres[s].radius + r_O + settings.d_safety;
    ASSERT_GE((data.p_WS.col(s) - p_O).norm(), d_min + 0.005) << "sphere " << s;
  }
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n), warm;
  double closest = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 50; ++step) {
    NmpcInput input;
    input.q0 = q;
    input.v0 = v;
    input.y_ref.assign(settings.Np, target);
    for (int s = 0; s < model.num_spheres(); ++s) input.obstacles.push_back({s, p_O, r_O, 0.0});  // case 4
    problem.SetInput(input);
    const SolveResult result = solver.Solve(problem, warm.size() ? problem.WithSlacks(warm) : Eigen::VectorXd(problem.InitialGuess()));
    ASSERT_TRUE(result.converged) << "step " << step << ": " << result.message;
    v = result.x.segment(problem.v_index(0), n);
    q += settings.Ts * v;
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    for (int s = 0; s < model.num_spheres(); ++s) {
      const double d_min = model.spheres[s].radius + r_O + settings.d_safety;  // eq. (18)
      const double d = (data.p_WS.col(s) - p_O).norm();
      closest = std::min(closest, d - model.spheres[s].radius - r_O);
      ASSERT_GE(d, d_min - 1e-4) << "step " << step << " sphere " << s;  // eq. (19)
    }
    warm = problem.ShiftedPlan(result.x);
  }
  robot::ForwardKinematics(model, data, q);
  const double error = (robot::EndEffectorPoseVector(model, data).head<3>() - target.head<3>()).norm();
  EXPECT_GE(closest, settings.d_safety - 1e-4);
  EXPECT_LT(error, 0.3);  // it did move towards the target (from 0.3 m)
  std::printf("closest surface distance %.3f m, final error %.4f m\n", closest, error);
}

}  // namespace
}  // namespace vigil::control
