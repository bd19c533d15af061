#include "control/ipopt_solver.h"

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
    const Eigen::VectorXd x0 = warm.size() ? warm : problem.InitialGuess();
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
    // Warm start: the plan shifted by one step.
    warm = result.x;
    for (int k = 0; k + 1 < settings.Np; ++k) {
      warm.segment(problem.v_index(k), n) = result.x.segment(problem.v_index(k + 1), n);
    }
    for (int k = 1; k < settings.Np; ++k) {
      warm.segment(problem.q_index(k), n) = result.x.segment(problem.q_index(k + 1), n);
    }
  }
  robot::ForwardKinematics(model, data, q);
  const double error = (robot::EndEffectorPoseVector(model, data).head<3>() - target.head<3>()).norm();
  EXPECT_LT(error, 1e-3);
  EXPECT_GE(converged, 38);
  std::printf("final error %.2e m, %d of 40 solves converged, %.1f iterations and %.1f ms per solve\n", error,
              converged, iterations / 40.0, solve_ms / 40.0);
}

}  // namespace
}  // namespace vigil::control
