#pragma once
/// @file
/// A dense, axis-aligned voxel grid over the monitored volume (the robot's
/// close range), in the world frame W. Plain geometry and indexing: no TBB,
/// Embree or OctoMap, so the same code serves a TBB loop, a test, or a GPU
/// kernel later.

#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace vigil::kernels {

/// ⌊x⌋ as an int, x clamped to ±2^30 first (a pixel or bucket coordinate
/// that far out only needs to stay far out). Without SSE4.1, std::floor is
/// a long sequence; this is a truncation and a compare.
inline int FloorToInt(double x) {
  x = x < -1073741824.0 ? -1073741824.0 : x > 1073741824.0 ? 1073741824.0 : x;
  const int i = static_cast<int>(x);
  return i - (x < i);
}

/// Cells of edge resolution_m; cell (i, j, k) spans
/// origin_W + [i, i+1)·r × [j, j+1)·r × [k, k+1)·r. Linear index
/// i + nx·(j + ny·k).
struct VoxelGrid {
  Eigen::Vector3d origin_W = Eigen::Vector3d::Zero();  ///< Min corner [m].
  double resolution_m = 0.1;
  std::array<int, 3> dims = {0, 0, 0};

  /// A grid of `size_m` centred on centre_W, dims rounded up to whole cells.
  static VoxelGrid Centred(const Eigen::Vector3d& centre_W, const Eigen::Vector3d& size_m,
                           double resolution_m) {
    VoxelGrid g;
    g.resolution_m = resolution_m;
    for (int a = 0; a < 3; ++a) g.dims[a] = static_cast<int>(std::ceil(size_m[a] / resolution_m - 1e-9));
    g.origin_W = centre_W - 0.5 * resolution_m * Eigen::Vector3d(g.dims[0], g.dims[1], g.dims[2]);
    return g;
  }

  std::int64_t num_cells() const {
    return static_cast<std::int64_t>(dims[0]) * dims[1] * dims[2];
  }
  std::int64_t Index(int i, int j, int k) const {
    return i + static_cast<std::int64_t>(dims[0]) * (j + static_cast<std::int64_t>(dims[1]) * k);
  }
  std::array<int, 3> Cell(std::int64_t index) const {
    const int i = static_cast<int>(index % dims[0]);
    const std::int64_t rest = index / dims[0];
    return {i, static_cast<int>(rest % dims[1]), static_cast<int>(rest / dims[1])};
  }
  Eigen::Vector3d Centre(int i, int j, int k) const {
    return origin_W + resolution_m * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
  }
  Eigen::Vector3d Centre(std::int64_t index) const {
    const auto c = Cell(index);
    return Centre(c[0], c[1], c[2]);
  }
  /// The cell holding p_W along one axis (may be outside [0, dims)).
  int Coordinate(double p, int axis) const {
    return static_cast<int>(std::floor((p - origin_W[axis]) / resolution_m));
  }
  bool Contains(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < dims[0] && j < dims[1] && k < dims[2];
  }
  /// Half the cell diagonal: every point of a cell is this close to its centre.
  double half_diagonal_m() const { return 0.5 * std::sqrt(3.0) * resolution_m; }
};

}  // namespace vigil::kernels
