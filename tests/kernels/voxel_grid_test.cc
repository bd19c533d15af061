#include "kernels/voxel_grid.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace vigil::kernels {
namespace {

TEST(VoxelGridTest, CentredGridIndexingRoundTrips) {
  const VoxelGrid g = VoxelGrid::Centred({1, 2, 1.25}, {6, 6, 2.5}, 0.1);
  EXPECT_EQ(g.dims, (std::array<int, 3>{60, 60, 25}));
  EXPECT_EQ(g.num_cells(), 90000);
  EXPECT_LT((g.origin_W - Eigen::Vector3d(-2, -1, 0)).norm(), 1e-12);
  for (const std::int64_t index : {std::int64_t{0}, std::int64_t{12345}, g.num_cells() - 1}) {
    const auto c = g.Cell(index);
    EXPECT_EQ(g.Index(c[0], c[1], c[2]), index);
    const Eigen::Vector3d centre = g.Centre(index);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(g.Coordinate(centre[a], a), c[a]);
  }
  EXPECT_TRUE(g.Contains(0, 0, 0));
  EXPECT_FALSE(g.Contains(60, 0, 0));
  EXPECT_FALSE(g.Contains(0, -1, 0));
  EXPECT_NEAR(g.half_diagonal_m(), 0.0866025, 1e-6);
  // 5 cm: dims round up to whole cells.
  EXPECT_EQ(VoxelGrid::Centred({0, 0, 0}, {1.01, 1, 1}, 0.05).dims[0], 21);
}

// FloorToInt is std::floor for every value an int holds, integers and
// values a hair below them included; beyond ±2^30 it clamps.
TEST(VoxelGridTest, FloorToIntIsFloor) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> value(-5000.0, 5000.0);
  for (int q = 0; q < 100000; ++q) {
    const double x = q % 3 == 0 ? std::round(value(rng)) : value(rng);
    for (const double y : {x, std::nextafter(x, -1e300), std::nextafter(x, 1e300)}) {
      ASSERT_EQ(FloorToInt(y), static_cast<int>(std::floor(y))) << y;
    }
  }
  EXPECT_EQ(FloorToInt(-0.0), 0);
  EXPECT_EQ(FloorToInt(-1e-300), -1);
  EXPECT_EQ(FloorToInt(1e300), 1 << 30);
  EXPECT_EQ(FloorToInt(-1e300), -(1 << 30));
}

}  // namespace
}  // namespace vigil::kernels
