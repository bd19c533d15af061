#include "kernels/min_pyramid.h"

#include <random>

#include <gtest/gtest.h>

namespace vigil::kernels {
namespace {

// Against the obvious loop: never above the true minimum, and equal when
// the rectangle is a single pixel.
TEST(MinPyramidTest, QueryIsALowerBoundOnTheRectangleMinimum) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> value(0.5f, 5.0f);
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{37, 11}, std::pair{541, 1}}) {
    std::vector<float> image(static_cast<size_t>(w) * h);
    for (float& v : image) v = value(rng);
    MinPyramid pyramid;
    pyramid.Build(image.data(), w, h);
    std::uniform_int_distribution<int> u(0, w - 1), v(0, h - 1);
    for (int q = 0; q < 2000; ++q) {
      int u0 = u(rng), u1 = u(rng), v0 = v(rng), v1 = v(rng);
      if (u0 > u1) std::swap(u0, u1);
      if (v0 > v1) std::swap(v0, v1);
      if (q % 4 == 0) u1 = std::min(u0 + 3, w - 1);  // small footprints too
      float truth = std::numeric_limits<float>::infinity();
      for (int y = v0; y <= v1; ++y) {
        for (int x = u0; x <= u1; ++x) truth = std::min(truth, image[y * w + x]);
      }
      ASSERT_LE(pyramid.Query(u0, v0, u1, v1), truth);
    }
    const int x = w / 3, y = h / 2;
    EXPECT_EQ(pyramid.Query(x, y, x, y), image[y * w + x]);
    EXPECT_EQ(pyramid.Query(w + 5, 0, w + 9, 0), std::numeric_limits<float>::infinity());
  }
}

}  // namespace
}  // namespace vigil::kernels
