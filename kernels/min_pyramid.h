#pragma once
/// @file
/// A min-mipmap of an image: level 0 is the image, each level above holds
/// the minimum of 2×2 blocks of the one below. A rectangle query returns the
/// minimum over at most 4×4 blocks of the lowest level at which the
/// rectangle spans no more than four blocks per axis. Those blocks cover the
/// rectangle, so the result is never larger than the true minimum: for
/// monitoring, a conservative answer (a superset of the pixels can only make
/// space look less free). Header-only: no TBB, Embree or OctoMap.
///
/// The texel is a float (MinPyramid) or several channels taken together
/// (MinTexel<N>, minimum per channel): one query then finds the level and
/// reads the blocks once for all channels.

#include <algorithm>
#include <array>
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
  }

  /// A lower bound on the minimum over pixels [u0, u1] × [v0, v1]
  /// (inclusive, clipped to the image; +inf if empty).
  T Query(int u0, int v0, int u1, int v1) const {
    u0 = std::max(u0, 0);
    v0 = std::max(v0, 0);
    u1 = std::min(u1, width_[0] - 1);
    v1 = std::min(v1, height_[0] - 1);
    if (u0 > u1 || v0 > v1) return InfiniteTexel<T>();
    // The lowest level at which the rectangle spans at most kSpan blocks
    // per axis: with kSpan = 4 the blocks overhang the rectangle by less
    // than its own size on each axis (with 2 they could cover 4× its width).
    constexpr int kSpan = 4;
    size_t l = base_;
    while (l + 1 < levels_.size() && ((u1 >> l) - (u0 >> l) >= kSpan || (v1 >> l) - (v0 >> l) >= kSpan)) ++l;
    const int a0 = u0 >> l, a1 = u1 >> l, b0 = v0 >> l, b1 = v1 >> l;
    const std::vector<T>& here = levels_[l];
    const int w = width_[l];
    T m = InfiniteTexel<T>();
    for (int b = b0; b <= b1; ++b) {
      for (int a = a0; a <= a1; ++a) m = Min(m, here[b * w + a]);
    }
    return m;
  }

  int width() const { return width_.empty() ? 0 : width_[0]; }
  int height() const { return height_.empty() ? 0 : height_[0]; }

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
    // Levels below the base stay empty.
    for (size_t l = 0; l < width_.size(); ++l) {
      levels_.emplace_back(l >= base_ ? static_cast<size_t>(width_[l]) * height_[l] : 0);
    }
  }

  std::vector<std::vector<T>> levels_;
  std::vector<int> width_, height_;
  size_t base_ = 0;
  int requested_base_ = 0;
};

using MinPyramid = BasicMinPyramid<float>;

}  // namespace vigil::kernels
