#include "kernels/window_min.h"

#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace vigil::kernels {
namespace {

// Against the definition, on random images with runs of +inf (the edge
// test's "no robot here"), every window radius up to beyond the image and
// sizes down to one pixel. Fails if the closing step's offset is off by one
// (window − top − 1) or if the columns' pass is skipped.
TEST(WindowMinTest, MatchesTheWindowMinimumEverywhere) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> value(0.0f, 10.0f);
  std::bernoulli_distribution empty(0.6);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const int width = 1 + static_cast<int>(rng() % 37), height = 1 + static_cast<int>(rng() % 23);
    const int M = static_cast<int>(rng() % 12) + (trial % 50 == 0 ? 1000 : 0);  // and far wider than the image
    std::vector<float> image(static_cast<size_t>(width) * height);
    for (float& x : image) x = empty(rng) ? kInf : value(rng);
    std::vector<float> filtered = image;
    WindowMin(filtered.data(), width, height, M);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        float expected = kInf;
        for (int b = std::max(0, v - M); b <= std::min(height - 1, v + M); ++b) {
          for (int a = std::max(0, u - M); a <= std::min(width - 1, u + M); ++a) {
            expected = std::min(expected, image[b * width + a]);
          }
        }
        ASSERT_EQ(filtered[v * width + u], expected)
            << "pixel (" << u << ", " << v << ") of " << width << " × " << height << ", M = " << M;
      }
    }
  }
}

}  // namespace
}  // namespace vigil::kernels
