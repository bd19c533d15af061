#include "fusion/fuse.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace vigil::fusion {

std::int64_t ObstacleMap::Count(CellState state) const {
  return std::count(states.begin(), states.end(), state);
}

std::vector<std::uint8_t> CloseRangeMask(const ReachabilityGrid& reach, double close_range_s) {
  const std::vector<float>& times = reach.times();
  std::vector<std::uint8_t> mask(times.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, times.size()), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) mask[i] = times[i] <= close_range_s;
  });
  return mask;
}

void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach,
          const robot::Model& model, const robot::Data& data, double now_s,
          const FusionOptions& options, ObstacleMap& out) {
  const kernels::VoxelGrid& grid = reach.grid();
  out.grid = grid;
  out.states.assign(grid.num_cells(), CellState::kOutside);
  out.occupied.assign(grid.num_cells(), 0);
  std::vector<bool> fresh(volumes.size());
  for (size_t v = 0; v < volumes.size(); ++v) fresh[v] = now_s - volumes[v].stamp_s <= options.max_age_s;

  tbb::parallel_for(std::int64_t{0}, grid.num_cells(), [&](std::int64_t c) {
    if (!(reach.time(c) <= options.close_range_s)) return;
    bool obstacle = false, occupied = false, free = false, robot_occluded = false;
    for (size_t v = 0; v < volumes.size(); ++v) {
      switch (volumes[v].cells[c]) {
        case CellClass::kOccupied:
          obstacle = occupied = true;
          break;
        case CellClass::kOccludedByObstacle:
          obstacle = true;
          break;
        case CellClass::kOccludedByRobot:
          robot_occluded = true;
          break;
        case CellClass::kFree:
          free = free || fresh[v];
          break;
        case CellClass::kUnseen:
          break;
      }
    }
    CellState state = CellState::kUnknown;
    if (free) {
      state = CellState::kFree;
    } else if (obstacle || (robot_occluded && options.robot_occluded_is_obstacle) ||
               (!robot_occluded && options.unseen_is_obstacle)) {
      state = CellState::kObstacle;
    }
    out.states[c] = state;
    out.occupied[c] = state == CellState::kObstacle && occupied;
  });

  // The robot's own spheres: neither free nor obstacle.
  const double h = grid.half_diagonal_m();
  for (int s = 0; s < model.num_spheres(); ++s) {
    const Eigen::Vector3d c = data.p_WS.col(s);
    const double r = model.spheres[s].radius;
    for (int k = std::max(0, grid.Coordinate(c.z() - r, 2)); k <= std::min(grid.dims[2] - 1, grid.Coordinate(c.z() + r, 2)); ++k) {
      for (int j = std::max(0, grid.Coordinate(c.y() - r, 1)); j <= std::min(grid.dims[1] - 1, grid.Coordinate(c.y() + r, 1)); ++j) {
        for (int i = std::max(0, grid.Coordinate(c.x() - r, 0)); i <= std::min(grid.dims[0] - 1, grid.Coordinate(c.x() + r, 0)); ++i) {
          if ((grid.Centre(i, j, k) - c).norm() > r + h) continue;
          const std::int64_t index = grid.Index(i, j, k);
          if (out.states[index] != CellState::kOutside && out.states[index] != CellState::kObstacle) {
            out.states[index] = CellState::kRobot;
          }
        }
      }
    }
  }
}

}  // namespace vigil::fusion
