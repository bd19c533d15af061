#include "fusion/fuse.h"

#include <algorithm>
#include <array>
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
    for (size_t i = r.begin(); i < r.end(); ++i) mask[i] = InCloseRange(times[i], close_range_s);
  });
  return mask;
}

void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach,
          const robot::Model& model, const robot::Data& data, double now_s,
          const FusionOptions& options, ObstacleMap& out) {
  const kernels::VoxelGrid& grid = reach.grid();
  out.grid = grid;
  out.states.resize(grid.num_cells());
  out.occupied.resize(grid.num_cells());
  // Per cell, what the sensors say as bits; a stale sensor's free bit is
  // masked off. The state is then a table lookup: branch-free per cell.
  enum : std::uint8_t { kObstacleBit = 1, kOccupiedBit = 2, kRobotBit = 4, kFreeBit = 8 };
  std::array<std::uint8_t, 5> bits_of{};
  bits_of[static_cast<int>(CellClass::kUnseen)] = 0;
  bits_of[static_cast<int>(CellClass::kFree)] = kFreeBit;
  bits_of[static_cast<int>(CellClass::kOccupied)] = kObstacleBit | kOccupiedBit;
  bits_of[static_cast<int>(CellClass::kOccludedByObstacle)] = kObstacleBit;
  bits_of[static_cast<int>(CellClass::kOccludedByRobot)] = kRobotBit;
  std::vector<std::array<std::uint8_t, 5>> sensor_bits(volumes.size(), bits_of);
  for (size_t v = 0; v < volumes.size(); ++v) {
    if (!(now_s - volumes[v].stamp_s <= options.max_age_s)) {
      sensor_bits[v][static_cast<int>(CellClass::kFree)] = 0;  // stale: no longer guarantees free
    }
  }
  std::array<CellState, 16> state_of{};
  for (int bits = 0; bits < 16; ++bits) {
    const bool free = bits & kFreeBit, obstacle = bits & kObstacleBit, robot_occluded = bits & kRobotBit;
    state_of[bits] = free ? CellState::kFree
                     : obstacle || (robot_occluded && options.robot_occluded_is_obstacle) ||
                             (!robot_occluded && options.unseen_is_obstacle)
                         ? CellState::kObstacle
                         : CellState::kUnknown;
  }
  const std::vector<float>& times = reach.times();
  std::vector<const CellClass*> cells(volumes.size());
  for (size_t v = 0; v < volumes.size(); ++v) cells[v] = volumes[v].cells.data();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, grid.num_cells(), 4096),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
                      for (std::int64_t c = r.begin(); c < r.end(); ++c) {
                        std::uint8_t bits = 0;
                        for (size_t v = 0; v < volumes.size(); ++v) {
                          bits |= sensor_bits[v][static_cast<int>(cells[v][c])];
                        }
                        const CellState state = InCloseRange(times[c], options.close_range_s)
                                                    ? state_of[bits & 15]
                                                    : CellState::kOutside;
                        out.states[c] = state;
                        out.occupied[c] = state == CellState::kObstacle && (bits & kOccupiedBit);
                      }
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
