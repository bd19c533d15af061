// The SQP backend's iteration allocates no memory once it has solved a
// problem of the same size (issue: "no allocation inside the step").
//
// This binary interposes malloc, calloc, realloc and free (glibc's
// __libc_* entry points do the work), so it counts every allocation, from
// operator new and from Eigen's aligned allocator alike; it is its own
// binary because a sanitizer's runtime interposes them too.

#include <cstddef>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "control/controller.h"
#include "control/nmpc_problem.h"
#include "fusion/nearest_obstacles.h"
#include "control/sqp_solver.h"
#include "robot/kinematics.h"
#include "tests/default_robot.h"

extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* p, size_t size);
void __libc_free(void* p);
}

namespace {
// Single-threaded tests: a plain counter.
bool counting = false;
long allocations = 0;
// One allocation seen (a function of its own: a debugger's breakpoint).
__attribute__((noinline)) void Count() {
  ++allocations;
  asm volatile("");
}
}  // namespace

extern "C" {
void* malloc(size_t size) {
  if (counting) Count();
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) {
  if (counting) Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, size_t size) {
  if (counting) Count();
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
}

namespace vigil::control {
namespace {

// Counts the allocations of f().
template <typename F>
long AllocationsOf(F&& f) {
  allocations = 0;
  counting = true;
  f();
  counting = false;
  return allocations;
}

// The counter itself: fails if the interposition does not take (a binary
// linked so that malloc resolves elsewhere would pass every test below).
TEST(AllocationTest, TheCounterSeesEigenAndNew) {
  EXPECT_GE(AllocationsOf([] { Eigen::VectorXd v(1000); v.setZero(); EXPECT_EQ(v.sum(), 0.0); }), 1);
  EXPECT_GE(AllocationsOf([] { std::vector<int> v(1000, 1); EXPECT_EQ(v[999], 1); }), 1);
}

// A static scene near the robot: obstacles in reach of the arm, so that
// rows and the obstacle cost are in play.
NmpcInput Scene(const robot::Model& model, const NmpcSettings& settings, double t) {
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  NmpcInput input;
  input.q0 = model.home;
  input.v0 = Eigen::VectorXd::Zero(model.num_dofs());
  Eigen::Matrix<double, 7, 1> y = robot::EndEffectorPoseVector(model, data);
  y[0] += 0.05 * t;
  y[2] += 0.03 * std::sin(t);
  input.y_ref.assign(settings.Np, y);
  // Every 7th sphere: alternately 1 cm beyond d_min (its rows active from
  // the start) and 7 cm (in the cost's range only).
  for (int s = 0; s < model.num_spheres(); s += 7) {
    const Eigen::Vector3d dir = Eigen::Vector3d(std::cos(s), std::sin(s), 0.3).normalized();
    const double clearance = settings.d_safety + (s % 2 ? 0.01 : 0.07);
    input.obstacles.push_back({s, data.p_WS.col(s) + (model.spheres[s].radius + 0.05 + clearance) * dir, 0.05, 0.0, 0.0});
  }
  return input;
}

// Solving the same problem again (the controller's re-solve of a step, and
// each step whose rows did not change) allocates nothing: the QP's
// vectors, the band, the Hessian's blocks and the NLP's derivatives are
// kept. Catches a temporary in the derivatives (the obstacle gradient's
// Jᵀn, a VectorXd of q − home: 98 allocations per Gradient call before),
// a workspace resized per call, a std::vector built per iteration.
TEST(AllocationTest, ASecondSqpSolveOfTheSameProblemAllocatesNothing) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const NmpcSettings settings;
  NmpcProblem problem(model, settings);
  SqpOptions options;
  options.wall_budget_s = 0;
  SqpSolver sqp(options);
  for (const double t : {0.0, 0.7, 1.9}) {
    problem.SetInput(Scene(model, settings, t));
    Eigen::VectorXd x0 = problem.InitialGuess();
    problem.ActivateRows(x0);
    problem.ActivateAllAccelerationRows();
    x0 = problem.WithSlacks(x0);
    const SolveResult first = sqp.Solve(problem, x0);
    ASSERT_TRUE(first.converged) << first.message;
    ASSERT_GT(first.iterations, 0);
    SolveResult second;
    sqp.Solve(problem, x0, -1.0, second);  // sizes the result's x
    const long count = AllocationsOf([&] { sqp.Solve(problem, x0, -1.0, second); });
    EXPECT_TRUE(second.converged) << second.message;
    EXPECT_EQ(second.iterations, first.iterations);
    EXPECT_EQ(second.x, first.x);  // the same arithmetic
    EXPECT_GT(problem.num_obstacle_constraints(), 0);  // distance rows in the QP
    EXPECT_EQ(count, 0) << "t = " << t << ": " << first.iterations << " SQP iterations, "
                        << problem.num_constraints() << " rows";
  }
}

// A controller step allocates nothing once the steps before it have sized
// its storage, also where the NLP's size changes (the SQP backend, a wall
// of 25 cells beside the arm, a reference moving along x; each obstacle
// selection case). A first pass of 30 steps sizes the storage: its rows go
// from 80-120 at the cold start to 2-14 (a different row and slack count
// at most steps; in case 4 a re-solve for unselected pairs at one; cases
// 1 and 2 brake at the cold start, the SQP at its 30 iterations), and each
// step may allocate. After Reset() a second pass replays the same steps,
// commands bitwise the same, and allocates nothing at any of them: every
// buffer is within the largest size it reached. Catches a buffer that
// follows the row count (an Eigen::VectorXd reallocates on every size
// change: 16-23 allocations at each such step before, from the QP's
// workspace, the NLP's bounds, gradient and rows, the solve's result; and
// Capacity::resize reallocating on any change fails it too), a fallback
// reason built by operator+ (2 at the re-solve), braking's request built
// per call, cases 1-3's per-link vectors built per step, the active-row
// list and its merge buffer reserved only as they grow (they swap at each
// merge: 3 at case 3's first step), a per-step copy (the 10-DoF
// q_min()/q_max() of InitialGuess, 20 a step), the guard's VectorXd. The
// shield's step (ApplyShield) is counted apart: 1, the proposal's copy
// (28-62 before); a VerifyMotion without the shield's workspace fails it
// (25), and so does a Reset() that frees the held failsafe's vectors.
TEST(AllocationTest, AControllerStepAllocatesNothing) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  const Eigen::Vector3d ee = robot::EndEffectorPoseVector(model, data).head<3>();
  std::vector<fusion::ObstacleSphere> cells;
  for (int i = -2; i <= 2; ++i) {
    for (int j = -2; j <= 2; ++j) cells.push_back({ee + Eigen::Vector3d(0.1 * i, 0.18, 0.1 * j), 0.0f});
  }
  const fusion::NearestObstacles obstacles(std::move(cells), 0.5 * std::sqrt(3.0) * 0.1, 0.3);
  const Eigen::Matrix<double, 7, 1> y = robot::EndEffectorPoseVector(model, data);
  for (const ObstacleSelection selection : {ObstacleSelection::kCase4, ObstacleSelection::kCase1,
                                            ObstacleSelection::kCase2, ObstacleSelection::kCase3}) {
    SCOPED_TRACE(std::string(ToString(selection)));
    NmpcControllerOptions options;
    options.solver = NmpcSolver::kSqp;
    options.selection = selection;
    options.budget_fraction = 0;  // no clock in the arithmetic
    NmpcController controller(model, options);
    Controller& interface = controller;
    safety::Shield shield(model, ShieldOptionsFor(controller));
    constexpr int kSteps = 30;
    std::vector<Eigen::VectorXd> first_pass(kSteps);
    std::set<int> row_counts;
    int resolved_steps = 0, fallbacks = 0, refused = 0;
    ControlCommand command;  // the caller's, kept between steps
    for (int pass = 0; pass < 2; ++pass) {
      controller.Reset();
      shield.Reset();
      ControllerInput input;
      input.q = model.home;
      input.v = Eigen::VectorXd::Zero(model.num_dofs());
      input.obstacles = &obstacles;
      input.y_ref.assign(controller.horizon(), y);
      for (int step = 0; step < kSteps; ++step) {
        for (int k = 0; k < controller.horizon(); ++k) input.y_ref[k][0] = y[0] + 0.002 * (step + k + 1);
        // Through the interface, as the pipeline and the benchmark call
        // it; then the shield's verification of its proposal.
        const long count = AllocationsOf([&] { interface.Step(input, command); });
        const long shield_count = AllocationsOf([&] { ApplyShield(shield, model, input, command); });
        if (pass == 0) {
          fallbacks += command.is_fallback();
          refused += command.is_failsafe();
          first_pass[step] = command.v;
          row_counts.insert(command.active_rows);
          resolved_steps += command.solves > 1;
        } else {
          ASSERT_EQ(command.v, first_pass[step]) << "the replay differs at step " << step;
          EXPECT_EQ(count, 0) << "step " << step << ": " << command.active_rows << " rows, " << command.iterations
                              << " QPs, " << command.solves << " solves";
          // None: ApplyShield copies the proposal into command.proposed,
          // whose storage the controller step keeps (it sets it to its
          // proposal: AReusedCommandStartsFresh), and the shield's
          // verification allocates nothing where the proposal verifies
          // (every step here). Fails if the controller step empties
          // command.proposed (1 a step, as until 2026-12-18).
          EXPECT_EQ(shield_count, 0) << "step " << step << ": " << command.shield.reason;
        }
        input.q += controller.Ts() * command.v;
        input.v = command.v;
      }
    }
    // The premises: rows in the NLP whose count changes.
    EXPECT_GE(row_counts.size(), 3u);
    EXPECT_GT(*row_counts.rbegin(), 0);
    if (selection == ObstacleSelection::kCase4) {
      EXPECT_GE(resolved_steps, 1);  // and a re-solve
    }
    printf("%s: %zu row counts (%d to %d), %d steps re-solved, %d fallbacks, %d proposals the shield refused\n",
           std::string(ToString(selection)).c_str(), row_counts.size(), *row_counts.begin(), *row_counts.rbegin(),
           resolved_steps, fallbacks, refused);
    fflush(stdout);
  }
}

}  // namespace
}  // namespace vigil::control
