#pragma once
/// @file
/// A min-mipmap of an image: level 0 is the image, each level above holds
/// the minimum of 2×2 blocks of the one below. A rectangle query returns the
/// minimum over at most 4×4 blocks of the lowest level at which the
/// rectangle spans no more than four blocks per axis. Those blocks cover the
/// rectangle, so the result is never larger than the true minimum: for
/// monitoring, a conservative answer (a superset of the pixels can only make
/// space look less free). Header-only: no TBB, Embree or OctoMap.

#include <algorithm>
#include <limits>
#include <vector>

namespace vigil::kernels {

class MinPyramid {
 public:
  /// Builds from a row-major width × height image; reuses storage.
  void Build(const float* image, int width, int height) {
    if (levels_.empty() || width != width_[0] || height != height_[0]) Allocate(width, height);
    std::copy(image, image + static_cast<size_t>(width) * height, levels_[0].begin());
    for (size_t l = 1; l < levels_.size(); ++l) {
      const std::vector<float>& below = levels_[l - 1];
      std::vector<float>& here = levels_[l];
      const int bw = width_[l - 1], bh = height_[l - 1];
      for (int v = 0; v < height_[l]; ++v) {
        const int v0 = 2 * v, v1 = std::min(2 * v + 1, bh - 1);
        for (int u = 0; u < width_[l]; ++u) {
          const int u0 = 2 * u, u1 = std::min(2 * u + 1, bw - 1);
          here[v * width_[l] + u] = std::min(std::min(below[v0 * bw + u0], below[v0 * bw + u1]),
                                             std::min(below[v1 * bw + u0], below[v1 * bw + u1]));
        }
      }
    }
  }

  /// A lower bound on the minimum over pixels [u0, u1] × [v0, v1]
  /// (inclusive, clipped to the image; +inf if empty).
  float Query(int u0, int v0, int u1, int v1) const {
    u0 = std::max(u0, 0);
    v0 = std::max(v0, 0);
    u1 = std::min(u1, width_[0] - 1);
    v1 = std::min(v1, height_[0] - 1);
    if (u0 > u1 || v0 > v1) return std::numeric_limits<float>::infinity();
    // The lowest level at which the rectangle spans at most kSpan blocks
    // per axis: with kSpan = 4 the blocks overhang the rectangle by less
    // than its own size on each axis (with 2 they could cover 4× its width).
    constexpr int kSpan = 4;
    size_t l = 0;
    while (l + 1 < levels_.size() && ((u1 >> l) - (u0 >> l) >= kSpan || (v1 >> l) - (v0 >> l) >= kSpan)) ++l;
    const int a0 = u0 >> l, a1 = u1 >> l, b0 = v0 >> l, b1 = v1 >> l;
    const std::vector<float>& here = levels_[l];
    const int w = width_[l];
    float m = std::numeric_limits<float>::infinity();
    for (int b = b0; b <= b1; ++b) {
      for (int a = a0; a <= a1; ++a) m = std::min(m, here[b * w + a]);
    }
    return m;
  }

  int width() const { return width_.empty() ? 0 : width_[0]; }
  int height() const { return height_.empty() ? 0 : height_[0]; }

 private:
  void Allocate(int width, int height) {
    levels_.clear();
    width_.clear();
    height_.clear();
    int w = width, h = height;
    while (true) {
      width_.push_back(w);
      height_.push_back(h);
      levels_.emplace_back(static_cast<size_t>(w) * h);
      if (w == 1 && h == 1) break;
      w = (w + 1) / 2;
      h = (h + 1) / 2;
    }
  }

  std::vector<std::vector<float>> levels_;
  std::vector<int> width_, height_;
};

}  // namespace vigil::kernels
