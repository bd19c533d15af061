#include "fusion/nearest_obstacles.h"

#include <random>

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/default_robot.h"

namespace vigil::fusion {
namespace {

std::vector<ObstacleSphere> RandomObstacles(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> x(-3, 3), z(0, 2.5);
  std::normal_distribution<double> blob(0, 0.2);
  std::vector<ObstacleSphere> out;
  for (int i = 0; i < n; ++i) {
    ObstacleSphere o;
    // Half scattered, half a clump (a person).
    o.p_W = i % 2 ? Eigen::Vector3d(x(rng), x(rng), z(rng))
                  : Eigen::Vector3d(1.2 + blob(rng), 0.5 + blob(rng), 1.0 + blob(rng));
    o.t_reach_s = static_cast<float>(i) * 0.001f;
    out.push_back(o);
  }
  return out;
}

double BruteForce(const std::vector<ObstacleSphere>& obstacles, const Eigen::Vector3d& p, int* index) {
  double best = std::numeric_limits<double>::infinity();
  for (int o = 0; o < static_cast<int>(obstacles.size()); ++o) {
    const double d = (obstacles[o].p_W - p).norm();
    if (d < best) {
      best = d;
      *index = o;
    }
  }
  return best;
}

TEST(NearestObstaclesTest, NearestMatchesBruteForce) {
  std::mt19937_64 rng(3);
  for (const double bucket : {0.1, 0.4, 2.0}) {
    const std::vector<ObstacleSphere> obstacles = RandomObstacles(800, rng);
    const NearestObstacles nearest(obstacles, 0.0866, bucket);
    std::uniform_real_distribution<double> q(-5, 5);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d p(q(rng), q(rng), q(rng));
      int expected = -1;
      const double d = BruteForce(obstacles, p, &expected);
      const auto [o, distance] = nearest.Nearest(p);
      ASSERT_GE(o, 0);
      EXPECT_DOUBLE_EQ(distance, d) << "bucket " << bucket;
      EXPECT_DOUBLE_EQ((obstacles[o].p_W - p).norm(), d);
    }
  }
  const NearestObstacles empty({}, 0.05, 0.2);
  EXPECT_EQ(empty.Nearest(Eigen::Vector3d::Zero()).first, -1);
}

// Far from the origin (a georeferenced world frame: 3·10⁷ and 8·10⁷ m) the
// rounding of the bucket arithmetic grows with the coordinates: the same
// nearest obstacle as brute force, tie-break included (the lowest index),
// with obstacles and queries on bucket faces, duplicates and ties. Fails
// with a fixed slack of 1e-9·bucket in the bucket skip (5 of 280 000
// queries differ).
TEST(NearestObstaclesTest, NearestMatchesBruteForceFarFromTheOrigin) {
  std::mt19937_64 rng(1);
  const double bucket = 0.2;
  int mismatches = 0;
  for (int trial = 0; trial < 1400; ++trial) {
    const double offset = trial % 2 ? 3e7 : 8e7;
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    std::uniform_int_distribution<int> lattice(-20, 20);
    std::vector<ObstacleSphere> obstacles;
    const int n = 1 + static_cast<int>(rng() % 200);
    for (int i = 0; i < n; ++i) {
      ObstacleSphere o;
      o.p_W = rng() % 2 ? Eigen::Vector3d(offset + lattice(rng) * bucket / 2, lattice(rng) * bucket / 2,
                                          lattice(rng) * bucket / 2)
                        : Eigen::Vector3d(offset + u(rng), u(rng), u(rng));
      obstacles.push_back(o);
    }
    for (int i = 0; i < n / 4; ++i) obstacles.push_back(obstacles[rng() % obstacles.size()]);  // ties
    const NearestObstacles nearest(obstacles, 0.05, bucket);
    for (int i = 0; i < 200; ++i) {
      Eigen::Vector3d p = rng() % 2 ? Eigen::Vector3d(offset + lattice(rng) * bucket / 4, lattice(rng) * bucket / 4,
                                                      lattice(rng) * bucket / 4)
                                    : Eigen::Vector3d(offset + 1.5 * u(rng), 1.5 * u(rng), 1.5 * u(rng));
      if (i % 7 == 0) p = obstacles[rng() % obstacles.size()].p_W + Eigen::Vector3d(bucket / 2, 0, 0);
      // Brute force on squared distances, as Nearest compares them (norms
      // can tie where their squares do not).
      int expected = -1;
      double best_sq = std::numeric_limits<double>::infinity();
      for (int o = 0; o < static_cast<int>(obstacles.size()); ++o) {
        const double d_sq = (obstacles[o].p_W - p).squaredNorm();
        if (d_sq < best_sq) {
          best_sq = d_sq;
          expected = o;
        }
      }
      const auto [o, distance] = nearest.Nearest(p);
      mismatches += o != expected || distance != std::sqrt(best_sq);
    }
  }
  EXPECT_EQ(mismatches, 0);
}

// The bounded query against brute force on squared distances: the lowest
// index among the nearest centres with |p − c|² ≤ within², or none, with
// ties, duplicates and limits that fall exactly on a centre's distance.
// Catches: the limit compared unsquared with the squared distances, a
// centre exactly at the limit dropped (d < limit), the ring search stopped
// before the ball is covered, and an unbounded nearest returned beyond it.
TEST(NearestObstaclesTest, NearestWithinMatchesBruteForce) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  int found = 0, none = 0, mismatches = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const double bucket = trial % 3 == 0 ? 0.1 : trial % 3 == 1 ? 0.25 : 0.7;
    std::vector<ObstacleSphere> obstacles = RandomObstacles(1 + static_cast<int>(rng() % 300), rng);
    for (size_t i = 0; i < obstacles.size() / 5; ++i) obstacles.push_back(obstacles[rng() % obstacles.size()]);
    const NearestObstacles nearest(obstacles, 0.05, bucket);
    std::uniform_real_distribution<double> q(-4, 4);
    for (int i = 0; i < 300; ++i) {
      const Eigen::Vector3d p = i % 2 ? Eigen::Vector3d(q(rng), q(rng), q(rng))
                                      : obstacles[rng() % obstacles.size()].p_W + 0.3 * Eigen::Vector3d::Random();
      double within = 1.5 * u(rng);
      if (i % 5 == 0) within = (obstacles[rng() % obstacles.size()].p_W - p).norm();  // a centre on the limit
      int expected = -1;
      double best_sq = std::numeric_limits<double>::infinity();
      for (int o = 0; o < static_cast<int>(obstacles.size()); ++o) {
        const double d_sq = (obstacles[o].p_W - p).squaredNorm();
        if (d_sq <= within * within && d_sq < best_sq) {
          best_sq = d_sq;
          expected = o;
        }
      }
      const auto [o, distance] = nearest.NearestWithin(p, within);
      if (expected < 0) {
        ++none;
        mismatches += o != -1 || !std::isinf(distance);
      } else {
        ++found;
        mismatches += o != expected || distance != std::sqrt(best_sq);
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(found, 2000);  // both outcomes are exercised
  EXPECT_GT(none, 2000);
  const NearestObstacles empty({}, 0.05, 0.2);
  EXPECT_EQ(empty.NearestWithin(Eigen::Vector3d::Zero(), 1.0).first, -1);
}

// The shield's time-indexed query against brute force, with arrival times
// spread over 0–1 s and some NaN (a NaN arrival counts as "there now").
// Catches: the filter on the wrong side (t_arrive ≥ t), returning the
// nearest of all, a bucket range that misses the ball's edge.
TEST(NearestObstaclesTest, NearestArrivedByMatchesBruteForce) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (const double bucket : {0.1, 0.4}) {
    std::vector<ObstacleSphere> obstacles = RandomObstacles(800, rng);
    for (size_t o = 0; o < obstacles.size(); ++o) {
      obstacles[o].t_arrive_s = o % 50 == 7 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(u(rng));
    }
    const NearestObstacles nearest(obstacles, 0.0866, bucket);
    std::uniform_real_distribution<double> q(-3, 3);
    int found = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d p = i % 2 ? Eigen::Vector3d(q(rng), q(rng), 0.5 * q(rng) + 1.0)
                                      : Eigen::Vector3d(1.2 + 0.3 * q(rng), 0.5 + 0.3 * q(rng), 1.0 + 0.3 * q(rng));
      const double t_by = u(rng), within = 0.5 * u(rng);
      double expected = std::numeric_limits<double>::infinity();
      for (const ObstacleSphere& o : obstacles) {
        if (o.t_arrive_s > t_by) continue;
        const double d = (o.p_W - p).norm();
        if (d <= within) expected = std::min(expected, d);
      }
      const double got = nearest.NearestArrivedBy(p, t_by, within);
      if (std::isinf(expected)) {
        EXPECT_TRUE(std::isinf(got)) << got;
      } else {
        EXPECT_DOUBLE_EQ(got, expected);
        ++found;
      }
    }
    EXPECT_GT(found, 200);  // the queries do find obstacles
  }
  const NearestObstacles empty({}, 0.05, 0.2);
  EXPECT_TRUE(std::isinf(empty.NearestArrivedBy(Eigen::Vector3d::Zero(), 1.0, 1.0)));
}

// The shield's swept query: the nearest arrived centre to a segment,
// against the segment sampled every 0.1 mm (truth within 0.05 mm).
// Catches: the projection parameter not clamped to the segment (a centre
// beyond an end measured to the line), the bucket box of one end only,
// the arrival filter dropped.
TEST(NearestObstaclesTest, NearestToSegmentArrivedByMatchesBruteForce) {
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(0, 1), q(-3, 3), step(-0.3, 0.3);
  for (const double bucket : {0.1, 0.4}) {
    std::vector<ObstacleSphere> obstacles = RandomObstacles(800, rng);
    for (size_t o = 0; o < obstacles.size(); ++o) {
      obstacles[o].t_arrive_s = o % 50 == 7 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(u(rng));
    }
    const NearestObstacles nearest(obstacles, 0.0866, bucket);
    int found = 0;
    for (int i = 0; i < 400; ++i) {
      const Eigen::Vector3d a = i % 2 ? Eigen::Vector3d(q(rng), q(rng), 0.5 * q(rng) + 1.0)
                                      : Eigen::Vector3d(1.2 + 0.3 * q(rng), 0.5 + 0.3 * q(rng), 1.0 + 0.3 * q(rng));
      const Eigen::Vector3d b = i % 7 == 0 ? a : Eigen::Vector3d(a + Eigen::Vector3d(step(rng), step(rng), step(rng)));
      const double t_by = u(rng), within = 0.5 * u(rng);
      const int samples = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 1e-4)));
      double expected = std::numeric_limits<double>::infinity();
      for (const ObstacleSphere& o : obstacles) {
        if (o.t_arrive_s > t_by || (o.p_W - 0.5 * (a + b)).norm() > within + 0.5 * (b - a).norm()) continue;
        for (int k = 0; k <= samples; ++k) {
          const double d = (o.p_W - (a + (static_cast<double>(k) / samples) * (b - a))).norm();
          if (d <= within) expected = std::min(expected, d);
        }
      }
      const double got = nearest.NearestToSegmentArrivedBy(a, b, t_by, within);
      if (std::isinf(expected)) {
        if (!std::isinf(got)) {
          EXPECT_GT(got, within - 5e-5);  // within 0.05 mm of the edge
        }
      } else {
        EXPECT_LE(got, expected + 1e-12);
        EXPECT_GE(got, expected - 5e-5);
        ++found;
      }
    }
    EXPECT_GT(found, 40);
  }
}

TEST(NearestObstaclesTest, RobotQueriesMatchBruteForce) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  std::mt19937_64 rng(4);
  const std::vector<ObstacleSphere> obstacles = RandomObstacles(300, rng);
  const double r_o = 0.5 * std::sqrt(3.0) * 0.1;  // (√3/2)·r for 10 cm cells
  const NearestObstacles nearest(obstacles, r_o, 0.4);

  const std::vector<SpherePair> per_sphere = nearest.PerSphere(model, data);
  ASSERT_EQ(per_sphere.size(), static_cast<size_t>(model.num_spheres()));
  for (const SpherePair& p : per_sphere) {
    int expected = -1;
    const double d = BruteForce(obstacles, data.p_WS.col(p.robot_sphere), &expected);
    EXPECT_DOUBLE_EQ(p.distance_m, d - model.spheres[p.robot_sphere].radius - r_o);
    EXPECT_EQ(p.t_reach_s, obstacles[p.obstacle].t_reach_s);
  }

  const std::vector<LinkPair> per_link = nearest.PerLink(model, data);
  EXPECT_EQ(per_link.size(), 9u);  // base_link, iiwa_link_0..7
  for (const LinkPair& p : per_link) {
    double best = std::numeric_limits<double>::infinity();
    for (int s = 0; s < model.num_spheres(); ++s) {
      if (model.spheres[s].link != p.link) continue;
      for (const ObstacleSphere& o : obstacles) {
        best = std::min(best, (o.p_W - data.p_WS.col(s)).norm() - model.spheres[s].radius - r_o);
      }
    }
    EXPECT_DOUBLE_EQ(p.distance_m, best) << model.links[p.link].name;
  }

  for (const SpherePair& p : nearest.PerLinkForAllSpheres(model, data)) {
    const int link = model.spheres[p.robot_sphere].link;
    const auto it = std::find_if(per_link.begin(), per_link.end(), [&](const LinkPair& l) { return l.link == link; });
    ASSERT_NE(it, per_link.end());
    EXPECT_EQ(p.obstacle, it->obstacle);
    EXPECT_GE(p.distance_m, it->distance_m - 1e-12);  // the link's nearest, not this sphere's
  }
}

}  // namespace
}  // namespace vigil::fusion
