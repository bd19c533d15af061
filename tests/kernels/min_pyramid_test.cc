#include "kernels/min_pyramid.h"

#include <random>
#include <tuple>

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

// Channels taken together answer as each channel alone would.
TEST(MinPyramidTest, TexelChannelsMatchSingleChannelPyramids) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> value(0.5f, 5.0f);
  const int w = 97, h = 61;
  std::vector<MinTexel<4>> texels(w * h);
  std::array<std::vector<float>, 4> channels;
  for (auto& c : channels) c.resize(w * h);
  for (int i = 0; i < w * h; ++i) {
    for (int c = 0; c < 4; ++c) channels[c][i] = texels[i].v[c] = value(rng);
  }
  BasicMinPyramid<MinTexel<4>> pyramid;
  std::copy(texels.begin(), texels.end(), pyramid.Base(w, h, 0));
  pyramid.BuildAbove();
  std::array<MinPyramid, 4> single;
  for (int c = 0; c < 4; ++c) single[c].Build(channels[c].data(), w, h);
  std::uniform_int_distribution<int> u(-3, w + 2), v(-3, h + 2);
  for (int q = 0; q < 1000; ++q) {
    int u0 = u(rng), u1 = u(rng), v0 = v(rng), v1 = v(rng);
    if (u0 > u1) std::swap(u0, u1);
    if (v0 > v1) std::swap(v0, v1);
    const MinTexel<4> m = pyramid.Query(u0, v0, u1, v1);
    for (int c = 0; c < 4; ++c) ASSERT_EQ(m.v[c], single[c].Query(u0, v0, u1, v1)) << c;
  }
  // From level 1 up (filled with 2×2 minima): still a lower bound, and the
  // same answer wherever a query would not have read level 0.
  BasicMinPyramid<MinTexel<4>> coarse;
  MinTexel<4>* level1 = coarse.Base(w, h, 1);
  const int w1 = (w + 1) / 2, h1 = (h + 1) / 2;
  for (int b = 0; b < h1; ++b) {
    for (int a = 0; a < w1; ++a) {
      MinTexel<4> m = MinTexel<4>::Infinity();
      for (int y = 2 * b; y <= std::min(2 * b + 1, h - 1); ++y) {
        for (int x = 2 * a; x <= std::min(2 * a + 1, w - 1); ++x) m = Min(m, texels[y * w + x]);
      }
      level1[b * w1 + a] = m;
    }
  }
  coarse.BuildAbove();
  for (int q = 0; q < 1000; ++q) {
    int u0 = u(rng), u1 = u(rng), v0 = v(rng), v1 = v(rng);
    if (u0 > u1) std::swap(u0, u1);
    if (v0 > v1) std::swap(v0, v1);
    const MinTexel<4> fine = pyramid.Query(u0, v0, u1, v1), m = coarse.Query(u0, v0, u1, v1);
    for (int c = 0; c < 4; ++c) {
      ASSERT_LE(m.v[c], fine.v[c]);
      const int su = std::min(u1, w - 1) - std::max(u0, 0), sv = std::min(v1, h - 1) - std::max(v0, 0);
      if (su >= kQuerySpan || sv >= kQuerySpan) {
        ASSERT_EQ(m.v[c], fine.v[c]);
      }
    }
  }
}

// A query is exactly the minimum over the blocks of the level it picks,
// whether it reads them one by one or as overlapping 2×2 or 4×4 windows.
TEST(MinPyramidTest, QueryIsTheMinimumOverItsLevelsBlocks) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> value(0.5f, 5.0f);
  for (const auto& [w, h, base] : {std::tuple{640, 480, 1}, std::tuple{97, 61, 0}, std::tuple{33, 200, 1}}) {
    MinPyramid pyramid;
    float* level = pyramid.Base(w, h, base);
    const int bw = pyramid.level_width(base), bh = pyramid.level_height(base);
    for (int i = 0; i < bw * bh; ++i) level[i] = value(rng);
    pyramid.BuildAbove();
    std::uniform_int_distribution<int> u(0, w - 1), v(0, h - 1);
    for (int q = 0; q < 5000; ++q) {
      int u0 = u(rng), u1 = u(rng), v0 = v(rng), v1 = v(rng);
      if (u0 > u1) std::swap(u0, u1);
      if (v0 > v1) std::swap(v0, v1);
      if (q % 2 == 0) {  // footprint-sized
        u1 = std::min(u0 + static_cast<int>(rng() % 48), w - 1);
        v1 = std::min(v0 + static_cast<int>(rng() % 48), h - 1);
      }
      const size_t l = SpanLevel(u0, v0, u1, v1, pyramid.base(), pyramid.num_levels(), kQuerySpan);
      ASSERT_LE((u1 >> l) - (u0 >> l), 7);
      float m = std::numeric_limits<float>::infinity();
      for (int b = v0 >> l; b <= v1 >> l; ++b) {
        for (int a = u0 >> l; a <= u1 >> l; ++a) m = std::min(m, pyramid.level(l)[b * pyramid.level_width(l) + a]);
      }
      ASSERT_EQ(pyramid.Query(u0, v0, u1, v1), m) << u0 << " " << u1 << " " << v0 << " " << v1 << " level " << l;
    }
  }
}

// SpanLevel computes what the search it replaces found.
TEST(MinPyramidTest, SpanLevelIsTheLowestLevelThatFits) {
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> coordinate(0, 1000);
  for (int q = 0; q < 100000; ++q) {
    int u0 = coordinate(rng), u1 = coordinate(rng), v0 = coordinate(rng), v1 = coordinate(rng);
    if (u0 > u1) std::swap(u0, u1);
    if (v0 > v1) std::swap(v0, v1);
    if (q % 3 == 0) u1 = u0 + static_cast<int>(rng() % 40);  // small ones too
    const size_t lowest = rng() % 3, num_levels = 4 + rng() % 8;
    for (const int span : {4, 8}) {
      size_t l = lowest;
      while (l + 1 < num_levels && ((u1 >> l) - (u0 >> l) >= span || (v1 >> l) - (v0 >> l) >= span)) ++l;
      ASSERT_EQ(SpanLevel(u0, v0, u1, v1, lowest, num_levels, span), l)
          << u0 << " " << u1 << " " << v0 << " " << v1 << " span " << span;
    }
  }
}

// MinMaxPyramid: for each level L, never below the largest level-L
// minimum among the texels a rectangle meets; so every sub-rectangle with
// 2^(L+1) − 1 pixels per axis has its minimum at or below it.
TEST(MinMaxPyramidTest, BoundsTheMinimumOfEveryLargeEnoughSubRectangle) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> value(0.5f, 5.0f);
  const int w = 203, h = 117;
  std::vector<MinTexel<4>> texels(w * h);
  for (MinTexel<4>& t : texels) t.v = {value(rng), value(rng), value(rng), value(rng)};
  BasicMinPyramid<MinTexel<4>> pyramid;
  std::copy(texels.begin(), texels.end(), pyramid.Base(w, h, 0));
  pyramid.BuildAbove();
  MinMaxPyramid maxima;
  maxima.Build(pyramid, [](const MinTexel<4>& t) { return t.v[1]; });
  ASSERT_EQ(maxima.num_levels(), pyramid.num_levels());
  std::uniform_int_distribution<int> u(0, w - 1), v(0, h - 1);
  long sub_rectangles = 0;
  for (int q = 0; q < 300; ++q) {
    int u0 = u(rng), u1 = u(rng), v0 = v(rng), v1 = v(rng);
    if (u0 > u1) std::swap(u0, u1);
    if (v0 > v1) std::swap(v0, v1);
    for (size_t L = 0; L < 4; ++L) {
      const float bound = maxima.QueryMax(L, u0, v0, u1, v1);
      // The level-L minima of the texels the rectangle meets.
      const int s = 1 << L;
      for (int b = v0 / s; b <= v1 / s; ++b) {
        for (int a = u0 / s; a <= u1 / s; ++a) {
          float m = std::numeric_limits<float>::infinity();
          for (int y = b * s; y < std::min((b + 1) * s, h); ++y) {
            for (int x = a * s; x < std::min((a + 1) * s, w); ++x) m = std::min(m, texels[y * w + x].v[1]);
          }
          ASSERT_LE(m, bound) << "level " << L;
        }
      }
      // Sub-rectangles of the smallest size that always holds a texel.
      const int run = 2 * s - 1;
      if (u1 - u0 + 1 < run || v1 - v0 + 1 < run) continue;
      for (int trial = 0; trial < 5; ++trial) {
        const int x0 = u0 + static_cast<int>(rng() % (u1 - u0 + 2 - run));
        const int y0 = v0 + static_cast<int>(rng() % (v1 - v0 + 2 - run));
        float m = std::numeric_limits<float>::infinity();
        for (int y = y0; y < y0 + run; ++y) {
          for (int x = x0; x < x0 + run; ++x) m = std::min(m, texels[y * w + x].v[1]);
        }
        ASSERT_LE(m, bound) << "level " << L;
        ++sub_rectangles;
      }
    }
  }
  EXPECT_GT(sub_rectangles, 1000);
}

}  // namespace
}  // namespace vigil::kernels
