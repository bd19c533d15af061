#pragma once
/// @file
/// A min-mipmap of an image: level 0 is the image, each level above holds
/// the minimum of 2×2 blocks of the one below. A rectangle query returns the
/// minimum over at most 8×8 blocks of the lowest level at which the
/// rectangle spans no more than eight blocks per axis. Those blocks cover
/// the rectangle, so the result is never larger than the true minimum: for
/// monitoring, a conservative answer (a superset of the pixels can only make
/// space look less free). The blocks overhang the rectangle by less than
/// 2/7 of its size per side (with four blocks per axis, by up to half: a
/// 10 cm cell beside the platform then took a box 20 cm away for its own).
/// Header-only: no TBB, Embree or OctoMap.
///
/// Each level also keeps the minima of its overlapping 2×2 and 4×4 windows,
/// so that a query of 2–4 × 2–4 blocks, or 4–8 × 4–8, reads four windows
/// instead of up to 64 blocks (the same blocks, the same minimum).
///
/// The texel is a float (MinPyramid) or several channels taken together
/// (MinTexel<N>, minimum per channel): one query then finds the level and
/// reads the blocks once for all channels.

#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <limits>
#include <type_traits>
#include <vector>

namespace vigil::kernels {

/// N channels of one pixel, combined channel by channel.
template <int N>
struct alignas(N % 4 == 0 ? 16 : alignof(float)) MinTexel {
  std::array<float, N> v;
  static MinTexel Infinity() {
    MinTexel t;
    t.v.fill(std::numeric_limits<float>::infinity());
    return t;
  }
};

inline float Min(float a, float b) { return std::min(a, b); }
template <int N>
MinTexel<N> Min(const MinTexel<N>& a, const MinTexel<N>& b) {
  MinTexel<N> m;
  for (int c = 0; c < N; ++c) m.v[c] = std::min(a.v[c], b.v[c]);
  return m;
}

template <typename T>
T InfiniteTexel() {
  if constexpr (std::is_same_v<T, float>) {
    return std::numeric_limits<float>::infinity();
  } else {
    return T::Infinity();
  }
}

/// The level a rectangle query reads: the lowest in [lowest, num_levels)
/// at which pixels [u0, u1] × [v0, v1] (non-empty) span at most `span`
/// (4 or 8) blocks per axis, or the top level. With 4 the blocks overhang
/// the rectangle by less than its own size on each axis, with 8 by less
/// than half of it. No search: with s = max(u1 − u0, v1 − v0), b its bit
/// width and k = log2(span), every level below b − k spans more (the span
/// at l is at least ⌊s / 2^l⌋ ≥ span) and level b − k + 1 spans at most
/// ⌊s / 2^l⌋ + 1 ≤ span / 2, so the answer is b − k or b − k + 1 (or
/// `lowest`, if higher).
inline size_t SpanLevel(int u0, int v0, int u1, int v1, size_t lowest, size_t num_levels, int span = 4) {
  assert(span == 4 || span == 8);
  const int k = span == 8 ? 3 : 2;
  const int bits = std::bit_width(static_cast<unsigned>(std::max(u1 - u0, v1 - v0)));
  size_t l = std::max(lowest, static_cast<size_t>(std::max(bits - k, 0)));
  if (l + 1 < num_levels && ((u1 >> l) - (u0 >> l) >= span || (v1 >> l) - (v0 >> l) >= span)) ++l;
  return std::min(l, num_levels - 1);
}

/// The span of Query's blocks per axis (SpanLevel's `span`).
inline constexpr int kQuerySpan = 8;

template <typename T>
class BasicMinPyramid {
 public:
  /// Builds from a row-major width × height image; reuses storage.
  void Build(const T* image, int width, int height) {
    std::copy(image, image + static_cast<size_t>(width) * height, Base(width, height, 0));
    BuildAbove();
  }

  /// The pyramid of a width × height image without the levels below
  /// `base`: returns level `base` (⌈width / 2^base⌉ wide, row-major), to be
  /// filled in place with the minima of its 2^base × 2^base pixel blocks
  /// before BuildAbove; reuses storage. Queries that would read a lower
  /// level read `base` instead: more pixels, so still a lower bound.
  T* Base(int width, int height, int base) {
    if (levels_.empty() || width != width_[0] || height != height_[0] || base != requested_base_) {
      Allocate(width, height, base);
    }
    return levels_[base_].data();
  }

  /// Builds every level above the base from it.
  void BuildAbove() {
    for (size_t l = base_ + 1; l < levels_.size(); ++l) {
      const std::vector<T>& below = levels_[l - 1];
      std::vector<T>& here = levels_[l];
      const int bw = width_[l - 1], bh = height_[l - 1];
      for (int v = 0; v < height_[l]; ++v) {
        const int v0 = 2 * v, v1 = std::min(2 * v + 1, bh - 1);
        for (int u = 0; u < width_[l]; ++u) {
          const int u0 = 2 * u, u1 = std::min(2 * u + 1, bw - 1);
          here[v * width_[l] + u] = Min(Min(below[v0 * bw + u0], below[v0 * bw + u1]),
                                        Min(below[v1 * bw + u0], below[v1 * bw + u1]));
        }
      }
    }
    // The minima of overlapping 2×2 windows (window (u, v) covers texels
    // u..u+1 × v..v+1, clamped at the edges), and of 4×4 windows from them
    // (u..u+3 × v..v+3: the 2×2 windows at u and u + 2, clamped).
    for (size_t l = base_; l < levels_.size(); ++l) {
      const std::vector<T>& here = levels_[l];
      std::vector<T>& window = windows_[l];
      std::vector<T>& window4 = windows4_[l];
      const int w = width_[l], h = height_[l];
      for (int v = 0; v < h; ++v) {
        const int v1 = std::min(v + 1, h - 1);
        for (int u = 0; u < w; ++u) {
          const int u1 = std::min(u + 1, w - 1);
          window[v * w + u] = Min(Min(here[v * w + u], here[v * w + u1]), Min(here[v1 * w + u], here[v1 * w + u1]));
        }
      }
      for (int v = 0; v < h; ++v) {
        const int v2 = std::min(v + 2, h - 1);
        for (int u = 0; u < w; ++u) {
          const int u2 = std::min(u + 2, w - 1);
          window4[v * w + u] =
              Min(Min(window[v * w + u], window[v * w + u2]), Min(window[v2 * w + u], window[v2 * w + u2]));
        }
      }
    }
  }

  /// A lower bound on the minimum over pixels [u0, u1] × [v0, v1]
  /// (inclusive, clipped to the image; +inf if empty).
  T Query(int u0, int v0, int u1, int v1) const {
    u0 = std::max(u0, 0);
    v0 = std::max(v0, 0);
    u1 = std::min(u1, width_[0] - 1);
    v1 = std::min(v1, height_[0] - 1);
    if (u0 > u1 || v0 > v1) return InfiniteTexel<T>();
    const size_t l = SpanLevel(u0, v0, u1, v1, base_, levels_.size(), kQuerySpan);
    const int a0 = u0 >> l, a1 = u1 >> l, b0 = v0 >> l, b1 = v1 >> l;
    const int w = width_[l];
    if (a0 < a1 && b0 < b1 && a1 - a0 < 4 && b1 - b0 < 4) {
      // Four overlapping 2×2 windows cover exactly the 2–4 × 2–4 texels.
      const std::vector<T>& window = windows_[l];
      return Min(Min(window[b0 * w + a0], window[b0 * w + a1 - 1]),
                 Min(window[(b1 - 1) * w + a0], window[(b1 - 1) * w + a1 - 1]));
    }
    if (a1 - a0 >= 3 && b1 - b0 >= 3 && a1 - a0 < 8 && b1 - b0 < 8) {
      // Four overlapping 4×4 windows cover exactly the 4–8 × 4–8 texels.
      const std::vector<T>& window = windows4_[l];
      return Min(Min(window[b0 * w + a0], window[b0 * w + a1 - 3]),
                 Min(window[(b1 - 3) * w + a0], window[(b1 - 3) * w + a1 - 3]));
    }
    const std::vector<T>& here = levels_[l];
    T m = InfiniteTexel<T>();
    for (int b = b0; b <= b1; ++b) {
      for (int a = a0; a <= a1; ++a) m = Min(m, here[b * w + a]);
    }
    return m;
  }

  int width() const { return width_.empty() ? 0 : width_[0]; }
  int height() const { return height_.empty() ? 0 : height_[0]; }
  /// Level l (row-major, level_width(l) wide; empty below the base).
  const std::vector<T>& level(size_t l) const { return levels_[l]; }
  int level_width(size_t l) const { return width_[l]; }
  int level_height(size_t l) const { return height_[l]; }
  size_t num_levels() const { return levels_.size(); }
  size_t base() const { return base_; }

 private:
  void Allocate(int width, int height, int base) {
    levels_.clear();
    width_.clear();
    height_.clear();
    int w = width, h = height;
    while (true) {
      width_.push_back(w);
      height_.push_back(h);
      if (w == 1 && h == 1) break;
      w = (w + 1) / 2;
      h = (h + 1) / 2;
    }
    requested_base_ = base;
    base_ = std::min(static_cast<size_t>(std::max(base, 0)), width_.size() - 1);
    // Levels below the base stay empty, and so do their windows.
    windows_.clear();
    windows4_.clear();
    for (size_t l = 0; l < width_.size(); ++l) {
      const size_t size = l >= base_ ? static_cast<size_t>(width_[l]) * height_[l] : 0;
      levels_.emplace_back(size);
      windows_.emplace_back(size);
      windows4_.emplace_back(size);
    }
  }

  std::vector<std::vector<T>> levels_;
  std::vector<std::vector<T>> windows_;   // per level from the base: 2×2 window minima
  std::vector<std::vector<T>> windows4_;  // per level from the base: 4×4 window minima
  std::vector<int> width_, height_;
  size_t base_ = 0;
  int requested_base_ = 0;
};

using MinPyramid = BasicMinPyramid<float>;

/// Upper bounds for "is the minimum small everywhere in this region?".
/// For each level L of a min-mipmap (one channel), the maxima of its
/// level-L minima over coarser blocks. QueryMax(L, rect) is at least the
/// largest level-L minimum among the level-L texels that meet the
/// rectangle. So when every sub-rectangle of interest inside it contains a
/// whole level-L texel (any run of 2^(L+1) − 1 pixels per axis does), the
/// minimum over each sub-rectangle is at most QueryMax.
class MinMaxPyramid {
 public:
  /// From level pyramid.base() up; `channel(texel)` reads one float.
  template <typename T, typename Channel>
  void Build(const BasicMinPyramid<T>& pyramid, Channel channel) {
    const size_t n = pyramid.num_levels();
    base_ = pyramid.base();
    maxima_.resize(n);
    width_.resize(n);
    height_.resize(n);
    for (size_t l = 0; l < n; ++l) {
      width_[l] = pyramid.level_width(l);
      height_[l] = pyramid.level_height(l);
    }
    for (size_t L = base_; L < n; ++L) {
      std::vector<std::vector<float>>& here = maxima_[L];
      here.resize(n - L);
      const std::vector<T>& minima = pyramid.level(L);
      here[0].resize(minima.size());
      for (size_t i = 0; i < minima.size(); ++i) here[0][i] = channel(minima[i]);
      for (size_t l = L + 1; l < n; ++l) {
        const std::vector<float>& below = here[l - 1 - L];
        std::vector<float>& up = here[l - L];
        up.resize(static_cast<size_t>(width_[l]) * height_[l]);
        const int bw = width_[l - 1], bh = height_[l - 1];
        for (int v = 0; v < height_[l]; ++v) {
          const int v0 = 2 * v, v1 = std::min(2 * v + 1, bh - 1);
          for (int u = 0; u < width_[l]; ++u) {
            const int u0 = 2 * u, u1 = std::min(2 * u + 1, bw - 1);
            up[v * width_[l] + u] = std::max(std::max(below[v0 * bw + u0], below[v0 * bw + u1]),
                                             std::max(below[v1 * bw + u0], below[v1 * bw + u1]));
          }
        }
      }
    }
  }

  /// At least the largest level-L minimum over the level-L texels that meet
  /// pixels [u0, u1] × [v0, v1] (inclusive; the rectangle must lie inside
  /// the image and L at or above the base level).
  float QueryMax(size_t L, int u0, int v0, int u1, int v1) const {
    const size_t l = SpanLevel(u0, v0, u1, v1, L, maxima_.size());
    const std::vector<float>& here = maxima_[L][l - L];
    const int w = width_[l];
    float m = -std::numeric_limits<float>::infinity();
    for (int b = v0 >> l; b <= v1 >> l; ++b) {
      for (int a = u0 >> l; a <= u1 >> l; ++a) m = std::max(m, here[b * w + a]);
    }
    return m;
  }

  size_t base() const { return base_; }
  size_t num_levels() const { return maxima_.size(); }

 private:
  std::vector<std::vector<std::vector<float>>> maxima_;  // [L][l − L]
  std::vector<int> width_, height_;
  size_t base_ = 0;
};

}  // namespace vigil::kernels
