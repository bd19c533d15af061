#include "control/sqp_solver.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "control/controller.h"
#include "control/ipopt_solver.h"
#include "robot/errors.h"
#include "robot/kinematics.h"
#include "tests/default_robot.h"

namespace vigil::control {
namespace {

// A random instance of the NLP: a configuration near home, a measured
// velocity within a third of the limits, a reference a few centimetres and
// degrees off the end-effector, and obstacles placed near random robot
// spheres (some inside d_s, one overlapping).
NmpcInput RandomInput(const robot::Model& model, const NmpcSettings& settings, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = model.num_dofs();
  NmpcInput input;
  input.q0 = model.home;
  for (int i = 0; i < n; ++i) {
    const double span = std::isfinite(model.dofs[i].q_max - model.dofs[i].q_min) ? model.dofs[i].q_max - model.dofs[i].q_min : 2.0;
    input.q0[i] = std::clamp(input.q0[i] + 0.15 * span * u(rng), model.dofs[i].q_min + 0.05, model.dofs[i].q_max - 0.05);
  }
  input.v0 = Eigen::VectorXd(n);
  for (int i = 0; i < n; ++i) input.v0[i] = 0.3 * model.dofs[i].v_max * u(rng);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, input.q0);
  robot::ComputeSphereCentres(model, data);
  Eigen::Matrix<double, 7, 1> y = robot::EndEffectorPoseVector(model, data);
  y.head<3>() += 0.08 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  Eigen::Quaterniond quat(y[3], y[4], y[5], y[6]);
  quat = quat * Eigen::AngleAxisd(0.1 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
  y.tail<4>() << quat.w(), quat.x(), quat.y(), quat.z();
  input.y_ref.assign(settings.Np, y);
  std::uniform_int_distribution<int> sphere(0, model.num_spheres() - 1);
  const int count = 2 + static_cast<int>(4 * (u(rng) + 1));
  for (int o = 0; o < count; ++o) {
    const int i = sphere(rng);
    const double r_O = 0.05;
    // Clearance from −1 cm (overlapping d_s) to 15 cm beyond contact.
    const double clearance = o == 0 ? 0.02 : -0.01 + 0.08 * (u(rng) + 1);
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    input.obstacles.push_back(
        {i, data.p_WS.col(i) + (model.spheres[i].radius + r_O + clearance) * dir, r_O, 0.0, 0.0});
  }
  return input;
}

// Rows and bounds by their distance to the bound at x: -1 within `active`,
// +1 beyond `inactive`, 0 between (weakly active: either solver may stop
// on either side). Rows first (from the first non-dynamics row), then the
// variables.
std::vector<int> ActiveSet(NmpcProblem& problem, const Eigen::VectorXd& x, double active, double inactive) {
  CapacityVector g, gl, gu, xl, xu;
  problem.Constraints(x, g);
  problem.ConstraintBounds(gl, gu);
  problem.VariableBounds(xl, xu);
  std::vector<int> state;
  const auto classify = [&](double gap) { return gap < active ? -1 : gap > inactive ? 1 : 0; };
  for (int r = problem.settings().Np * problem.input().q0.size(); r < g.size(); ++r) {
    state.push_back(classify(std::min(g[r] - gl[r], gu[r] - g[r])));
  }
  for (int j = 0; j < x.size(); ++j) state.push_back(classify(std::min(x[j] - xl[j], xu[j] - x[j])));
  return state;
}

// Constraints active (within 1e-7) at one point and clearly inactive
// (beyond 1e-4) at the other.
int ActiveSetDifferences(const std::vector<int>& a, const std::vector<int>& b) {
  int differences = 0;
  for (size_t j = 0; j < a.size(); ++j) differences += a[j] * b[j] < 0;
  return differences;
}

// Both backends, run to 1e-10 (Ipopt) and 1e-7 (the SQP, whose QPs solve to
// 1e-10) on the same random instances, find the same
// optimum: trajectories within 1e-5, the same active set. Ipopt is an
// independent solver (its own linear algebra, its own KKT test), so this
// checks the condensing, the QP and the SQP's KKT test together: a QP row
// built with the wrong sign, a missing Tᵀ term in the condensed gradient
// or a KKT test that stops early each made instances disagree by > 1e-3;
// the QP's corrector without its target floor (kTargetFloor) lets trial 8's
// complementarity fall to 1e-28 while its dual residual diverges (the QP
// stops at its 60 iterations and the SQP fails).
TEST(SqpSolverTest, RandomInstancesReachIpoptsOptimum) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const NmpcSettings settings;
  NmpcProblem problem(model, settings);
  IpoptOptions ipopt_options;
  ipopt_options.wall_budget_s = 0;
  ipopt_options.tolerance = 1e-10;
  ipopt_options.max_iterations = 3000;
  IpoptSolver ipopt(ipopt_options);
  SqpOptions sqp_options;
  sqp_options.wall_budget_s = 0;
  sqp_options.tolerance = 1e-7;
  sqp_options.qp.tolerance = 1e-9;
  sqp_options.max_iterations = 300;
  SqpSolver sqp(sqp_options);
  std::mt19937 rng(11);
  int compared = 0, other_optimum = 0, sqp_qps = 0, rows = 0;
  double worst = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const NmpcInput input = RandomInput(model, settings, rng);
    problem.SetInput(input);
    Eigen::VectorXd x0 = problem.InitialGuess();
    problem.ActivateRows(x0);
    problem.ActivateAllAccelerationRows();
    // Solve, activate what the solution comes close to, solve again: both
    // backends end on the same NLP.
    SolveResult a = ipopt.Solve(problem, problem.WithSlacks(x0), 0.0, IpoptSolver::Start::kCold);
    ASSERT_TRUE(a.converged) << "trial " << trial << ": " << a.message;
    for (int round = 0; round < 5 && problem.ActivateRows(a.x.head(problem.num_trajectory_variables())).added; ++round) {
      a = ipopt.Solve(problem, problem.WithSlacks(a.x), 0.0, IpoptSolver::Start::kResumed);
      ASSERT_TRUE(a.converged) << "trial " << trial << ": " << a.message;
    }
    const SolveResult b = sqp.Solve(problem, problem.WithSlacks(x0));
    ASSERT_TRUE(b.converged) << "trial " << trial << ": " << b.message << " after " << b.iterations << " QPs";
    const double diff = (a.x - b.x).lpNorm<Eigen::Infinity>();
    const double f_a = problem.Objective(a.x), f_b = problem.Objective(b.x);
    std::printf("trial %d: ipopt f %.8f (%d iterations), sqp f %.8f (%d QPs), difference %.2e\n", trial, f_a,
                a.iterations, f_b, b.iterations, diff);
    if (std::abs(f_a - f_b) > 1e-4 * (1 + std::abs(f_a))) {
      // A nonconvex NLP: each found a different local optimum. The SQP's
      // is checked by Ipopt itself: started there, it stays (the same
      // objective and point). Counted, and bounded below.
      const SolveResult c = ipopt.Solve(problem, b.x, 0.0, IpoptSolver::Start::kNearSolution);
      ASSERT_TRUE(c.converged) << "trial " << trial << ": " << c.message;
      EXPECT_NEAR(problem.Objective(c.x), f_b, 1e-4 * (1 + std::abs(f_b))) << "trial " << trial;
      EXPECT_LT((c.x - b.x).lpNorm<Eigen::Infinity>(), 1e-4) << "trial " << trial;
      ++other_optimum;
      continue;
    }
    worst = std::max(worst, diff);
    EXPECT_LT(diff, 1e-5) << "trial " << trial;
    EXPECT_EQ(ActiveSetDifferences(ActiveSet(problem, a.x, 1e-7, 1e-4), ActiveSet(problem, b.x, 1e-7, 1e-4)), 0)
        << "trial " << trial;
    ++compared;
    sqp_qps += b.iterations;
    rows += problem.num_obstacle_constraints() + problem.num_self_collision_constraints();
  }
  std::printf("%d instances at the same optimum, largest difference %.2e, %.1f QPs each, %.1f distance rows each; "
              "%d at another local optimum\n",
              compared, worst, double(sqp_qps) / compared, double(rows) / compared, other_optimum);
  EXPECT_GE(compared, 10);
}

// A joint 1 mm below its upper limit, moving towards it at full speed: no
// plan brakes in time (v(0) ≥ v0 − a_max·Ts keeps q(1) beyond the limit),
// so the NLP is infeasible. The SQP says so instead of returning a point;
// the controller, given the same state, falls back to braking within the
// acceleration limit. Fails if the QP's infeasibility went unreported
// (the SQP would go on from the QP's last iterate).
TEST(SqpSolverTest, AnInfeasibleInstanceIsReportedAndTheControllerFallsBack) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const NmpcSettings settings;
  const int n = model.num_dofs(), j = 6;
  ASSERT_TRUE(std::isfinite(model.dofs[j].q_max));
  NmpcInput input;
  input.q0 = model.home;
  input.q0[j] = model.dofs[j].q_max - 1e-3;
  input.v0 = Eigen::VectorXd::Zero(n);
  input.v0[j] = model.dofs[j].v_max;
  robot::Data data(model);
  robot::ForwardKinematics(model, data, input.q0);
  input.y_ref.assign(settings.Np, robot::EndEffectorPoseVector(model, data));
  NmpcProblem problem(model, settings);
  problem.SetInput(input);
  SqpOptions options;
  options.wall_budget_s = 0;
  SqpSolver sqp(options);
  const SolveResult result = sqp.Solve(problem, problem.WithSlacks(problem.InitialGuess()));
  EXPECT_FALSE(result.converged);
  EXPECT_EQ(result.status, static_cast<int>(SqpStatus::kQpInfeasible)) << result.message;

  NmpcControllerOptions controller_options;
  controller_options.solver = NmpcSolver::kSqp;
  controller_options.budget_fraction = 0;
  NmpcController controller(model, controller_options);
  ControllerInput step;
  step.q = input.q0;
  step.v = input.v0;
  step.y_ref = input.y_ref;
  const ControlCommand command = controller.Step(step);
  EXPECT_TRUE(command.is_fallback()) << command.reason;
  for (int i = 0; i < n; ++i) {
    EXPECT_LE(std::abs(command.v[i] - input.v0[i]), settings.Ts * model.dofs[i].a_max + 1e-9) << "joint " << i;
    EXPECT_LE(std::abs(command.v[i]), model.dofs[i].v_max + 1e-9) << "joint " << i;
  }
}

// The QP's options reach its solver: one interior-point iteration per QP
// cannot solve one, and the SQP says so. Fails if SqpOptions::qp were
// ignored (it was, in the first version: the QP ran with its defaults).
TEST(SqpSolverTest, TheQpOptionsAreUsed) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const NmpcSettings settings;
  NmpcProblem problem(model, settings);
  std::mt19937 rng(5);
  problem.SetInput(RandomInput(model, settings, rng));
  SqpOptions options;
  options.wall_budget_s = 0;
  options.qp.max_iterations = 1;
  const SolveResult result = SqpSolver(options).Solve(problem, problem.WithSlacks(problem.InitialGuess()));
  EXPECT_FALSE(result.converged);
  EXPECT_EQ(result.status, static_cast<int>(SqpStatus::kQpFailed)) << result.message;
}

// A differential-drive base has non-holonomic equality rows, which the
// SQP's QP does not model: the controller refuses the combination with
// one clear error at construction instead of failing every step.
TEST(SqpSolverTest, ADifferentialDriveBaseIsRefused) {
  robot::Model model = testing::DefaultRobotWithoutMeshes();
  model.base = robot::BaseType::kDifferential;
  NmpcControllerOptions options;
  options.solver = NmpcSolver::kSqp;
  try {
    NmpcController controller(model, options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("differential-drive"), std::string::npos) << e.what();
  }
  options.solver = NmpcSolver::kIpopt;
  EXPECT_NO_THROW(NmpcController(model, options));
}

// The default, auto, is the SQP, and Ipopt where the SQP cannot go: a
// differential-drive base (resolved at construction, so that what runs is
// what options() reports).
TEST(SqpSolverTest, TheDefaultIsTheSqpAndIpoptForADifferentialDriveBase) {
  robot::Model model = testing::DefaultRobotWithoutMeshes();
  const NmpcControllerOptions options;
  EXPECT_EQ(options.solver, NmpcSolver::kAuto);
  EXPECT_EQ(NmpcController(model, options).options().solver, NmpcSolver::kSqp);
  model.base = robot::BaseType::kDifferential;
  EXPECT_EQ(NmpcController(model, options).options().solver, NmpcSolver::kIpopt);
}

// Closed loop in free space with the SQP backend, the robot integrated
// kinematically: the end-effector reaches a pose 7 cm away to within 1 mm,
// every step's solve converges, and no command breaks a velocity or
// acceleration limit.
TEST(SqpSolverTest, FreeSpaceTrackingConvergesWithinTheLimits) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcControllerOptions options;
  options.solver = NmpcSolver::kSqp;
  options.budget_fraction = 0;  // tests measure no time
  NmpcController controller(model, options);
  const NmpcSettings& settings = options.nmpc;
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  Eigen::Matrix<double, 7, 1> target = robot::EndEffectorPoseVector(model, data);
  target.head<3>() += Eigen::Vector3d(0.05, -0.03, 0.04);
  const int n = model.num_dofs();
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  int fallbacks = 0, qps = 0;
  for (int step = 0; step < 40; ++step) {
    ControllerInput input;
    input.q = q;
    input.v = v;
    input.y_ref.assign(settings.Np, target);
    const ControlCommand command = controller.Step(input);
    fallbacks += command.is_fallback();
    qps += command.iterations;
    for (int i = 0; i < n; ++i) {
      ASSERT_LE(std::abs(command.v[i]), model.dofs[i].v_max + 1e-9) << "step " << step << " joint " << i;
      ASSERT_LE(std::abs(command.v[i] - v[i]), settings.Ts * model.dofs[i].a_max + 1e-9)
          << "step " << step << " joint " << i;
    }
    v = command.v;
    q += settings.Ts * v;
  }
  robot::ForwardKinematics(model, data, q);
  const double error = (robot::EndEffectorPoseVector(model, data).head<3>() - target.head<3>()).norm();
  EXPECT_LT(error, 1e-3);
  EXPECT_EQ(fallbacks, 0);
  std::printf("final error %.2e m, %.1f QPs per step\n", error, qps / 40.0);
}

}  // namespace
}  // namespace vigil::control
