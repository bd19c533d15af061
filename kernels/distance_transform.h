#pragma once
/// @file
/// The exact squared Euclidean distance transform of one line of samples
/// (Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled
/// Functions", 2012): out[i] = min_j (f[j] + (i − j)²), in O(n) with the
/// lower envelope of the parabolas rooted at each j. Applied along x, then
/// y, then z of a grid whose f is 0 on seed cells and +inf elsewhere, it
/// gives every cell's squared distance (in cells, centre to centre) to the
/// nearest seed. Header-only, no threads: fusion/arrival.cc runs it over the
/// grid's lines on TBB, and tests/kernels compare it against brute force.

#include <limits>
#include <vector>

namespace vigil::kernels {

/// Per-line scratch for DistanceTransform1d (one per thread).
struct DistanceLineScratch {
  std::vector<int> v;      // roots of the parabolas in the lower envelope
  std::vector<float> z;    // boundaries between them
  std::vector<float> f;    // the line's input, copied (in and out may alias)
  void Reserve(int n) {
    v.resize(n);
    z.resize(n + 1);
    f.resize(n);
  }
};

/// out[i·stride] = min_j (in[j·stride] + (i − j)²) over a line of n samples
/// (+inf inputs are never roots; an all-+inf line stays +inf). `in` and
/// `out` may be the same line.
inline void DistanceTransform1d(const float* in, float* out, int n, std::ptrdiff_t stride,
                                DistanceLineScratch& s) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  if (static_cast<int>(s.f.size()) < n) s.Reserve(n);
  float* f = s.f.data();
  int* v = s.v.data();
  float* z = s.z.data();
  for (int i = 0; i < n; ++i) f[i] = in[i * stride];
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!(f[q] < kInf)) continue;
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -kInf;
      z[1] = kInf;
      continue;
    }
    // Where the parabola rooted at q overtakes the envelope's last one;
    // z[0] = −inf stops the loop at the first.
    const auto cross = [&](int p) {
      return ((f[q] + static_cast<float>(q) * q) - (f[p] + static_cast<float>(p) * p)) / (2.0f * (q - p));
    };
    float x = cross(v[k]);
    while (x <= z[k]) x = cross(v[--k]);
    ++k;
    v[k] = q;
    z[k] = x;
    z[k + 1] = kInf;
  }
  if (k < 0) {
    for (int i = 0; i < n; ++i) out[i * stride] = kInf;
    return;
  }
  int j = 0;
  for (int i = 0; i < n; ++i) {
    while (z[j + 1] < static_cast<float>(i)) ++j;
    const float d = static_cast<float>(i - v[j]);
    out[i * stride] = f[v[j]] + d * d;
  }
}

}  // namespace vigil::kernels
