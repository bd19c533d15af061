#include "control/controller.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "control/baselines.h"
#include "robot/errors.h"
#include "control/controller_config.h"
#include "control/progress.h"
#include "fusion/reachability.h"
#include "tests/default_robot.h"
#include "tests/test_utils.h"

namespace vigil::control {
namespace {

using Pose7 = Eigen::Matrix<double, 7, 1>;

// A closed loop with the robot integrated kinematically (q += Ts·v).
class ClosedLoop {
 public:
  ClosedLoop(const robot::Model& model, Controller& controller)
      : model_(model), controller_(controller), data_(model), q_(model.home),
        v_(Eigen::VectorXd::Zero(model.num_dofs())) {}

  Pose7 Pose() {
    robot::ForwardKinematics(model_, data_, q_);
    return robot::EndEffectorPoseVector(model_, data_);
  }

  ControlCommand Step(const Pose7& target, const fusion::NearestObstacles* obstacles = nullptr) {
    ControllerInput input;
    input.q = q_;
    input.v = v_;
    input.y_ref.assign(controller_.horizon(), target);
    input.obstacles = obstacles;
    ControlCommand command = controller_.Step(input);
    CheckLimits(command);
    v_ = command.v;
    q_ += controller_.Ts() * v_;
    return command;
  }

  // One step through the safety shield: the controller proposes, the
  // shield's command is executed; the spheres are left at the new q.
  ControlCommand StepShielded(const Pose7& target, const fusion::NearestObstacles& obstacles,
                              safety::Shield& shield) {
    ControllerInput input;
    input.q = q_;
    input.v = v_;
    input.y_ref.assign(controller_.horizon(), target);
    input.obstacles = &obstacles;
    ControlCommand command = controller_.Step(input);
    ApplyShield(shield, model_, input, command);
    CheckLimits(command);
    v_ = command.v;
    q_ += controller_.Ts() * v_;
    robot::ForwardKinematics(model_, data_, q_);
    robot::ComputeSphereCentres(model_, data_);
    return command;
  }

  void CheckLimits(const ControlCommand& command) {
    ASSERT_EQ(command.v.size(), model_.num_dofs());
    ASSERT_TRUE(command.v.allFinite());
    for (int i = 0; i < model_.num_dofs(); ++i) {
      const robot::Dof& dof = model_.dofs[i];
      ASSERT_LE(std::abs(command.v[i]), dof.v_max + 1e-9) << dof.name;
      ASSERT_LE(std::abs(command.v[i] - v_[i]), controller_.Ts() * dof.a_max + 1e-9) << dof.name;
      const double next = q_[i] + controller_.Ts() * command.v[i];
      ASSERT_LE(next, dof.q_max + 1e-9) << dof.name;
      ASSERT_GE(next, dof.q_min - 1e-9) << dof.name;
    }
  }

  Eigen::VectorXd& q() { return q_; }
  Eigen::VectorXd& v() { return v_; }
  robot::Data& data() { return data_; }

 private:
  const robot::Model& model_;
  Controller& controller_;
  robot::Data data_;
  Eigen::VectorXd q_, v_;
};

// The platform's footprint at `data`: its front edge x, its half width
// |y| and its spheres' height z [m].
struct BaseExtent {
  double x_edge = -1e9, y_edge = 0.0, z = 0.0;
};
BaseExtent BaseExtentOf(const robot::Model& model, const robot::Data& data) {
  BaseExtent e;
  for (int s = 0; s < model.num_spheres(); ++s) {
    if (model.links[model.spheres[s].link].name != "base_link") continue;
    e.x_edge = std::max(e.x_edge, data.p_WS(0, s) + model.spheres[s].radius);
    e.y_edge = std::max(e.y_edge, std::abs(data.p_WS(1, s)) + model.spheres[s].radius);
    e.z = data.p_WS(2, s);
  }
  return e;
}

// The largest |v(k) − v(k−1)| / (a_max·Ts) of the controller's plan;
// fails the test where one exceeds 1.
double PlanAccelerationRatio(const robot::Model& model, const NmpcController& controller, int step) {
  const Eigen::VectorXd& plan = controller.plan();
  double worst = 0.0;
  for (int k = 1; k < controller.horizon(); ++k) {
    for (int i = 0; i < model.num_dofs(); ++i) {
      const double dv = plan[controller.problem().v_index(k) + i] - plan[controller.problem().v_index(k - 1) + i];
      const double ratio = std::abs(dv) / (model.dofs[i].a_max * controller.Ts());
      worst = std::max(worst, ratio);
      EXPECT_LE(ratio, 1.0 + 1e-5) << "step " << step << " k " << k << " " << model.dofs[i].name;
    }
  }
  return worst;
}

NmpcControllerOptions TestOptions() {
  NmpcControllerOptions options;
  options.budget_fraction = 0;  // tests measure no time
  options.ipopt.wall_budget_s = 0;
  options.sqp.wall_budget_s = 0;
  return options;
}

// The sphere of a 10 cm cell, r_O = √3/2·r [m].
const double kCellSphereRadius = 0.5 * std::sqrt(3.0) * 0.1;

// Obstacle spheres of 10 cm cells at the given centres, T_O from the
// reachability bound of the robot at `data`.
fusion::NearestObstacles Obstacles(const robot::Model& model, const robot::Data& data,
                                   const std::vector<Eigen::Vector3d>& centres) {
  std::vector<fusion::ObstacleSphere> spheres;
  const std::vector<double> speed = fusion::SphereSpeedBounds(model);
  const double r_O = kCellSphereRadius;
  for (const Eigen::Vector3d& c : centres) {
    spheres.push_back({c, static_cast<float>(fusion::BallReachTime(model, speed, data, c, r_O))});
  }
  return fusion::NearestObstacles(spheres, r_O, 0.3);
}

// The same, with T_O from the robot where the loop is now (its data left
// at loop.q()).
fusion::NearestObstacles ObstaclesFromHere(const robot::Model& model, ClosedLoop& loop,
                                           const std::vector<Eigen::Vector3d>& centres) {
  robot::ForwardKinematics(model, loop.data(), loop.q());
  robot::ComputeSphereCentres(model, loop.data());
  return Obstacles(model, loop.data(), centres);
}

// Two cells for a target 0.5 m along x from `start`: one above the
// end-effector (nearest to it at q0) and one in its path (farther at q0).
std::vector<Eigen::Vector3d> AboveAndInThePath(const Pose7& start) {
  return {start.head<3>() + Eigen::Vector3d(0.0, 0.0, 0.40), start.head<3>() + Eigen::Vector3d(0.37, 0.0, 0.0)};
}

TEST(NmpcControllerTest, FreeSpaceTrackingConvergesBelowOneMillimetre) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.05, -0.03, 0.04);
  int fallbacks = 0;
  for (int step = 0; step < 40; ++step) fallbacks += loop.Step(target).is_fallback();
  const double error = (loop.Pose().head<3>() - target.head<3>()).norm();
  EXPECT_LT(error, 1e-3);
  EXPECT_EQ(fallbacks, 0);
  // The platform command is eq. (24) of the base joints' command.
  const ControlCommand last = loop.Step(target);
  const safety::PlatformVelocity p = safety::PlatformCommand(loop.q()[2] - controller.Ts() * last.v[2], last.v[0], last.v[1], last.v[2]);
  EXPECT_NEAR(p.vx, last.platform.vx, 1e-12);
  EXPECT_NEAR(p.vy, last.platform.vy, 1e-12);
  EXPECT_EQ(last.arm(model).size(), 7);
}

TEST(NmpcControllerTest, TheFirstStepObeysTheAccelerationLimits) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.6, 0.4, -0.3);  // far: every joint wants to go fast
  const ControlCommand first = loop.Step(target);  // ClosedLoop asserts the limits
  EXPECT_EQ(first.proposal, ProposalKind::kSolve);
  // It does accelerate as hard as allowed on some joint.
  double most = 0;
  for (int i = 0; i < model.num_dofs(); ++i) most = std::max(most, std::abs(first.v[i]) / (0.1 * model.dofs[i].a_max));
  EXPECT_GT(most, 0.99);
}

TEST(NmpcControllerTest, StaticObstacleIsAvoidedWithEveryConstraintMet) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  Pose7 target = start;
  target.head<3>() += Eigen::Vector3d(0.0, 0.48, 0.0);
  robot::ComputeSphereCentres(model, loop.data());
  // A column of two cells across the middle of the straight path, level
  // with the hand.
  std::vector<Eigen::Vector3d> centres;
  for (double dz : {-0.05, 0.05}) centres.push_back(start.head<3>() + Eigen::Vector3d(0, 0.24, 0.2 + dz));
  const double d_s = controller.options().nmpc.d_safety;
  // It starts outside d_s: the test is about keeping it, not regaining it
  // (StartingInsideAnObstacleMovesOutSafely).
  ASSERT_GE(MinimumClearance(model, loop.data(), Obstacles(model, loop.data(), centres)), d_s + 0.01);
  double closest = std::numeric_limits<double>::infinity();
  int fallbacks = 0;
  for (int step = 0; step < 50; ++step) {
    const fusion::NearestObstacles obstacles = ObstaclesFromHere(model, loop, centres);
    const ControlCommand command = loop.Step(target, &obstacles);
    fallbacks += command.is_fallback();
    EXPECT_EQ(command.violated_rows, 0);
    robot::ForwardKinematics(model, loop.data(), loop.q());
    robot::ComputeSphereCentres(model, loop.data());
    const double clearance = MinimumClearance(model, loop.data(), obstacles);
    closest = std::min(closest, clearance);
    ASSERT_GE(clearance, d_s - 1e-4) << "step " << step;  // eqs. (18)-(19)
    for (const robot::SelfCollisionPair& pair : model.self_collision_pairs) {
      ASSERT_GE((loop.data().p_WS.col(pair.a) - loop.data().p_WS.col(pair.b)).norm(), pair.min_distance - 1e-4);
    }
  }
  EXPECT_EQ(fallbacks, 0);
  const double error = (loop.Pose().head<3>() - target.head<3>()).norm();
  std::printf("closest %.3f m, final error %.4f m\n", closest, error);
  EXPECT_LT(error, 0.3);
}

// Case 4 pairs each robot sphere with the obstacle sphere nearest to it at
// q0. A cell beside the end-effector is its nearest; the cell the path runs
// into is farther at q0 and unpaired with it: the controller must add that
// pair when a solution comes within d_s of it, and keep d_s at every step.
TEST(NmpcControllerTest, ObstaclesTheSelectionDidNotPairAreStillKeptAtTheSafetyDistance) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  Pose7 target = start;
  target.head<3>() += Eigen::Vector3d(0.5, 0.0, 0.0);
  const std::vector<Eigen::Vector3d> centres = AboveAndInThePath(start);
  const double d_s = controller.options().nmpc.d_safety;
  robot::ComputeSphereCentres(model, loop.data());
  const fusion::NearestObstacles at_home = Obstacles(model, loop.data(), centres);
  // It starts outside d_s: the test is about keeping it, not regaining it.
  ASSERT_GE(MinimumClearance(model, loop.data(), at_home), d_s + 0.01);
  // The premise: the sphere nearest the end-effector point is paired with
  // the cell above, not with the one in the path.
  int ee_sphere = 0;
  for (int s = 0; s < model.num_spheres(); ++s) {
    if ((loop.data().p_WS.col(s) - start.head<3>()).norm() <
        (loop.data().p_WS.col(ee_sphere) - start.head<3>()).norm()) {
      ee_sphere = s;
    }
  }
  ASSERT_EQ(at_home.PerSphere(model, loop.data())[ee_sphere].obstacle, 0) << "sphere " << ee_sphere;
  int added = 0;
  for (int step = 0; step < 40; ++step) {
    const fusion::NearestObstacles obstacles = ObstaclesFromHere(model, loop, centres);
    const ControlCommand command = loop.Step(target, &obstacles);
    added += command.added_pairs;
    robot::ForwardKinematics(model, loop.data(), loop.q());
    robot::ComputeSphereCentres(model, loop.data());
    ASSERT_GE(MinimumClearance(model, loop.data(), obstacles), d_s - 1e-4)
        << "step " << step << " " << ToString(command.proposal) << ": " << command.reason;
  }
  EXPECT_GT(added, 0);
}

// The pairs a step had to add (the scene above) are the next step's from
// its first solve, while its plan stays within the obstacle cost's range of
// them: without that, each step's first solve comes within d_s of them
// again and the step solves twice (steps 1-5 re-added 7, 3, 1, 1, 1 pairs
// when AddCarriedPairs was not called). A Reset forgets them: a run's first
// step after a run of one step adds what it added the first time (with
// carried_ kept across Reset it added none). With the SQP, step 0's
// re-solve from its first solution (deep inside the 14 pairs it adds)
// hits the QP's 60 iterations: without the restart from the step's start
// point the step fell back.
TEST(NmpcControllerTest, PairsAStepAddedAreTheNextStepsFromItsFirstSolve) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  Pose7 target = start;
  target.head<3>() += Eigen::Vector3d(0.5, 0.0, 0.0);
  const std::vector<Eigen::Vector3d> centres = AboveAndInThePath(start);
  const auto run = [&](int steps, std::vector<int>& added) {
    loop.q() = model.home;
    loop.v() = Eigen::VectorXd::Zero(model.num_dofs());
    controller.Reset();
    for (int step = 0; step < steps; ++step) {
      const fusion::NearestObstacles obstacles = ObstaclesFromHere(model, loop, centres);
      const ControlCommand command = loop.Step(target, &obstacles);
      ASSERT_FALSE(command.is_fallback()) << "step " << step << ": " << command.reason;
      added.push_back(command.added_pairs);
    }
  };
  std::vector<int> first, second;
  run(20, first);
  ASSERT_EQ(first.size(), 20u);
  ASSERT_GT(first[0], 0) << "the premise: the first step adds pairs";
  for (int step = 1; step < 20; ++step) EXPECT_EQ(first[step], 0) << "step " << step;
  run(1, second);  // carries what its first step added
  run(1, second);
  EXPECT_EQ(second[0], first[0]);
  EXPECT_EQ(second[1], first[0]);
}

// Step(input, command) keeps the command's storage, not its contents: a
// command left from another step (a shield's proposal in it, a reason, a
// status, counters) comes back as the one-argument Step's, its proposal
// this step's. Catches a field carried over (the proposal's vector was,
// until a review; and is again if the step keeps its storage without
// setting it).
TEST(NmpcControllerTest, AReusedCommandStartsFresh) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController a(model, TestOptions()), b(model, TestOptions());
  ControllerInput input;
  input.q = model.home;
  input.v = Eigen::VectorXd::Zero(model.num_dofs());
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  Pose7 target = robot::EndEffectorPoseVector(model, data);
  target[0] += 0.1;
  input.y_ref.assign(a.horizon(), target);
  const ControlCommand expected = a.Step(input);
  ControlCommand reused;
  reused.v = Eigen::VectorXd::Constant(model.num_dofs(), 7.0);
  reused.proposed = Eigen::VectorXd::Constant(model.num_dofs(), 7.0);
  reused.reason = "a reason from another step, longer than any short-string buffer";
  reused.guard.what = reused.shield.reason = reused.shield.guard.what = reused.reason;
  reused.guard.clamped = true;
  reused.proposal = ProposalKind::kBraking;
  reused.status = reused.iterations = reused.qp_iterations = reused.solves = reused.added_pairs = 99;
  b.Step(input, reused);
  EXPECT_EQ(reused.v, expected.v);
  EXPECT_EQ(reused.proposed, expected.proposed);  // this step's proposal, not the 7s
  EXPECT_EQ(reused.proposed, reused.v);
  EXPECT_EQ(reused.reason, expected.reason);
  EXPECT_EQ(reused.guard.what, expected.guard.what);
  EXPECT_EQ(reused.guard.clamped, expected.guard.clamped);
  EXPECT_EQ(reused.shield.reason, "");
  EXPECT_EQ(reused.proposal, expected.proposal);
  EXPECT_EQ(reused.status, expected.status);
  EXPECT_EQ(reused.iterations, expected.iterations);
  EXPECT_EQ(reused.qp_iterations, expected.qp_iterations);
  EXPECT_EQ(reused.solves, expected.solves);
  EXPECT_EQ(reused.added_pairs, expected.added_pairs);
}

TEST(NmpcControllerTest, SolverFailureWithoutAPlanBrakes) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcControllerOptions options = TestOptions();
  NmpcController good(model, options);
  ClosedLoop loop(model, good);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.2, 0.0, 0.0);
  for (int step = 0; step < 3; ++step) ASSERT_FALSE(loop.Step(target).is_fallback());
  const Eigen::VectorXd plan = good.plan();

  // The same state, a solver allowed one iteration: it cannot converge
  // (Ipopt's: its failure message is what the test reads).
  options.solver = NmpcSolver::kIpopt;
  options.ipopt.max_iterations = 1;
  NmpcController failing(model, options);
  ClosedLoop failing_loop(model, failing);
  failing_loop.q() = model.home;
  failing_loop.v() = Eigen::VectorXd::Zero(model.num_dofs());
  // First step: there is no plan yet, so it brakes (from rest: zero).
  ControlCommand c = failing_loop.Step(target);
  EXPECT_EQ(c.proposal, ProposalKind::kBraking);
  EXPECT_NE(c.reason.find("solver failed"), std::string::npos) << c.reason;
  EXPECT_TRUE(c.v.isZero());
}

TEST(NmpcControllerTest, FailuresAfterAGoodSolveFollowThePreviousPlan) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcControllerOptions options = TestOptions();
  NmpcController controller(model, options);
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.2, 0.0, 0.0);
  ASSERT_FALSE(loop.Step(target).is_fallback());
  const Eigen::VectorXd plan = controller.plan();
  const int n = model.num_dofs();
  // A non-finite reference is a failure the controller sees before solving.
  Pose7 broken = target;
  broken[0] = std::numeric_limits<double>::quiet_NaN();
  for (int k = 1; k < controller.horizon(); ++k) {
    const ControlCommand c = loop.Step(broken);
    ASSERT_EQ(c.proposal, ProposalKind::kPreviousPlan) << "step " << k;
    // The plan keeps |v(k) − v(k−1)| ≤ a_max·Ts, so the guard lets every
    // step through unchanged and the robot moves as the plan says (the
    // review of the landed code found the guard clamping 6–7 of 9 such
    // steps, 8.9 cm of drift; this short move does not reproduce that on
    // the landed NLP: PlansKeepTheAccelerationLimitAndEndAtRest is the
    // test that fails on it).
    EXPECT_FALSE(c.guard.clamped) << "step " << k << ": " << c.guard.what;
    EXPECT_TRUE(c.v.isApprox(plan.segment(controller.problem().v_index(k), n), 1e-12)) << "step " << k;
  }
  // The plan is used up: braking, down to rest.
  for (int k = 0; k < 30; ++k) {
    const ControlCommand c = loop.Step(broken);
    ASSERT_EQ(c.proposal, ProposalKind::kBraking);
  }
  EXPECT_TRUE(loop.v().isZero());
}

// Every accepted plan keeps |v(k) − v(k−1)| ≤ a_max·Ts along its whole
// horizon and ends at rest (the terminal condition), also when every joint
// wants to go fast. Catches: a terminal condition off by one step, the
// landed NLP (its plans end at speed), and acceleration rows that never
// activate: without them the plans here jump by up to 3.44·a_max·Ts at the
// base (measured with the rows off and the controller's row check off; with
// the check on, it refuses those plans and the kSolve assertion fails).
TEST(NmpcControllerTest, PlansKeepTheAccelerationLimitAndEndAtRest) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.8, -0.5, -0.3);
  const int n = model.num_dofs(), Np = controller.horizon();
  double worst = 0.0;  // the largest |v(k) − v(k−1)| / (a_max·Ts) of any plan
  for (int step = 0; step < 15; ++step) {
    const ControlCommand c = loop.Step(target);
    ASSERT_EQ(c.proposal, ProposalKind::kSolve) << c.reason;
    worst = std::max(worst, PlanAccelerationRatio(model, controller, step));
    // From v(Np − 1) one more step of a_max·Ts reaches rest.
    for (int i = 0; i < n; ++i) {
      EXPECT_LE(std::abs(controller.plan()[controller.problem().v_index(Np - 1) + i]), model.dofs[i].a_max * controller.Ts() + 1e-6);
    }
  }
  EXPECT_GT(worst, 0.9);  // the limit binds somewhere: the test is not vacuous
  std::printf("largest plan acceleration %.3f of a_max\n", worst);
}

// The base drives at 0.6 m/s at a wall 17 cm ahead: braking at a_max takes
// 15 cm, so the robot cannot stay outside d_s = 5 cm. The review: with d_s
// hard, or a row violated at q0 bounded at its q0 value, the NLP was
// infeasible whenever the robot approached a row faster than a_max·Ts
// allows. Now (1) the stop along the path, with its slacks, meets every row
// and bound of the NLP, with every candidate row active, and (2) through
// the shield every step keeps the limits, never touches, and the base
// stops (or backs away); every accepted plan keeps the acceleration rows. (The start is
// outside the shield's invariant, no stop from it keeps d_s: its steps are
// executed but reported unverified.) Catches: a hard d_s (slack_max 0:
// the stop breaks the rows, part 1). Not fixed: Ipopt needs 300 and more
// iterations on most of these steps (a feasible NLP, but its steps are cut
// to 1e-3 of the Newton step), so the shield's failsafe drives most of the
// stop (printed).
TEST(NmpcControllerTest, ApproachingAWallFasterThanItCanBrakeOutsideTheMarginStaysFeasible) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  safety::Shield shield(model, ShieldOptionsFor(controller));
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  robot::ComputeSphereCentres(model, loop.data());
  const auto [x_edge, y_edge, z] = BaseExtentOf(model, loop.data());
  const double r_O = kCellSphereRadius, gap = 0.17, v0 = 0.6;
  std::vector<Eigen::Vector3d> cells;
  for (double y = -y_edge; y <= y_edge + 1e-9; y += 0.1) cells.emplace_back(x_edge + r_O + gap, y, z);
  const fusion::NearestObstacles wall = Obstacles(model, loop.data(), cells);
  const double d_s = controller.options().nmpc.d_safety;
  ASSERT_NEAR(MinimumClearance(model, loop.data(), wall), gap, 0.01);
  loop.v()[0] = v0;
  const auto target_at = [&](int step) {
    Pose7 target = start;
    target[0] += v0 * controller.Ts() * (step + controller.horizon());  // the task drives on into the wall
    return target;
  };

  // (1) The NLP of the first step, every candidate row in it.
  {
    NmpcSettings settings = controller.options().nmpc;
    settings.row_activation_m = -1.0;
    NmpcProblem problem(model, settings);
    NmpcInput input;
    input.q0 = loop.q();
    input.v0 = loop.v();
    input.y_ref.assign(settings.Np, target_at(0));
    input.obstacles = SelectObstacles(ObstacleSelection::kCase4, model, loop.data(), wall);
    problem.SetInput(input);
    Eigen::VectorXd x = problem.InitialGuess();
    problem.ActivateRows(x);
    x = problem.WithSlacks(x);
    ASSERT_GT(problem.num_obstacle_constraints(), 0);
    CapacityVector g, g_lo, g_hi, x_lo, x_hi;
    problem.Constraints(x, g);
    problem.ConstraintBounds(g_lo, g_hi);
    problem.VariableBounds(x_lo, x_hi);
    for (int r = 0; r < g.size(); ++r) {
      ASSERT_GE(g[r], g_lo[r] - 1e-9) << "row " << r;
      ASSERT_LE(g[r], g_hi[r] + 1e-9) << "row " << r;
    }
    for (int j = 0; j < x.size(); ++j) {
      ASSERT_GE(x[j], x_lo[j] - 1e-9) << "variable " << j;
      ASSERT_LE(x[j], x_hi[j] + 1e-9) << "variable " << j;
    }
    double deepest = 0.0;  // the stop does need the soft margin
    for (int j = problem.num_trajectory_variables(); j < x.size(); ++j) deepest = std::max(deepest, x[j]);
    EXPECT_GT(deepest, 0.01);
  }

  // (2) The closed loop through the shield.
  double closest = gap, worst = 0.0;
  int solved = 0, unverified = 0;
  double slowest = v0;  // the base's least forward speed
  for (int step = 0; step < 8; ++step) {
    const ControlCommand c = loop.StepShielded(target_at(step), wall, shield);
    unverified += !c.shield.verified;
    slowest = std::min(slowest, loop.v()[0]);
    closest = std::min(closest, MinimumClearance(model, loop.data(), wall));
    ASSERT_GT(closest, 0.0) << "step " << step;  // no penetration stays hard
    if (c.proposal != ProposalKind::kSolve) continue;
    ++solved;
    worst = std::max(worst, PlanAccelerationRatio(model, controller, step));
  }
  std::printf("wall: closest %.4f m (d_s %.2f), base speed %.3f m/s, %d of 8 steps solved, %d unverified, "
              "largest plan acceleration %.3f of a_max\n",
              closest, d_s, loop.v()[0], solved, unverified, worst);
  EXPECT_LT(closest, d_s);  // the margin was truly out of reach: not vacuous
  EXPECT_LE(slowest, 1e-9);
  EXPECT_GE(solved, 1);  // the plan checks above ran
}

// A cold start that needs more iterations than one step allows: the
// unconverged iterate is never commanded (the robot brakes, here: stays at
// rest), but the next step resumes from it, so the controller gets going
// within a few steps instead of braking for ever.
TEST(NmpcControllerTest, AnUnfinishedColdStartResumesOnTheNextStep) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcControllerOptions options = TestOptions();
  options.max_solves = 1;
  NmpcController probe(model, options);
  ClosedLoop probe_loop(model, probe);
  Pose7 target = probe_loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.6, 0.4, -0.3);
  const ControlCommand cold = probe_loop.Step(target);
  ASSERT_EQ(cold.proposal, ProposalKind::kSolve);
  ASSERT_GE(cold.iterations, 4);  // the cold start's own count (at rest, far target)

  // Not enough for one cold solve (Ipopt's iterations, the SQP's QPs).
  options.ipopt.max_iterations = options.sqp.max_iterations = cold.iterations / 2;
  NmpcController controller(model, options);
  ClosedLoop loop(model, controller);
  const ControlCommand first = loop.Step(target);
  EXPECT_EQ(first.proposal, ProposalKind::kBraking) << first.reason;
  EXPECT_TRUE(first.v.isZero());
  int step = 1;
  while (step < 4 && loop.Step(target).is_fallback()) ++step;
  EXPECT_LT(step, 4) << "still braking after " << step << " steps";
}

TEST(NmpcControllerTest, TimeoutsFollowThePlanThenBrake) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.3, 0.0, 0.0);
  for (int step = 0; step < 3; ++step) ASSERT_FALSE(loop.Step(target).is_fallback());
  const Eigen::VectorXd plan = controller.plan();
  controller.set_budget_fraction(1e-6);  // 0.1 µs per step: no solve can finish
  const int n = model.num_dofs();
  for (int k = 1; k < controller.horizon(); ++k) {
    const ControlCommand c = loop.Step(target);
    ASSERT_EQ(c.proposal, ProposalKind::kPreviousPlan) << "step " << k;
    EXPECT_EQ(c.reason, "out of time");
    // The plan keeps |v(k) − v(k−1)| ≤ a_max·Ts, so the guard lets every
    // step through unchanged and the robot moves as the plan says (the
    // review of the landed code found the guard clamping 6–7 of 9 such
    // steps, 8.9 cm of drift; this short move does not reproduce that on
    // the landed NLP: PlansKeepTheAccelerationLimitAndEndAtRest is the
    // test that fails on it).
    EXPECT_FALSE(c.guard.clamped) << "step " << k << ": " << c.guard.what;
    EXPECT_TRUE(c.v.isApprox(plan.segment(controller.problem().v_index(k), n), 1e-12)) << "step " << k;
  }
  EXPECT_EQ(loop.Step(target).proposal, ProposalKind::kBraking);
  // With time again, it solves from where it is.
  controller.set_budget_fraction(0);
  EXPECT_EQ(loop.Step(target).proposal, ProposalKind::kSolve);
}

TEST(NmpcControllerTest, NonFiniteStateNeverCommandsNaN) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  const int n = model.num_dofs();
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  ControllerInput input;
  input.q = model.home;
  input.v = 0.3 * model.v_max();
  input.y_ref.assign(10, robot::EndEffectorPoseVector(model, data));
  input.q[4] = std::numeric_limits<double>::quiet_NaN();
  ControlCommand c = controller.Step(input);
  EXPECT_TRUE(c.v.allFinite());
  EXPECT_EQ(c.proposal, ProposalKind::kBraking);
  for (int i = 0; i < n; ++i) EXPECT_LE(std::abs(c.v[i] - input.v[i]), 0.1 * model.dofs[i].a_max + 1e-12);
  // A NaN velocity measurement: the last command stands in for it.
  input.q = model.home;
  input.v = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  const Eigen::VectorXd last = c.v;
  c = controller.Step(input);
  EXPECT_TRUE(c.v.allFinite());
  for (int i = 0; i < n; ++i) EXPECT_LE(std::abs(c.v[i] - last[i]), 0.1 * model.dofs[i].a_max + 1e-12);
}

TEST(NmpcControllerTest, StartingInsideAnObstacleMovesOutSafely) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  robot::ComputeSphereCentres(model, loop.data());
  // An obstacle cell 4 cm from the flange sphere's centre: deep inside.
  const int tip = model.num_spheres() - 1;
  const Eigen::Vector3d centre = loop.data().p_WS.col(tip) + Eigen::Vector3d(0.04, 0, 0);
  const fusion::NearestObstacles obstacles = Obstacles(model, loop.data(), {centre});
  const double before = MinimumClearance(model, loop.data(), obstacles);
  const double d_s = controller.options().nmpc.d_safety;
  ASSERT_LT(before, 0.0);
  double previous = before;
  int solved = 0;
  for (int step = 0; step < 20; ++step) {
    const ControlCommand c = loop.Step(start, &obstacles);
    solved += c.proposal == ProposalKind::kSolve;
    robot::ForwardKinematics(model, loop.data(), loop.q());
    robot::ComputeSphereCentres(model, loop.data());
    const double now = MinimumClearance(model, loop.data(), obstacles);
    if (previous < d_s) {
      EXPECT_GE(now, previous - 1e-4) << "step " << step << ": inside d_s it may not get closer";
    } else {
      EXPECT_GE(now, d_s - 1e-4) << "step " << step << ": once out, it stays out";
    }
    previous = now;
  }
  EXPECT_GE(previous, d_s - 1e-4);  // it moved out
  EXPECT_GT(solved, 15);
  std::printf("clearance %.3f -> %.3f m, %d of 20 steps solved\n", before, previous, solved);
}

TEST(NmpcControllerTest, ReferenceQuaternionSignDoesNotChangeTheCommand) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController a(model, TestOptions()), b(model, TestOptions());
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  Pose7 target = robot::EndEffectorPoseVector(model, data);
  target.head<3>() += Eigen::Vector3d(0.05, 0.02, 0.0);
  ControllerInput input;
  input.q = model.home;
  input.v = Eigen::VectorXd::Zero(model.num_dofs());
  input.y_ref.assign(10, target);
  const ControlCommand ca = a.Step(input);
  for (auto& y : input.y_ref) y.tail<4>() *= -1.0;
  const ControlCommand cb = b.Step(input);
  EXPECT_LT((ca.v - cb.v).cwiseAbs().maxCoeff(), 1e-9);
}

// With the base's yaw measurement lost, the platform command (eq. 24) is
// turned by the yaw the shield predicted, not by 0: the held failsafe
// then drives the platform the way it was verified. Catches: turning the
// world-frame command by yaw 0 (at yaw 90° a failsafe of (0.6, 0.3) m/s
// would drive (−0.3, 0.6) in the world).
TEST(NmpcControllerTest, ANonFiniteYawTurnsThePlatformCommandByThePredictedYaw) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  safety::Shield shield(model, ShieldOptionsFor(controller));
  robot::Data data(model);
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(model.num_dofs());
  q[2] = M_PI / 2;
  robot::ForwardKinematics(model, data, q);
  Pose7 target = robot::EndEffectorPoseVector(model, data);
  target.head<3>() += Eigen::Vector3d(0.4, 0.2, 0.0);
  ControllerInput input;
  input.y_ref.assign(controller.horizon(), target);
  for (int step = 0; step < 6; ++step) {
    input.q = q;
    input.v = v;
    ControlCommand c = controller.Step(input);
    ApplyShield(shield, model, input, c);
    v = c.v;
    q += controller.Ts() * v;
  }
  ASSERT_GT(v.head<2>().norm(), 0.05);  // the base is moving
  const double predicted_yaw = shield.predicted_q()[2];
  input.q = q;
  input.q[2] = std::numeric_limits<double>::quiet_NaN();
  input.v = v;
  ControlCommand c = controller.Step(input);
  ApplyShield(shield, model, input, c);
  ASSERT_TRUE(c.v.allFinite());
  const safety::PlatformVelocity expected = safety::PlatformCommand(predicted_yaw, c.v[0], c.v[1], c.v[2]);
  EXPECT_NEAR(c.platform.vx, expected.vx, 1e-12);
  EXPECT_NEAR(c.platform.vy, expected.vy, 1e-12);
  EXPECT_GT(std::abs(c.platform.vx - c.v[0]) + std::abs(c.platform.vy - c.v[1]), 0.01);  // not yaw 0
}

TEST(NmpcControllerTest, DifferentialDriveNeverMovesSideways) {
  robot::Model model = testing::DefaultRobotWithoutMeshes();
  model.base = robot::BaseType::kDifferential;
  NmpcController controller(model, TestOptions());
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  target.head<3>() += Eigen::Vector3d(0.0, 0.8, 0.0);  // sideways, beyond the arm's easy reach
  double lateral = 0, forward = 0;
  for (int step = 0; step < 30; ++step) {
    const double yaw = loop.q()[2];
    const ControlCommand c = loop.Step(target);
    ASSERT_FALSE(c.is_fallback()) << c.reason;
    lateral = std::max(lateral, std::abs(-std::sin(yaw) * c.v[0] + std::cos(yaw) * c.v[1]));
    forward = std::max(forward, std::abs(c.platform.vx));
    EXPECT_NEAR(c.platform.vy, 0.0, 1e-6);
  }
  EXPECT_LT(lateral, 1e-6);
  EXPECT_GT(std::abs(loop.q()[2]), 0.05);  // to go sideways, it turned
  std::printf("max lateral %.2e m/s, max forward %.3f m/s, yaw %.3f rad\n", lateral, forward, loop.q()[2]);
}

// Ipopt's own second-order derivative checker agrees with the NLP's
// derivatives, with obstacles and self-collision rows active.
TEST(NmpcControllerTest, IpoptDerivativeCheckerFindsNoErrors) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcSettings settings;
  settings.Np = 3;
  settings.row_activation_m = 0.2;  // the near rows: checking a row costs a Hessian evaluation
  // The paper's c_i: at the default 0.003 the barrier's share of the
  // Hessian entries is below the forward differences' noise (≈ 4e-4 here,
  // from the terminal pose term's large gradient) and the check would
  // judge the noise, not the barrier.
  settings.c_obstacle = 0.1;
  NmpcProblem problem(model, settings);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  NmpcInput input;
  input.q0 = model.home;
  input.v0 = Eigen::VectorXd::Constant(model.num_dofs(), 0.05);
  Pose7 y = robot::EndEffectorPoseVector(model, data);
  y[0] += 0.05;
  input.y_ref.assign(3, y);
  const int tip = model.num_spheres() - 1;
  input.obstacles.push_back({tip, data.p_WS.col(tip) + Eigen::Vector3d(0.25, 0, 0), 0.0866, 0.0});
  problem.SetInput(input);
  ASSERT_GT(problem.num_obstacle_constraints(), 0);
  ASSERT_GT(problem.num_self_collision_constraints(), 0);
  testing::TempDir dir;
  IpoptOptions options;
  options.wall_budget_s = 0;
  options.max_iterations = 0;
  options.derivative_test_file = (dir.path() / "ipopt.log").string();
  {
    IpoptSolver solver(options);
    Eigen::VectorXd x = problem.InitialGuess();
    for (int i = 0; i < x.size(); ++i) x[i] += 0.01 * std::sin(1.7 * i);  // off the trivial point
    solver.Solve(problem, x);
  }
  const std::string log = testing::ReadFile(dir.path() / "ipopt.log");
  ASSERT_NE(log.find("Starting derivative checker"), std::string::npos) << log.substr(0, 2000);
  EXPECT_NE(log.find("No errors detected by derivative checker"), std::string::npos) << log.substr(0, 4000);
}

// A corridor: walls of obstacle cells on both sides of the platform, each
// 3 cm from its nearest base sphere (inside d_s = 5 cm), and a reference
// that drives along it. The landed NLP bounded rows violated at q0 at their
// q0 value and the robot stood still (base moved 0.0000 m, no fallback);
// the shield, holding every sphere at d_s from every cell, then refused
// every motion that starts inside it (measured: 80 of 80 steps failsafe,
// base moved 0.000 m). Catches both: the robot must move, every executed
// step verified, never touching a wall and never more than the shield's
// inside-margin step (1 cm) closer than it started. Five steps only: the
// NMPC takes 70–190 Ipopt iterations a step here (3 solves, pairs on the
// far wall added each time), 0.4–1 s without a budget (the README's
// "Known limits").
TEST(NmpcControllerTest, ACorridorNarrowerThanTheSafetyDistanceIsDrivenThrough) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcController controller(model, TestOptions());
  safety::Shield shield(model, ShieldOptionsFor(controller));
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  robot::ComputeSphereCentres(model, loop.data());
  const BaseExtent base = BaseExtentOf(model, loop.data());
  const double y_edge = base.y_edge, z = base.z;
  const double r_O = kCellSphereRadius, gap = 0.03;
  std::vector<Eigen::Vector3d> cells;
  for (double x = -0.8; x <= 1.2; x += 0.1) {
    for (double side : {-1.0, 1.0}) cells.emplace_back(x, side * (y_edge + r_O + gap), z);
  }
  const fusion::NearestObstacles walls = Obstacles(model, loop.data(), cells);
  const double before = MinimumClearance(model, loop.data(), walls);
  ASSERT_NEAR(before, gap, 1e-3);
  int failsafe = 0;
  double closest = before;
  for (int step = 0; step < 5; ++step) {
    Pose7 target = start;
    target[0] += 0.6 * std::min(1.0, (step + 1) / 6.0);
    const ControlCommand c = loop.StepShielded(target, walls, shield);
    EXPECT_TRUE(c.shield.verified) << "step " << step << ": " << c.shield.reason;
    failsafe += c.is_failsafe();
    closest = std::min(closest, MinimumClearance(model, loop.data(), walls));
  }
  std::printf("corridor: base moved %.3f m, %d failsafe steps, clearance %.4f -> closest %.4f m\n",
              loop.q()[0] - model.home[0], failsafe, before, closest);
  EXPECT_GT(loop.q()[0] - model.home[0], 0.08);
  EXPECT_GE(closest, before - 0.01);
  EXPECT_GT(closest, 0.0);
}

// Blocked is said after more than 1 s without progress while the task
// wants motion, with the reason, and ends with the first progress.
// Catches: counting from the wrong side of 1 s (blocked at 1.0 s, or only
// at 1.2 s), a reference at its goal counted as blocked, a moving robot
// counted, the reason lost; and the hostile review's false negatives:
// the first step unseen (11 of 30 stuck steps unreported), a wrist that
// creeps at 1.1e-3 rad/s (above a "rest" threshold of 1e-3) or stops and
// goes, and a lost joint state never reported.
TEST(ProgressMonitorTest, BlockedAfterOneSecondWithoutProgressWhileTheTaskWantsMotion) {
  ControlCommand rest;
  rest.v = Eigen::VectorXd::Zero(10);
  rest.shield.source = safety::Source::kFailsafe;
  rest.shield.reason = "proposal refused: sphere 3 comes within 0.01 m";
  const Eigen::Vector3d ee(0.5, 0, 1), dx(0.01, 0, 0);
  {
    ProgressMonitor monitor(0.1);  // at its goal, at rest: never blocked
    for (int k = 0; k < 30; ++k) EXPECT_FALSE(monitor.Update(ee, ee, rest).blocked);
  }
  {
    // The reference moves 1 cm a step from step 0 on (the one before it
    // given); the robot stays: 11 steps (1.1 s > 1 s) make it blocked.
    ProgressMonitor monitor(0.1);
    int first_blocked = -1;
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d before = ee + (k - 1.0) * dx;
      const Progress& p = monitor.Update(ee + k * dx, ee, rest, 0.02, &before);
      if (p.blocked && first_blocked < 0) {
        first_blocked = k;
        EXPECT_NE(p.why.find("shield refuses"), std::string::npos) << p.why;
        EXPECT_NE(p.why.find("sphere 3"), std::string::npos) << p.why;
        EXPECT_NE(p.why.find("nearest obstacle 0.02"), std::string::npos) << p.why;
      }
    }
    EXPECT_EQ(first_blocked, 10);
    // Progress (the end-effector catches up 10 cm) ends it.
    ControlCommand moving = rest;
    moving.v[0] = 0.5;
    EXPECT_FALSE(monitor.Update(ee + 20 * dx, ee + 10 * dx, moving).blocked);
  }
  {
    // A robot that creeps (every joint at 1.1e-3 rad/s, the end-effector
    // 0.3 mm a step) behind a reference that moves 1 cm a step: 3 mm in the
    // window is no progress.
    ProgressMonitor monitor(0.1);
    ControlCommand creep;
    creep.v = Eigen::VectorXd::Constant(10, 1.1e-3);
    bool blocked = false;
    for (int k = 0; k < 15; ++k) blocked = monitor.Update(ee + k * dx, ee + 0.0003 * k * Eigen::Vector3d::UnitX(), creep).blocked;
    EXPECT_TRUE(blocked);
    EXPECT_NE(monitor.progress().why.find("proposes too little"), std::string::npos) << monitor.progress().why;
  }
  {
    // No joint state for 1.1 s: blocked, and said so.
    ProgressMonitor monitor(0.1);
    const Eigen::Vector3d unknown = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    Progress last;
    for (int k = 0; k < 11; ++k) last = monitor.Update(ee + 0.05 * Eigen::Vector3d::UnitX(), unknown, rest);
    EXPECT_TRUE(last.blocked);
    EXPECT_NE(last.why.find("no joint state"), std::string::npos) << last.why;
  }
}

// A wall of cells across the base's path: the reference goes on through
// it; the robot must stop short of the wall, never touch it, and the
// progress monitor must say it is blocked within about a second of the
// robot coming to rest. Catches: a shield that lets the base into the wall
// (closest < 0), and a robot that stops without saying so (the landed
// code: 40 steps at rest, source "controller", nothing reported).
TEST(NmpcControllerTest, ADeadEndStopsTheRobotAndSaysBlocked) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcControllerOptions options = TestOptions();
  // Against the wall every solve is hard (the reference pulls through it):
  // a cap stands in for the pipeline's time budget.
  options.ipopt.max_iterations = 40;
  NmpcController controller(model, options);
  safety::Shield shield(model, ShieldOptionsFor(controller));
  ProgressMonitor progress(controller.Ts());
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  robot::ComputeSphereCentres(model, loop.data());
  double x_front = -1e9;
  for (int s = 0; s < model.num_spheres(); ++s) {
    x_front = std::max(x_front, loop.data().p_WS(0, s) + model.spheres[s].radius);
  }
  const double r_O = kCellSphereRadius;
  std::vector<Eigen::Vector3d> cells;
  for (double y = -0.8; y <= 0.8; y += 0.1) {
    for (double z = 0.05; z <= 1.6; z += 0.1) cells.emplace_back(x_front + r_O + 0.12, y, z);
  }
  const fusion::NearestObstacles wall = Obstacles(model, loop.data(), cells);
  double closest = std::numeric_limits<double>::infinity();
  int blocked_at = -1, rest_since = -1;
  for (int step = 0; step < 28; ++step) {
    Pose7 target = start;
    target[0] += std::min(1.5, 0.05 * (step + 1));  // 0.5 m/s, on through the wall
    const ControlCommand c = loop.StepShielded(target, wall, shield);
    closest = std::min(closest, MinimumClearance(model, loop.data(), wall));
    const bool at_rest = c.v.cwiseAbs().maxCoeff() < 1e-3;
    if (!at_rest) rest_since = -1;
    if (at_rest && rest_since < 0) rest_since = step;
    const Progress& p = progress.Update(target.head<3>(), robot::EndEffectorPose(model, loop.data()).p, c,
                                        MinimumClearance(model, loop.data(), wall));
    if (p.blocked && blocked_at < 0) {
      blocked_at = step;
      std::printf("blocked at step %d (at rest since %d): %s\n", step, rest_since, p.why.c_str());
    }
  }
  std::printf("dead end: base moved %.3f m, closest %.4f m\n", loop.q()[0] - model.home[0], closest);
  EXPECT_GT(closest, 0.0);
  ASSERT_GE(blocked_at, 0) << "the robot stopped without saying so";
  EXPECT_LE(blocked_at - rest_since, 12);
}

TEST(BaselineTest, PotentialFieldPushesASphereAwayWhileTracking) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  PotentialFieldController controller(model);
  ClosedLoop loop(model, controller);
  const Pose7 start = loop.Pose();
  robot::ComputeSphereCentres(model, loop.data());
  // An obstacle 20 cm beside the elbow (a sphere of link 4).
  int elbow = -1;
  for (int s = 0; s < model.num_spheres(); ++s) {
    if (model.links[model.spheres[s].link].name == "iiwa_link_4") elbow = s;
  }
  ASSERT_GE(elbow, 0);
  const Eigen::Vector3d c = loop.data().p_WS.col(elbow) + Eigen::Vector3d(0, 0.25, 0);
  const fusion::NearestObstacles obstacles = Obstacles(model, loop.data(), {c});
  const double before = MinimumClearance(model, loop.data(), obstacles);
  for (int step = 0; step < 20; ++step) loop.Step(start, &obstacles);
  robot::ForwardKinematics(model, loop.data(), loop.q());
  robot::ComputeSphereCentres(model, loop.data());
  const double after = MinimumClearance(model, loop.data(), obstacles);
  const double drift = (loop.Pose().head<3>() - start.head<3>()).norm();
  std::printf("clearance %.3f -> %.3f m, end-effector drift %.4f m\n", before, after, drift);
  EXPECT_GT(after, before + 0.01);
  // The repulsion lives in the null space of the damped pseudo-inverse,
  // which leaks a little into the task.
  EXPECT_LT(drift, 0.05);
}

// Task-priority saturation: the secondary motion gives way first, then
// the task by one common factor, its direction kept. Catches: clamping
// joint by joint (the landed potential field: the task's direction bends),
// scaling the task while the secondary motion alone is what exceeds.
TEST(BaselineTest, SaturationGivesWayByPriority) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const int n = model.num_dofs();
  Eigen::VectorXd task = Eigen::VectorXd::Zero(n), null = Eigen::VectorXd::Zero(n);
  task[4] = 0.5 * model.dofs[4].v_max;
  task[5] = 0.2 * model.dofs[5].v_max;
  null[4] = model.dofs[4].v_max;  // together 1.5·v_max on joint 4
  null[6] = 0.3;
  Eigen::VectorXd v = SaturateByPriority(model, task, null);
  EXPECT_NEAR(v[4], model.dofs[4].v_max, 1e-12);
  EXPECT_NEAR(v[5], task[5], 1e-12);          // the task untouched
  EXPECT_NEAR(v[6], 0.5 * null[6], 1e-12);    // the secondary motion scaled by 0.5 throughout
  // The task alone beyond the limit: scaled as a whole, secondary dropped.
  task[4] = 2.0 * model.dofs[4].v_max;
  v = SaturateByPriority(model, task, null);
  EXPECT_NEAR(v[4], model.dofs[4].v_max, 1e-12);
  EXPECT_NEAR(v[5], 0.5 * task[5], 1e-12);
  EXPECT_EQ(v[6], 0.0);
  for (int i = 0; i < n; ++i) EXPECT_LE(std::abs(v[i]), model.dofs[i].v_max + 1e-12);
}

// ISO/TS 15066's protective separation distance, term by term: v_h 1.6 m/s,
// T_r 0.1 s, a robot at 1 m/s that stops in 0.5 s: S_h = 1.6·0.6, S_r =
// 0.1, S_s = 0.25, plus Z_d + Z_r = 0.03. Catches a term dropped or
// halved, T_s missing from S_h.
TEST(BaselineTest, SeparationDistanceIsIsoTs15066sProtectiveDistance) {
  const SeparationMonitoringOptions options;
  EXPECT_NEAR(SeparationDistance(options, 0.1, 1.0, 0.5), 0.96 + 0.1 + 0.25 + 0.03, 1e-12);
  EXPECT_NEAR(SeparationDistance(options, 0.1, 0.0, 0.0), 0.16 + 0.03, 1e-12);  // at rest: the person's T_r
}

// Separation monitoring drives towards a target behind an obstacle: it
// slows down and stops with at least the protective distance of a robot
// at rest left, v_h·(T_r + Ts) + Z_d + Z_r = 0.35 m, less what the
// acceleration limit keeps it moving while it brakes. Catches: S_h
// dropped (it then stops about 5 cm from the obstacle), the speed scaled
// by a fixed ramp instead of S_p (the landed d_slow/d_stop ramp stopped
// at 0.10 m), no scaling.
TEST(BaselineTest, SeparationMonitoringKeepsTheProtectiveSeparationDistance) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  SeparationMonitoringController controller(model);
  ClosedLoop loop(model, controller);
  Pose7 target = loop.Pose();
  robot::ComputeSphereCentres(model, loop.data());
  // The obstacle sits on the way to the target; tracking would run into it.
  const Eigen::Vector3d obstacle = target.head<3>() + Eigen::Vector3d(0.9, 0, 0);
  target.head<3>() += Eigen::Vector3d(1.2, 0, 0);
  const fusion::NearestObstacles obstacles = Obstacles(model, loop.data(), {obstacle});
  const double before = MinimumClearance(model, loop.data(), obstacles);
  double closest = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 80; ++step) {
    loop.Step(target, &obstacles);
    robot::ForwardKinematics(model, loop.data(), loop.q());
    robot::ComputeSphereCentres(model, loop.data());
    closest = std::min(closest, MinimumClearance(model, loop.data(), obstacles));
  }
  std::printf("clearance %.3f m, stopped at %.3f m\n", before, closest);
  // Stopped, or creeping towards S_p(0) from above.
  EXPECT_LT(loop.v().cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT(closest, before - 0.1);  // after moving towards it
  EXPECT_GT(closest, 0.33);
  EXPECT_GT((loop.Pose().head<3>() - target.head<3>()).norm(), 0.1);  // and the task halted
}

TEST(ControllerConfigTest, TheShippedFilesLoadAndBadKeysNameTheLine) {
  const std::filesystem::path dir = std::filesystem::path(VIGIL_DATA_DIR) / "controllers";
  const ControllerConfig nmpc = LoadControllerConfig(dir / "nmpc.yaml");
  EXPECT_EQ(nmpc.type, "nmpc");
  EXPECT_EQ(nmpc.nmpc.nmpc.Np, 10);
  EXPECT_EQ(nmpc.nmpc.nmpc.Qe_position, 200.0);
  EXPECT_EQ(nmpc.nmpc.selection, ObstacleSelection::kCase4);
  EXPECT_EQ(nmpc.nmpc.solver, NmpcSolver::kAuto);
  EXPECT_EQ(nmpc.nmpc.sqp.qp_tolerance_ratio, 1e-2);
  EXPECT_EQ(LoadControllerConfig(dir / "potential_field.yaml").type, "potential_field");
  EXPECT_EQ(LoadControllerConfig(dir / "separation_monitoring.yaml").type, "separation_monitoring");
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  EXPECT_EQ(MakeController(model, nmpc)->name(), "nmpc");

  testing::TempDir tmp;
  const auto write = [&](const std::string& text) {
    const std::filesystem::path p = tmp.path() / "c.yaml";
    std::ofstream(p) << text;
    return p;
  };
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("nmpc:\n  Np: 10\n  Qx: 3\n")), InputError, "c.yaml:3");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("nmpc:\n  obstacle_selection: case7\n")), InputError, "case1");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("nmpc:\n  Np: 0\n")), InputError, "Np");
  // A range inside the barrier's quadratic part: a cost that jumps at its
  // end (0: NaN).
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("nmpc:\n  obstacle_cost_range_m: 0.005\n")), InputError,
                              "c.yaml:2");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("nmpc:\n  barrier_delta_m: 0.5\n")), InputError,
                              "barrier_delta_m");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("controller: pid\n")), InputError, "pid");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(write("nmpc:\n  solver: osqp\n")), InputError, "c.yaml:2");
  EXPECT_EQ(LoadControllerConfig(write("nmpc:\n  solver: ipopt\n")).nmpc.solver, NmpcSolver::kIpopt);
  EXPECT_EQ(LoadControllerConfig(write("nmpc:\n  solver: sqp\n")).nmpc.solver, NmpcSolver::kSqp);
  VIGIL_EXPECT_THROWS_MESSAGE(LoadControllerConfig(tmp.path() / "missing.yaml"), InputError, "missing.yaml");
}

}  // namespace
}  // namespace vigil::control
