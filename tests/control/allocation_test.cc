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

// A controller step in a steady state (the SQP backend, a wall of cells
// beside the arm with 4 distance rows active, a reference moving along x)
// allocates nothing once the steps before it have sized its storage: the
// NLP's input, the selection, the warm start, the solve and the command
// are kept between steps. (A step whose row count changes resizes the
// QP's vectors: 29-55 allocations.) Catches a per-step copy: the 10-DoF
// q_min()/q_max() of InitialGuess (20 a step), the selection's vector, the
// guard's VectorXd, a solve's result — 49-51 a step before.
TEST(AllocationTest, AControllerStepAllocatesNothing) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  NmpcControllerOptions options;
  options.solver = NmpcSolver::kSqp;
  options.budget_fraction = 0;  // no clock in the arithmetic
  NmpcController controller(model, options);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  const Eigen::Vector3d ee = robot::EndEffectorPoseVector(model, data).head<3>();
  std::vector<fusion::ObstacleSphere> cells;
  for (int i = -2; i <= 2; ++i) {
    for (int j = -2; j <= 2; ++j) cells.push_back({ee + Eigen::Vector3d(0.1 * i, 0.18, 0.1 * j), 0.0f});
  }
  const fusion::NearestObstacles obstacles(std::move(cells), 0.5 * std::sqrt(3.0) * 0.1, 0.3);
  ControllerInput input;
  input.q = model.home;
  input.v = Eigen::VectorXd::Zero(model.num_dofs());
  input.obstacles = &obstacles;
  ControlCommand command;
  Eigen::Matrix<double, 7, 1> y = robot::EndEffectorPoseVector(model, data);
  input.y_ref.assign(controller.horizon(), y);
  for (int step = 0; step < 30; ++step) {
    for (int k = 0; k < controller.horizon(); ++k) input.y_ref[k][0] = y[0] + 0.002 * (step + k + 1);
    const long count = AllocationsOf([&] { controller.Step(input, command); });
    ASSERT_FALSE(command.is_fallback()) << "step " << step << ": " << command.reason;
    if (step >= 15) {
      EXPECT_EQ(count, 0) << "step " << step << ", " << command.iterations << " QPs";
      EXPECT_GT(command.active_rows, 0) << "the premise: distance rows in the NLP";
    }
    input.q += controller.Ts() * command.v;
    input.v = command.v;
  }
}

}  // namespace
}  // namespace vigil::control
