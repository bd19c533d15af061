#include "fusion/reachability.h"

#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace vigil::fusion {

namespace {

// A bound on the distance from joint d's axis (through its frame origin)
// to any point of sphere s, in any configuration: the fixed offsets between
// the joint frames down to the sphere's link, the prismatic travel in
// between, and |centre| + radius (triangle inequality).
double ReachFromJoint(const robot::Model& model, int s, int d) {
  const robot::Sphere& sphere = model.spheres[s];
  double reach = sphere.p_LC.norm() + sphere.radius;
  for (int l = sphere.link; l != model.dofs[d].link; l = model.links[l].parent) {
    const robot::Link& link = model.links[l];
    reach += link.p_PJ.norm();
    if (link.dof >= 0 && model.dofs[link.dof].type == robot::DofType::kPrismatic) {
      reach += std::max(std::abs(model.dofs[link.dof].q_min), std::abs(model.dofs[link.dof].q_max));
    }
  }
  return reach;
}

}  // namespace

std::vector<double> SphereSpeedBounds(const robot::Model& model) {
  std::vector<double> speed(model.num_spheres(), 0.0);
  for (int s = 0; s < model.num_spheres(); ++s) {
    for (const int d : model.links[model.spheres[s].link].support) {
      const robot::Dof& dof = model.dofs[d];
      speed[s] += dof.type == robot::DofType::kPrismatic ? dof.v_max : dof.v_max * ReachFromJoint(model, s, d);
    }
  }
  return speed;
}

ReachabilityGrid::ReachabilityGrid(const robot::Model& model, const kernels::VoxelGrid& grid,
                                   double max_cell_m)
    : model_(model),
      grid_(grid),
      speed_(SphereSpeedBounds(model)) {
  block_ = std::max(1, static_cast<int>(std::floor(max_cell_m / grid.resolution_m + 1e-9)));
  blocks_.origin_W = grid.origin_W;
  blocks_.resolution_m = block_ * grid.resolution_m;
  for (int a = 0; a < 3; ++a) {
    blocks_.dims[a] = (grid.dims[a] + block_ - 1) / block_;
    for (int i = 0; i < grid.dims[a]; ++i) block_of_[a].push_back(i / block_);
  }
  block_times_.assign(blocks_.num_cells(), std::numeric_limits<float>::infinity());
  for (int a = 0; a < 3; ++a) coarse_dims_[a] = (blocks_.dims[a] + kCoarse - 1) / kCoarse;
  inverse_speed_.resize(speed_.size());
  for (size_t s = 0; s < speed_.size(); ++s) {
    inverse_speed_[s] = speed_[s] > 0 ? 1.0 / speed_[s] : std::numeric_limits<double>::infinity();
  }
  // A planar base: x and y prismatic along the world axes, then yaw about
  // world z (robot/model.h). Every sphere stays within ReachFromJoint(yaw)
  // of the yaw axis, and the axis moves at most √(v_x² + v_y²).
  if (robot::HasPlanarBase(model.base) && model.num_dofs() >= 3) {
    base_yaw_dof_ = 2;
    for (int s = 0; s < model.num_spheres(); ++s) base_reach_ = std::max(base_reach_, ReachFromJoint(model, s, 2));
    base_speed_ = std::hypot(model.dofs[0].v_max, model.dofs[1].v_max);
  }
}

namespace {

// max(0, gap) / V, with a sphere that cannot move reaching only what it covers.
inline double Time(double gap, double speed) {
  if (gap <= 0) return 0.0;
  return speed > 0 ? gap / speed : std::numeric_limits<double>::infinity();
}

// The same with 1/V (+inf for V = 0).
inline double TimeInv(double gap, double inverse_speed) { return gap > 0 ? gap * inverse_speed : 0.0; }

// min over q < n (a multiple of 4) of max(0, |p − c_q| − reach_q) · inverse_q,
// 0 where the gap is not positive (also for NaN: conservative).
float MinTime(const Eigen::Vector3f& p, const float* cx, const float* cy, const float* cz, const float* reach,
              const float* inverse, int n) {
#if defined(__SSE2__)
  const __m128 px = _mm_set1_ps(p.x()), py = _mm_set1_ps(p.y()), pz = _mm_set1_ps(p.z());
  __m128 t = _mm_set1_ps(std::numeric_limits<float>::infinity());
  for (int q = 0; q < n; q += 4) {
    const __m128 dx = _mm_sub_ps(px, _mm_loadu_ps(cx + q)), dy = _mm_sub_ps(py, _mm_loadu_ps(cy + q)),
                 dz = _mm_sub_ps(pz, _mm_loadu_ps(cz + q));
    const __m128 d = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz)));
    const __m128 gap = _mm_sub_ps(d, _mm_loadu_ps(reach + q));
    const __m128 time = _mm_and_ps(_mm_cmpgt_ps(gap, _mm_setzero_ps()), _mm_mul_ps(gap, _mm_loadu_ps(inverse + q)));
    t = _mm_min_ps(t, time);
  }
  alignas(16) float lanes[4];
  _mm_store_ps(lanes, t);
  return std::min(std::min(lanes[0], lanes[1]), std::min(lanes[2], lanes[3]));
#else
  float t = std::numeric_limits<float>::infinity();
  for (int q = 0; q < n; ++q) {
    const float dx = p.x() - cx[q], dy = p.y() - cy[q], dz = p.z() - cz[q];
    const float gap = std::sqrt(dx * dx + dy * dy + dz * dz) - reach[q];
    t = std::min(t, gap > 0 ? gap * inverse[q] : 0.0f);
  }
  return t;
#endif
}

// What the float evaluation of the blocks gives away of each gap [m]: far
// more than float rounding of distances within a grid (< 1e-6 m at 10 m).
constexpr double kSlack_m = 1e-5;

}  // namespace

void ReachabilityGrid::Update(const robot::Data& data) {
  // Branch and bound over coarse groups of kCoarse³ blocks. A block centre
  // lies within `spread` of its group's centre C, so for every block of the
  // group sphere s's time is at least its time at |C − c_s| − spread and at
  // most its time at |C − c_s| + spread. The smallest upper bound U bounds
  // each block's time; a sphere whose lower bound exceeds U is never the
  // minimum there and is skipped. The blocks' times are the same minima
  // over all spheres as without the bound.
  const int num_spheres = model_.num_spheres();
  const double hd = blocks_.half_diagonal_m();
  const double spread = (kCoarse - 1) * hd;  // |block centre − C| ≤ (kCoarse − 1)·hd
  const double edge = blocks_.resolution_m;
  const std::int64_t num_coarse = static_cast<std::int64_t>(coarse_dims_[0]) * coarse_dims_[1] * coarse_dims_[2];
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, num_coarse), [&](const tbb::blocked_range<std::int64_t>& r) {
    const int lanes = (num_spheres + 3) / 4 * 4;
    std::vector<float> cx(lanes), cy(lanes), cz(lanes), reach(lanes), inverse(lanes);
    std::vector<double> distance(num_spheres);
    for (std::int64_t g = r.begin(); g < r.end(); ++g) {
      const int gi = static_cast<int>(g % coarse_dims_[0]);
      const int gj = static_cast<int>((g / coarse_dims_[0]) % coarse_dims_[1]);
      const int gk = static_cast<int>(g / (static_cast<std::int64_t>(coarse_dims_[0]) * coarse_dims_[1]));
      const Eigen::Vector3d C =
          blocks_.origin_W + edge * kCoarse * (Eigen::Vector3d(gi, gj, gk) + Eigen::Vector3d::Constant(0.5));
      double upper = std::numeric_limits<double>::infinity();
      for (int s = 0; s < num_spheres; ++s) {
        distance[s] = (C - data.p_WS.col(s)).norm() - model_.spheres[s].radius - hd;
        upper = std::min(upper, TimeInv(distance[s] + spread, inverse_speed_[s]));
      }
      // The candidates, as float arrays relative to C (a loop the compiler
      // vectorises). Float distances are off by well under kSlack_m, which
      // the gap gives away, so the times stay lower bounds.
      int n = 0;
      for (int s = 0; s < num_spheres; ++s) {
        // Kept unless clearly beyond U (rounding must not drop a minimum).
        if (TimeInv(distance[s] - spread, inverse_speed_[s]) > upper + 1e-9) continue;
        const Eigen::Vector3d c = data.p_WS.col(s) - C;
        cx[n] = static_cast<float>(c.x());
        cy[n] = static_cast<float>(c.y());
        cz[n] = static_cast<float>(c.z());
        reach[n] = static_cast<float>(model_.spheres[s].radius + hd + kSlack_m);
        inverse[n] = static_cast<float>(inverse_speed_[s]);
        ++n;
      }
      // Padding to whole lanes: never nearer than +inf.
      for (; n % 4 != 0; ++n) {
        cx[n] = cy[n] = cz[n] = 0.0f;
        reach[n] = -std::numeric_limits<float>::infinity();
        inverse[n] = std::numeric_limits<float>::infinity();
      }
      for (int k = gk * kCoarse; k < std::min((gk + 1) * kCoarse, blocks_.dims[2]); ++k) {
        for (int j = gj * kCoarse; j < std::min((gj + 1) * kCoarse, blocks_.dims[1]); ++j) {
          for (int i = gi * kCoarse; i < std::min((gi + 1) * kCoarse, blocks_.dims[0]); ++i) {
            const Eigen::Vector3f p = (blocks_.Centre(i, j, k) - C).cast<float>();
            block_times_[blocks_.Index(i, j, k)] = MinTime(p, cx.data(), cy.data(), cz.data(), reach.data(),
                                                           inverse.data(), n);
          }
        }
      }
    }
  });
  if (base_yaw_dof_ < 0) return;
  // The base's bound, a second lower bound: no robot point is farther than
  // base_reach_ from the yaw axis, which moves at most base_speed_, so a
  // block at horizontal distance ρ from the axis (less its horizontal half
  // diagonal) is reached no sooner than (ρ − base_reach_) / base_speed_.
  // min_s max(a_s, b_s) ≥ max(min_s a_s, min_s b_s): the larger of the two
  // bounds is a lower bound too. (The arm's lever-arm sum alone reached the
  // whole 6 × 6 m grid within 0.5 s.)
  const Eigen::Vector3d axis = data.p_WL[model_.dofs[base_yaw_dof_].link];
  const double half = 0.5 * std::sqrt(2.0) * blocks_.resolution_m;
  const double inverse_base = base_speed_ > 0 ? 1.0 / base_speed_ : std::numeric_limits<double>::infinity();
  // One column of blocks shares ρ: the bound per (i, j), then every layer.
  const int nx = blocks_.dims[0], ny = blocks_.dims[1];
  std::vector<float> column(static_cast<size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector3d c = blocks_.Centre(i, j, 0);
      const double rho = std::hypot(c.x() - axis.x(), c.y() - axis.y());
      // Float, and 10 µm less, as the sphere bound (a lower bound still).
      column[i + static_cast<size_t>(nx) * j] =
          static_cast<float>(TimeInv(rho - half - base_reach_ - 1e-5, inverse_base));
    }
  }
  tbb::parallel_for(0, blocks_.dims[2], [&](int k) {
    float* __restrict t = &block_times_[blocks_.Index(0, 0, k)];
    const float* __restrict b = column.data();
    for (size_t c = 0; c < column.size(); ++c) t[c] = std::max(t[c], b[c]);
  });
}

void ReachabilityGrid::CloseRange(double close_range_s, std::vector<std::uint8_t>& mask) const {
  mask.resize(grid_.num_cells());
  const int nx = grid_.dims[0];
  tbb::parallel_for(0, grid_.dims[2], [&](int k) {
    // Locals: read through members and captures, which the byte stores
    // below may alias, they would be reloaded at every cell.
    const int row_cells = nx, ny = grid_.dims[1], num_blocks = blocks_.dims[0], block = block_;
    const int* __restrict block_x = block_of_[0].data();
    std::vector<std::uint8_t> in(num_blocks);
    std::uint8_t* __restrict flag = in.data();
    for (int j = 0; j < ny; ++j) {
      std::uint8_t* __restrict out = &mask[grid_.Index(0, j, k)];
      if (j % block != 0) {  // the same blocks as the row below
        std::copy(out - row_cells, out, out);
        continue;
      }
      // The row's blocks first, then each cell copies its block's flag.
      const float* __restrict row = &block_times_[blocks_.Index(0, block_of_[1][j], block_of_[2][k])];
      for (int b = 0; b < num_blocks; ++b) flag[b] = static_cast<double>(row[b]) <= close_range_s;
      for (int i = 0; i < row_cells; ++i) out[i] = flag[block_x[i]];
    }
  });
}

double BallReachTime(const robot::Model& model, const std::vector<double>& speeds, const robot::Data& data,
                     const Eigen::Vector3d& p_W, double radius) {
  double t = std::numeric_limits<double>::infinity();
  for (int s = 0; s < model.num_spheres(); ++s) {
    t = std::min(t, Time((p_W - data.p_WS.col(s)).norm() - model.spheres[s].radius - radius, speeds[s]));
  }
  return t;
}

double ReachabilityGrid::TimeToReach(const robot::Data& data, const Eigen::Vector3d& p_W) const {
  return BallReachTime(model_, speed_, data, p_W, 0.0);
}

}  // namespace vigil::fusion
