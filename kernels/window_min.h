#pragma once
/// @file
/// The minimum over a square window around every pixel of an image (a
/// Chebyshev min filter, grey-scale erosion), in place, in about
/// 2·log2(2M + 1) vectorised passes instead of (2M + 1)² reads per pixel.
/// The self-filter's edge test uses it for the nearest robot surface within
/// M pixels. Header-only: no TBB, Embree or OctoMap.

#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

namespace vigil::kernels {

/// In place, over a width × height image (row-major): each entry becomes
/// the minimum over the (2M + 1)² window around it, clipped to the image
/// (M ≤ 0: unchanged). Per axis the window's minimum comes from minima of
/// doubling widths, m_2w(x) = min(m_w(x), m_w(x + w)); the largest such
/// width w ≤ 2M + 1 (so w ≥ M + 1) closes it: the window [x − M, x + M] is
/// [x − M, x − M + w) ∪ [x + M + 1 − w, x + M + 1). Rows are padded with
/// +inf, and columns processed as whole rows: loops the compiler
/// vectorises.
inline void WindowMin(float* image, int width, int height, int M) {
  if (M <= 0 || width <= 0 || height <= 0) return;
  M = std::min(M, std::max(width, height));  // a wider window adds nothing (and keeps 2M + 1 an int)
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const int window = 2 * M + 1;
  int top = 1;
  while (2 * top <= window) top *= 2;  // the largest power of two ≤ 2M + 1 (≥ M + 1)
  // Along rows: a padded copy, [M infs | row | M + top infs].
  std::vector<float> padded(static_cast<size_t>(width) + 2 * M + top);
  for (int y = 0; y < height; ++y) {
    float* row = image + static_cast<size_t>(y) * width;
    std::fill(padded.begin(), padded.end(), kInf);
    std::copy(row, row + width, padded.begin() + M);
    const int n = static_cast<int>(padded.size());
    for (int step = 1; step < top; step *= 2) {
      float* __restrict a = padded.data();
      for (int x = 0; x + step < n; ++x) a[x] = std::min(a[x], a[x + step]);
    }
    // padded[x] is now the minimum over padded[x, x + top); the window of
    // row entry u is padded[u, u + window).
    const float* __restrict a = padded.data();
    for (int u = 0; u < width; ++u) row[u] = std::min(a[u], a[u + window - top]);
  }
  // Along columns, on whole rows: the same with rows of +inf around.
  const size_t w = static_cast<size_t>(width);
  const int rows = height + 2 * M + top;
  std::vector<float> column(static_cast<size_t>(rows) * w, kInf);
  std::copy(image, image + w * height, column.begin() + static_cast<size_t>(M) * w);
  for (int step = 1; step < top; step *= 2) {
    for (int y = 0; y + step < rows; ++y) {
      float* __restrict a = column.data() + y * w;
      const float* __restrict b = column.data() + (y + step) * w;
      for (size_t u = 0; u < w; ++u) a[u] = std::min(a[u], b[u]);
    }
  }
  for (int y = 0; y < height; ++y) {
    const float* __restrict a = column.data() + y * w;
    const float* __restrict b = column.data() + (y + window - top) * w;
    float* __restrict out = image + y * w;
    for (size_t u = 0; u < w; ++u) out[u] = std::min(a[u], b[u]);
  }
}

}  // namespace vigil::kernels
