#pragma once
/// @file
/// The exact squared Euclidean distance transform of one line of samples
/// (Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled
/// Functions", 2012): out[i] = min_j (f[j] + (i − j)²), in O(n) with the
/// lower envelope of the parabolas rooted at each j. Applied along x, then
/// y, then z of a grid whose f is 0 on seed cells and +inf elsewhere, it
/// gives every cell's squared distance (in cells, centre to centre) to the
/// nearest seed. Header-only, no threads: fusion/fuse.cc runs it over the
/// grid's lines on TBB; tests/kernels compare it against brute force.
///
/// Two cheaper forms of the same minimum for that use: a line whose inputs
/// are all 0 or +inf (the first axis) takes two scans (SeedDistance1d);
/// and kDistanceLanes neighbouring lines at once (DistanceTransformLanes)
/// take the minimum over ever wider windows where the distances are short,
/// across the lanes in loops the compiler vectorises.

#include <algorithm>
#include <cmath>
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
/// `out` may be the same line. Exact for inputs that are whole numbers with
/// every sum below 2²⁴ (squared distances in cells, lines up to about 4 000
/// cells: the fusion's case); for other inputs the envelope's crossing
/// points round, and a result can exceed the minimum by a rounding.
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

/// The same minimum for a line whose inputs are 0 (a seed) or +inf: the
/// squared distance to the nearest seed (+inf: none), in place, from a scan
/// each way.
inline void SeedDistance1d(float* line, int n) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  int last = -1;
  for (int i = 0; i < n; ++i) {
    if (line[i] == 0.0f) last = i;
    const float d = static_cast<float>(i - last);
    line[i] = last >= 0 ? d * d : kInf;
  }
  int next = -1;
  for (int i = n - 1; i >= 0; --i) {
    if (line[i] == 0.0f) next = i;
    if (next < 0) continue;
    const float d = static_cast<float>(next - i);
    line[i] = std::min(line[i], d * d);
  }
}

/// The lanes of DistanceTransformLanes.
inline constexpr int kDistanceLanes = 16;

/// out[i·L + l] = min_j (in[j·L + l] + (i − j)²) for the L = kDistanceLanes
/// lanes l of n samples each (+inf inputs are never roots), by windows: for
/// each i the window |i − j| < r grows until r² reaches the largest of the
/// lanes' minima so far (no j farther away can lower any of them), across
/// the lanes in loops the compiler vectorises. Its cost grows with the
/// distances; DistanceTransformLanes picks it where they are short. Inputs
/// must be ≥ 0 or +inf (not NaN): the window stops once r² reaches every
/// lane's minimum, which a negative input could still undercut. `out` must
/// not be `in`.
inline void DistanceWindowLanes(const float* __restrict in, float* __restrict out, int n) {
  constexpr int L = kDistanceLanes;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Lanes without a finite input stay +inf and do not hold the window open.
  float empty[L];
  for (int l = 0; l < L; ++l) empty[l] = 1.0f;
  for (int i = 0; i < n; ++i) {
    for (int l = 0; l < L; ++l) empty[l] = in[i * L + l] < kInf ? 0.0f : empty[l];
  }
  for (int i = 0; i < n; ++i) {
    float best[L];
    for (int l = 0; l < L; ++l) best[l] = in[i * L + l];
    for (int r = 1; r < n; ++r) {
      float worst = 0.0f;
      for (int l = 0; l < L; ++l) worst = empty[l] == 0.0f && best[l] > worst ? best[l] : worst;
      const float d = static_cast<float>(r) * static_cast<float>(r);
      if (d >= worst) break;
      if (i - r >= 0) {
        const float* __restrict f = in + (i - r) * L;
        for (int l = 0; l < L; ++l) {
          const float c = f[l] + d;
          best[l] = c < best[l] ? c : best[l];
        }
      }
      if (i + r < n) {
        const float* __restrict f = in + (i + r) * L;
        for (int l = 0; l < L; ++l) {
          const float c = f[l] + d;
          best[l] = c < best[l] ? c : best[l];
        }
      }
    }
    for (int l = 0; l < L; ++l) out[i * L + l] = best[l];
  }
}

/// The same minimum for the L lanes (in[j·L + l]), by windows where they
/// are cheap, else lane by lane by the envelope. The window at i never
/// grows past √(max_l in[i·L + l]) (each lane's minimum starts below it),
/// so that sum bounds its steps; beyond kWindowSteps a sample (far from
/// every root, or a lane without one here) the envelope, whose cost does
/// not grow with the distances, is cheaper. Inputs as for
/// DistanceWindowLanes; `out` must not be `in`.
inline void DistanceTransformLanes(const float* __restrict in, float* __restrict out, int n,
                                   DistanceLineScratch& scratch) {
  constexpr int L = kDistanceLanes;
  constexpr float kWindowSteps = 8.0f;
  float steps = 0.0f;
  for (int i = 0; i < n; ++i) {
    float top = 0.0f;
    for (int l = 0; l < L; ++l) top = in[i * L + l] > top ? in[i * L + l] : top;
    steps += std::sqrt(top);  // +inf for a lane without a finite input here
  }
  if (steps <= kWindowSteps * static_cast<float>(n)) {
    DistanceWindowLanes(in, out, n);
  } else {
    for (int l = 0; l < L; ++l) DistanceTransform1d(in + l, out + l, n, L, scratch);
  }
}

}  // namespace vigil::kernels
