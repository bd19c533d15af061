#include "fusion/reachability.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/default_robot.h"

namespace vigil::fusion {
namespace {

using testing::DefaultRobotWithoutMeshes;

// Distance from p to the axis-aligned cell box.
double BoxDistance(const kernels::VoxelGrid& g, int i, int j, int k, const Eigen::Vector3d& p) {
  const Eigen::Vector3d lo = g.origin_W + g.resolution_m * Eigen::Vector3d(i, j, k);
  const Eigen::Vector3d hi = lo + Eigen::Vector3d::Constant(g.resolution_m);
  return (p - p.cwiseMax(lo).cwiseMin(hi)).norm();
}

// The cells of `g` a sphere (centre c, radius r) touches.
std::vector<std::int64_t> TouchedCells(const kernels::VoxelGrid& g, const Eigen::Vector3d& c, double r) {
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, g.Coordinate(c[a] - r, a));
    hi[a] = std::min(g.dims[a] - 1, g.Coordinate(c[a] + r, a));
  }
  std::vector<std::int64_t> cells;
  for (int k = lo[2]; k <= hi[2]; ++k) {
    for (int j = lo[1]; j <= hi[1]; ++j) {
      for (int i = lo[0]; i <= hi[0]; ++i) {
        if (BoxDistance(g, i, j, k, c) <= r) cells.push_back(g.Index(i, j, k));
      }
    }
  }
  return cells;
}

// Random motions within the velocity and joint limits: wherever a robot
// sphere is at time t, every cell it touches must have T_min <= t.
TEST(ReachabilityGridTest, ConservativeAlongSampledMotions) {
  const robot::Model model = DefaultRobotWithoutMeshes();
  const kernels::VoxelGrid grid = kernels::VoxelGrid::Centred({0, 0, 1.25}, {6, 6, 2.5}, 0.1);
  ReachabilityGrid reach(model, grid);
  robot::Data start(model), moving(model);
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  long checks = 0, positive = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q = model.home;
    for (int d = 0; d < model.num_dofs(); ++d) {
      q[d] = std::clamp(q[d] + (d < 3 ? 0.5 : 1.0) * unit(rng), model.dofs[d].q_min, model.dofs[d].q_max);
    }
    robot::ForwardKinematics(model, start, q);
    robot::ComputeSphereCentres(model, start);
    reach.Update(start);
    Eigen::VectorXd v(model.num_dofs());
    const double dt = 0.01;
    for (int step = 1; step <= 100; ++step) {
      if ((step - 1) % 10 == 0) {  // new velocities every 0.1 s, mostly at the limits
        for (int d = 0; d < model.num_dofs(); ++d) {
          v[d] = model.dofs[d].v_max * (unit(rng) < 0 ? -1.0 : 1.0) * (trial % 2 ? 1.0 : std::abs(unit(rng)));
        }
      }
      for (int d = 0; d < model.num_dofs(); ++d) {
        q[d] = std::clamp(q[d] + dt * v[d], model.dofs[d].q_min, model.dofs[d].q_max);
      }
      const double t = step * dt;
      robot::ForwardKinematics(model, moving, q);
      robot::ComputeSphereCentres(model, moving);
      for (int s = 0; s < model.num_spheres(); ++s) {
        const Eigen::Vector3d c = moving.p_WS.col(s);
        const double r = model.spheres[s].radius;
        for (const std::int64_t cell : TouchedCells(grid, c, r)) {
          const float bound = reach.time(cell);
          ++checks;
          positive += bound > 0;
          ASSERT_LE(bound, t + 1e-6) << "trial " << trial << " sphere " << s << " t " << t;
        }
        // The point bound, at the sphere's farthest surface point from its start.
        const Eigen::Vector3d away = c + r * (c - start.p_WS.col(s)).normalized();
        if ((c - start.p_WS.col(s)).norm() > 1e-9) {
          ASSERT_LE(reach.TimeToReach(start, away), t + 1e-9);
        }
      }
    }
  }
  EXPECT_GT(checks, 100000);
  EXPECT_GT(positive, checks / 10);  // the bound is not trivially zero
}

// The hardest motion we know: arm stretched out horizontally, base yaw and
// joint 1 turning it the same way at full speed while the base drives along
// the tip's path. The tip then nears its speed bound: the bound must hold,
// and it must not be vacuous (some touched cell's bound is a fair share of
// the time it took), or the random motions above would prove little.
TEST(ReachabilityGridTest, AdversarialSweepStaysWithinTheBound) {
  const robot::Model model = DefaultRobotWithoutMeshes();
  const kernels::VoxelGrid grid = kernels::VoxelGrid::Centred({0, 0, 1.0}, {6, 6, 2.5}, 0.05);
  ReachabilityGrid reach(model, grid);
  robot::Data start(model), moving(model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model.num_dofs());
  q[4] = 1.5;  // iiwa joint 2: the arm points along +x
  robot::ForwardKinematics(model, start, q);
  robot::ComputeSphereCentres(model, start);
  reach.Update(start);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(model.num_dofs());
  v[1] = model.dofs[1].v_max;  // base along +y: the tip's tangent
  v[2] = model.dofs[2].v_max;  // yaw, counter-clockwise
  v[3] = model.dofs[3].v_max;  // joint 1, counter-clockwise
  double largest_share = 0.0;
  for (int step = 1; step <= 30; ++step) {
    const double t = 0.01 * step;
    robot::ForwardKinematics(model, moving, q + t * v);
    robot::ComputeSphereCentres(model, moving);
    for (int s = 0; s < model.num_spheres(); ++s) {
      for (const std::int64_t cell : TouchedCells(grid, moving.p_WS.col(s), model.spheres[s].radius)) {
        const float bound = reach.time(cell);
        ASSERT_LE(bound, t + 1e-6) << "sphere " << s << " t " << t;
        largest_share = std::max(largest_share, bound / t);
      }
    }
  }
  // Measured: 0.46, so a bound even 2.2 times too fast would fail above.
  EXPECT_GT(largest_share, 0.4) << largest_share;
}

// The base's bound: driving diagonally at full speed (√2 m/s) with the arm
// stretched along the way and turning, every touched cell's bound holds;
// and the close range prunes (the arm's lever-arm sum alone put the whole
// 6 × 6 × 2.5 m grid within 0.5 s). Catches: an axis speed below
// √(v_x² + v_y²), or a reach that leaves out a link's offset.
TEST(ReachabilityGridTest, TheBaseBoundHoldsAndPrunes) {
  const robot::Model model = DefaultRobotWithoutMeshes();
  const kernels::VoxelGrid grid = kernels::VoxelGrid::Centred({0, 0, 1.25}, {6, 6, 2.5}, 0.1);
  ReachabilityGrid reach(model, grid);
  robot::Data start(model), moving(model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model.num_dofs());
  q[2] = M_PI / 4;  // facing the diagonal
  q[4] = 1.5;       // the arm along it
  robot::ForwardKinematics(model, start, q);
  robot::ComputeSphereCentres(model, start);
  reach.Update(start);
  long within_half = 0, within_one = 0, positive = 0, checks = 0;
  for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
    within_half += reach.time(c) <= 0.5f;
    within_one += reach.time(c) <= 1.0f;
  }
  std::printf("cells within 0.5 s: %.1f%%, within 1 s: %.1f%% of the grid\n", 100.0 * within_half / grid.num_cells(),
              100.0 * within_one / grid.num_cells());
  EXPECT_LT(within_one, grid.num_cells() * 9 / 10);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(model.num_dofs());
  v[0] = model.dofs[0].v_max;
  v[1] = model.dofs[1].v_max;
  v[3] = model.dofs[3].v_max * 0.2;  // a slow turn of joint 1, the tip sweeping ahead
  for (int step = 1; step <= 20; ++step) {
    const double t = 0.1 * step;
    robot::ForwardKinematics(model, moving, q + t * v);
    robot::ComputeSphereCentres(model, moving);
    for (int s = 0; s < model.num_spheres(); ++s) {
      for (const std::int64_t cell : TouchedCells(grid, moving.p_WS.col(s), model.spheres[s].radius)) {
        const float bound = reach.time(cell);
        ++checks;
        positive += bound > 0.3f;
        ASSERT_LE(bound, t + 1e-6) << "sphere " << s << " t " << t;
      }
    }
  }
  EXPECT_GT(checks, 1000);
  EXPECT_GT(positive, 100);  // not vacuous
}

TEST(ReachabilityGridTest, TimesGrowWithDistanceAndCoverTheRobot) {
  const robot::Model model = DefaultRobotWithoutMeshes();
  const kernels::VoxelGrid grid = kernels::VoxelGrid::Centred({0, 0, 1.25}, {6, 6, 2.5}, 0.1);
  ReachabilityGrid reach(model, grid);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  reach.Update(data);
  for (int s = 0; s < model.num_spheres(); ++s) {
    const Eigen::Vector3d c = data.p_WS.col(s);
    EXPECT_EQ(reach.time(grid.Index(grid.Coordinate(c.x(), 0), grid.Coordinate(c.y(), 1),
                                    grid.Coordinate(c.z(), 2))), 0.0f);
    EXPECT_GT(reach.sphere_speed_bounds()[s], 0.0);
  }
  // Along +x from the robot, times never decrease.
  float previous = 0.0f;
  for (int i = grid.Coordinate(0.6, 0); i < grid.dims[0]; ++i) {
    const float t = reach.time(grid.Index(i, grid.Coordinate(0.0, 1), grid.Coordinate(0.5, 2)));
    EXPECT_GE(t, previous);
    previous = t;
  }
  EXPECT_GT(previous, 0.1f);
  // A sphere on the base moves at most at the base's speeds plus yaw.
  const int base_sphere = 0;
  EXPECT_EQ(model.links[model.spheres[base_sphere].link].name, "base_link");
  EXPECT_LT(reach.sphere_speed_bounds()[base_sphere], 1.0 + 1.0 + 1.0 * 1.5);
}

}  // namespace
}  // namespace vigil::fusion
