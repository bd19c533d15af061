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
  std::vector<std::uint8_t> mask;
  reach.CloseRange(close_range_s, mask);
  return mask;
}

namespace {

enum : std::uint8_t { kObstacleBit = 1, kOccupiedBit = 2, kRobotBit = 4, kFreeBit = 8 };

// bits[c] |= what class in[c] says (free_bit: kFreeBit, or 0 for a stale
// sensor). A function of its own, so that the compiler vectorises this one
// loop instead of interleaving sensors.
[[gnu::noinline]] void OrSensorBits(const std::uint8_t* __restrict in, int n, std::uint8_t free_bit,
                                    std::uint8_t* __restrict bits) {
  for (int c = 0; c < n; ++c) {
    const std::uint8_t x = in[c];
    bits[c] |= (x == static_cast<std::uint8_t>(CellClass::kFree) ? free_bit : 0) |
               (x == static_cast<std::uint8_t>(CellClass::kOccupied) ? kObstacleBit | kOccupiedBit : 0) |
               (x == static_cast<std::uint8_t>(CellClass::kOccludedByObstacle) ? kObstacleBit : 0) |
               (x == static_cast<std::uint8_t>(CellClass::kOccludedByRobot) ? kRobotBit : 0);
  }
}

}  // namespace

void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach,
          const robot::Model& model, const robot::Data& data, double now_s,
          const FusionOptions& options, ObstacleMap& out, const std::vector<std::uint8_t>* close_mask) {
  const kernels::VoxelGrid& grid = reach.grid();
  out.grid = grid;
  out.states.resize(grid.num_cells());
  out.occupied.resize(grid.num_cells());
  // Per cell, what the sensors say as bits (a stale sensor's free bit
  // masked off), then the state from the bits. Both are compares and masks
  // on bytes, in chunks of cells, so the compiler vectorises them.
  std::vector<std::uint8_t> free_bit(volumes.size());
  for (size_t v = 0; v < volumes.size(); ++v) {
    // Stale: still obstacles, but no longer a guarantee of free space.
    free_bit[v] = now_s - volumes[v].stamp_s <= options.max_age_s ? kFreeBit : 0;
  }
  std::vector<std::uint8_t> own_mask;
  if (!close_mask) {
    reach.CloseRange(options.close_range_s, own_mask);
    close_mask = &own_mask;
  }
  // Besides measured or occluded obstacles: which of "robot-occluded" and
  // "seen by no sensor" count as obstacle.
  const std::uint8_t robot_obstacle = options.robot_occluded_is_obstacle ? 1 : 0;
  const std::uint8_t unseen_obstacle = options.unseen_is_obstacle ? 1 : 0;
  constexpr std::int64_t kChunk = 4096;
  const std::int64_t num_cells = grid.num_cells();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, (num_cells + kChunk - 1) / kChunk),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
    alignas(64) std::uint8_t bits[kChunk];
    // Copies: read through the lambda's captures, they keep the state loop
    // below from vectorising.
    const std::uint8_t robot_is_obstacle = robot_obstacle, unseen_is_obstacle = unseen_obstacle;
    for (std::int64_t chunk = r.begin(); chunk < r.end(); ++chunk) {
      const std::int64_t begin = chunk * kChunk;
      const int n = static_cast<int>(std::min(kChunk, num_cells - begin));
      std::fill(bits, bits + n, 0);
      for (size_t v = 0; v < volumes.size(); ++v) {
        OrSensorBits(reinterpret_cast<const std::uint8_t*>(volumes[v].cells.data()) + begin, n, free_bit[v], bits);
      }
      const std::uint8_t* __restrict close = close_mask->data() + begin;
      auto* __restrict state = reinterpret_cast<std::uint8_t*>(out.states.data()) + begin;
      std::uint8_t* __restrict occupied = out.occupied.data() + begin;
      for (int c = 0; c < n; ++c) {
        // Bit arithmetic, no branches: free → kFree; else obstacle evidence,
        // or robot-occluded / unseen as the options say → kObstacle; else
        // kUnknown; outside the close range (close[c] = 0) → kOutside.
        const std::uint8_t b = bits[c];
        const std::uint8_t free = (b >> 3) & 1, robot = (b >> 2) & 1;
        const std::uint8_t obstacle =
            ((b & kObstacleBit) | (robot & robot_is_obstacle) | ((robot ^ 1) & unseen_is_obstacle)) & (free ^ 1);
        const std::uint8_t in = close[c];  // 0 or 1
        state[c] = static_cast<std::uint8_t>(1 + free + 2 * obstacle) & static_cast<std::uint8_t>(-in);
        occupied[c] = (b >> 1) & obstacle & in;  // the occupied bit comes with the obstacle bit
      }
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
