#include "fusion/reachability.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

namespace vigil::fusion {

std::vector<double> SphereSpeedBounds(const robot::Model& model) {
  std::vector<double> speed(model.num_spheres(), 0.0);
  for (int s = 0; s < model.num_spheres(); ++s) {
    const robot::Sphere& sphere = model.spheres[s];
    for (const int d : model.links[sphere.link].support) {
      const robot::Dof& dof = model.dofs[d];
      if (dof.type == robot::DofType::kPrismatic) {
        speed[s] += dof.v_max;
        continue;
      }
      // Distance bound from joint d's axis (through its frame origin) to any
      // point of the sphere, in any configuration.
      double reach = sphere.p_LC.norm() + sphere.radius;
      for (int l = sphere.link; l != dof.link; l = model.links[l].parent) {
        const robot::Link& link = model.links[l];
        reach += link.p_PJ.norm();
        if (link.dof >= 0 && model.dofs[link.dof].type == robot::DofType::kPrismatic) {
          reach += std::max(std::abs(model.dofs[link.dof].q_min), std::abs(model.dofs[link.dof].q_max));
        }
      }
      speed[s] += dof.v_max * reach;
    }
  }
  return speed;
}

ReachabilityGrid::ReachabilityGrid(const robot::Model& model, const kernels::VoxelGrid& grid,
                                   double max_cell_m)
    : model_(model),
      grid_(grid),
      speed_(SphereSpeedBounds(model)),
      times_(grid.num_cells(), std::numeric_limits<float>::infinity()) {
  block_ = std::max(1, static_cast<int>(std::floor(max_cell_m / grid.resolution_m + 1e-9)));
  blocks_.origin_W = grid.origin_W;
  blocks_.resolution_m = block_ * grid.resolution_m;
  for (int a = 0; a < 3; ++a) blocks_.dims[a] = (grid.dims[a] + block_ - 1) / block_;
  block_times_.assign(blocks_.num_cells(), std::numeric_limits<float>::infinity());
  std::vector<int> group(model.num_links(), -1);
  for (int s = 0; s < model.num_spheres(); ++s) {
    const int link = model.spheres[s].link;
    if (group[link] < 0) {
      group[link] = static_cast<int>(link_spheres_.size());
      link_spheres_.emplace_back();
      link_speed_.push_back(0.0);
    }
    link_spheres_[group[link]].push_back(s);
    link_speed_[group[link]] = std::max(link_speed_[group[link]], speed_[s]);
  }
}

namespace {

// max(0, gap) / V, with a sphere that cannot move reaching only what it covers.
inline double Time(double gap, double speed) {
  if (gap <= 0) return 0.0;
  return speed > 0 ? gap / speed : std::numeric_limits<double>::infinity();
}

}  // namespace

void ReachabilityGrid::Update(const robot::Data& data) {
  // Each link's spheres inside one bounding sphere (centre, radius).
  const int groups = static_cast<int>(link_spheres_.size());
  std::vector<Eigen::Vector3d> centre(groups, Eigen::Vector3d::Zero());
  std::vector<double> radius(groups, 0.0);
  for (int g = 0; g < groups; ++g) {
    for (const int s : link_spheres_[g]) centre[g] += data.p_WS.col(s);
    centre[g] /= static_cast<double>(link_spheres_[g].size());
    for (const int s : link_spheres_[g]) {
      radius[g] = std::max(radius[g], (data.p_WS.col(s) - centre[g]).norm() + model_.spheres[s].radius);
    }
  }
  const double block_hd = blocks_.half_diagonal_m();
  tbb::parallel_for(0, blocks_.dims[2], [&](int k) {
    std::vector<std::pair<double, int>> bound(groups);
    for (int j = 0; j < blocks_.dims[1]; ++j) {
      for (int i = 0; i < blocks_.dims[0]; ++i) {
        const Eigen::Vector3d c = blocks_.Centre(i, j, k);
        // No sphere of a link is nearer than the link's bounding sphere, nor
        // faster than its fastest: visit links by that lower bound and stop
        // once it cannot beat the best time found.
        for (int g = 0; g < groups; ++g) {
          bound[g] = {Time((c - centre[g]).norm() - radius[g] - block_hd, link_speed_[g]), g};
        }
        std::sort(bound.begin(), bound.end());
        double t = std::numeric_limits<double>::infinity();
        for (const auto& [lower, g] : bound) {
          if (lower >= t) break;
          for (const int s : link_spheres_[g]) {
            const double gap = (c - data.p_WS.col(s)).norm() - model_.spheres[s].radius - block_hd;
            t = std::min(t, Time(gap, speed_[s]));
          }
        }
        block_times_[blocks_.Index(i, j, k)] = static_cast<float>(t);
      }
    }
  });
  // Every cell takes its block's time (a lower bound, as the block holds it).
  tbb::parallel_for(0, grid_.dims[2], [&](int k) {
    for (int j = 0; j < grid_.dims[1]; ++j) {
      for (int i = 0; i < grid_.dims[0]; ++i) {
        times_[grid_.Index(i, j, k)] = block_times_[blocks_.Index(i / block_, j / block_, k / block_)];
      }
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
