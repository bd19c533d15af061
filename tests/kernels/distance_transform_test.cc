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

// Sixteen lanes at once, with lanes that hold no finite value beside lanes
// whose nearest root is far. Fails if the window stops before r² reaches
// every lane's best (at the smallest lane's best instead of the largest),
// or one step short of the line's ends (r < n − 1).
TEST(DistanceTransformTest, LanesMatchTheDefinitionPerLane) {
  std::mt19937 rng(11);
  constexpr int L = kDistanceLanes;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 70);
    std::vector<std::vector<float>> lanes(L);
    for (auto& lane : lanes) lane = RandomLine(rng, n, false);
    std::vector<float> in(static_cast<size_t>(n) * L), out(in.size());
    for (int t = 0; t < n; ++t) {
      for (int l = 0; l < L; ++l) in[t * L + l] = lanes[l][t];
    }
    DistanceTransformLanes(in.data(), out.data(), n);
    for (int l = 0; l < L; ++l) {
      for (int i = 0; i < n; ++i) {
        ASSERT_EQ(out[i * L + l], BruteForce(lanes[l], i)) << "lane " << l << ", sample " << i << " of " << n;
      }
    }
  }
}

}  // namespace
}  // namespace vigil::kernels
