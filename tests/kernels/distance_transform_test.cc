#include "kernels/distance_transform.h"

#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace vigil::kernels {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// min_j (f[j] + (i − j)²), by its definition.
float BruteForce(const std::vector<float>& f, int i) {
  float best = kInf;
  for (int j = 0; j < static_cast<int>(f.size()); ++j) {
    const float d = static_cast<float>(i - j);
    best = std::min(best, f[j] + d * d);
  }
  return best;
}

// Random lines: all +inf, sparse or dense finite values, lengths 1-70.
std::vector<float> RandomLine(std::mt19937& rng, int n, bool binary) {
  const double density = std::vector<double>{0.0, 0.02, 0.2, 0.9}[rng() % 4];
  std::bernoulli_distribution finite(density);
  std::uniform_real_distribution<float> value(0.0f, 30.0f);
  std::vector<float> f(n);
  for (float& x : f) x = finite(rng) ? (binary ? 0.0f : std::round(value(rng))) : kInf;
  return f;
}

// The lower envelope against the definition. Fails if the envelope keeps
// the parabolas that a new one hides (its pop loop never runs).
TEST(DistanceTransformTest, TheEnvelopeMatchesTheDefinition) {
  std::mt19937 rng(3);
  DistanceLineScratch scratch;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 70);
    const std::vector<float> f = RandomLine(rng, n, false);
    std::vector<float> out(n);
    DistanceTransform1d(f.data(), out.data(), n, 1, scratch);
    for (int i = 0; i < n; ++i) ASSERT_EQ(out[i], BruteForce(f, i)) << "sample " << i << " of " << n;
  }
}

// Two scans for 0/+inf lines. Fails if either scan is dropped (the nearest
// seed on one side is missed) or a seed is not recognised in the second.
TEST(DistanceTransformTest, SeedLinesTakeTheNearestSeedEitherSide) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 70);
    const std::vector<float> f = RandomLine(rng, n, true);
    std::vector<float> line = f;
    SeedDistance1d(line.data(), n);
    for (int i = 0; i < n; ++i) ASSERT_EQ(line[i], BruteForce(f, i)) << "sample " << i << " of " << n;
  }
}

// Sixteen lanes at once, by windows and by the chooser: lanes that hold no
// finite value beside lanes whose nearest root is far, and batches of
// finite values only (the windows' case in the fusion: there the grid's
// sides are roots). Fails if the window stops before r² reaches every
// lane's best (at the smallest lane's best instead of the largest), or one
// step short of the line's ends (r < n − 1).
TEST(DistanceTransformTest, LanesMatchTheDefinitionPerLane) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> value(0.0f, 40.0f);
  constexpr int L = kDistanceLanes;
  DistanceLineScratch scratch;
  int windowed = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 70);
    const bool all_finite = trial % 2 == 0;
    std::vector<std::vector<float>> lanes(L);
    for (auto& lane : lanes) {
      lane = RandomLine(rng, n, false);
      if (all_finite) {
        for (float& x : lane) x = std::round(value(rng));
      }
    }
    std::vector<float> in(static_cast<size_t>(n) * L), by_window(in.size()), chosen(in.size());
    float steps = 0.0f;
    for (int t = 0; t < n; ++t) {
      float top = 0.0f;
      for (int l = 0; l < L; ++l) top = std::max(top, in[t * L + l] = lanes[l][t]);
      steps += std::sqrt(top);
    }
    windowed += steps <= 8.0f * n;
    DistanceWindowLanes(in.data(), by_window.data(), n);
    DistanceTransformLanes(in.data(), chosen.data(), n, scratch);
    for (int l = 0; l < L; ++l) {
      for (int i = 0; i < n; ++i) {
        const float expected = BruteForce(lanes[l], i);
        ASSERT_EQ(by_window[i * L + l], expected) << "window: lane " << l << ", sample " << i << " of " << n;
        ASSERT_EQ(chosen[i * L + l], expected) << "chosen: lane " << l << ", sample " << i << " of " << n;
      }
    }
  }
  // The test's own coverage: both of the chooser's ways were taken.
  EXPECT_GT(windowed, 100);
  EXPECT_LT(windowed, 500);
}

}  // namespace
}  // namespace vigil::kernels
