#pragma once
/// @file
/// The reachability grid (the paper's reference [15]; eq. (23) prunes
/// obstacle constraints with its times): per cell, a lower bound on the time
/// T_min that any robot part needs to reach the cell from the current
/// configuration when every joint stays within its velocity limit.
///
/// Approximation (conservative). The robot is its sphere model. A point of
/// sphere s moves no faster than
///   V_s = Σ_prismatic j v_max,j + Σ_revolute j v_max,j · R_j,s,
/// over the joints j that move s, where R_j,s bounds the distance from
/// joint j's axis to any point of s in every configuration: by the triangle
/// inequality, the sum of the fixed offsets between successive joint frames
/// from j down to the sphere's link, plus the prismatic travel in between,
/// plus |centre| + radius. So no part of s reaches a point p sooner than
///   (|p − c_s| − r_s) / V_s,
/// and no part of the robot reaches any point of a cell sooner than
///   T_min(cell) = min_s max(0, |centre − c_s| − r_s − half_diagonal) / V_s.
/// V_s does not depend on the configuration, so the bound holds along any
/// motion within the limits (tests/fusion/reachability_test.cc samples
/// such motions). It is loose for far cells: the arm's sum of joint speeds
/// times lever arms is large (the whole 6 × 6 × 2.5 m grid within 0.5 s).
/// A planar base adds a second bound, and each cell takes the larger: no
/// robot point is farther than R from the base's yaw axis (the same
/// triangle inequality from the yaw joint), and the axis moves no faster
/// than √(v_x² + v_y²), so T_min ≥ (ρ − R − horizontal half diagonal) / that
/// speed, ρ the horizontal distance from the axis.
///
/// Grids finer than `max_cell_m` are evaluated on blocks of f×f×f cells
/// (f = ⌊max_cell_m / r⌋), and each cell reads its block's time: a block
/// contains its cells, so its time bounds each of them from below. At 5 cm with 10 cm blocks this costs at most
/// (half-diagonal difference) / V_s ≈ 0.043 m / V_s of tightness (about
/// 12 ms for the base's spheres), for an 8× cheaper update.

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "kernels/voxel_grid.h"
#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::fusion {

class ReachabilityGrid {
 public:
  ReachabilityGrid(const robot::Model& model, const kernels::VoxelGrid& grid,
                   double max_cell_m = 0.1);

  /// Recomputes every cell's T_min [s] from the sphere centres in `data`
  /// (after ForwardKinematics and ComputeSphereCentres). Runs on TBB.
  void Update(const robot::Data& data);

  const kernels::VoxelGrid& grid() const { return grid_; }
  /// Per cell (VoxelGrid linear index) [s]; +inf where nothing can move.
  float time(std::int64_t index) const {
    const std::array<int, 3> c = grid_.Cell(index);
    return time(c[0], c[1], c[2]);
  }
  float time(int i, int j, int k) const {
    return block_times_[blocks_.Index(block_of_[0][i], block_of_[1][j], block_of_[2][k])];
  }

  /// Per cell, whether its time is at most `close_range_s` (1) or not (0),
  /// into `mask` (resized to the grid): one pass over the blocks' times.
  void CloseRange(double close_range_s, std::vector<std::uint8_t>& mask) const;

  /// The same bound for any point (inside the grid or not) [s]
  /// (BallReachTime with radius 0).
  double TimeToReach(const robot::Data& data, const Eigen::Vector3d& p_W) const;

  /// V_s per sphere [m/s].
  const std::vector<double>& sphere_speed_bounds() const { return speed_; }

 private:
  const robot::Model& model_;
  kernels::VoxelGrid grid_;
  std::vector<double> speed_;
  int block_ = 1;                       // f: cells per evaluated block, per axis
  kernels::VoxelGrid blocks_;           // the grid of blocks
  std::vector<float> block_times_;
  std::array<std::vector<int>, 3> block_of_;  // per axis: a cell coordinate's block
  // Update's branch and bound: groups of kCoarse³ blocks share one list of
  // the spheres that can be nearest in time.
  static constexpr int kCoarse = 4;
  std::array<int, 3> coarse_dims_{};
  std::vector<double> inverse_speed_;  // 1 / V_s, +inf where V_s = 0
  // A planar base: the yaw dof, the farthest any robot point gets from its
  // axis [m], and the fastest the axis moves [m/s] (Update's second bound).
  int base_yaw_dof_ = -1;
  double base_reach_ = 0.0;
  double base_speed_ = 0.0;
};

/// V_s for every sphere of the model (see the file comment).
std::vector<double> SphereSpeedBounds(const robot::Model& model);

/// The same bound for a ball of `radius` at p_W, the robot's sphere centres
/// in `data` and their speed bounds `speeds` (SphereSpeedBounds) [s]:
/// min_s max(0, |p − c_s| − r_s − radius) / V_s.
double BallReachTime(const robot::Model& model, const std::vector<double>& speeds, const robot::Data& data,
                     const Eigen::Vector3d& p_W, double radius);

}  // namespace vigil::fusion
