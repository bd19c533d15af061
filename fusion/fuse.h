#pragma once
/// @file
/// Fusion of the sensor volumes into the obstacle map (paper, Section II and
/// Fig. 1): a cell is obstacle when some sensor finds it occupied or occluded
/// by an obstacle and no sensor with fresh data guarantees it free.
///  - Robot-occluded space is never free, so it cannot clear another
///    sensor's occlusion; on its own it creates no obstacle unless
///    `robot_occluded_is_obstacle`.
///  - Unseen space (no sensor observes it) is kUnknown by default, not free
///    and not obstacle; `unseen_is_obstacle` makes it obstacle.
///  - A sensor whose data is older than `max_age_s` at fusion time still
///    contributes obstacles but no longer guarantees free space.
///  - Only the close range is monitored: cells that some robot part can
///    reach within `close_range_s` (reachability grid); the rest are
///    kOutside.
///  - Cells the robot's sphere model overlaps are kRobot.

#include <cstdint>
#include <vector>

#include "fusion/reachability.h"
#include "fusion/sensor_volume.h"
#include "kernels/voxel_grid.h"

namespace vigil::fusion {

enum class CellState : std::uint8_t {
  kOutside = 0,   ///< Beyond the close range: not monitored.
  kUnknown = 1,   ///< No sensor observes it (or only robot-occluded).
  kFree = 2,      ///< A fresh sensor guarantees it free.
  kObstacle = 3,  ///< Occupied or occluded, and no fresh sensor clears it.
  kRobot = 4,     ///< The robot's own spheres.
};

struct FusionOptions {
  double close_range_s = 1.0;  ///< Monitor cells reachable within this time.
  double max_age_s = 0.5;      ///< Older data stops guaranteeing free space.
  bool robot_occluded_is_obstacle = false;
  bool unseen_is_obstacle = false;
};

/// The fused map over a VoxelGrid.
struct ObstacleMap {
  kernels::VoxelGrid grid;
  std::vector<CellState> states;       ///< Per cell.
  std::vector<std::uint8_t> occupied;  ///< Per obstacle cell: 1 if measured, 0 if only occluded.
  std::int64_t Count(CellState state) const;
};

/// Fuses the volumes (one per sensor, all over `reach.grid()`) at time
/// now_s. `data` holds the robot's sphere centres.
/// @param close_mask optional: CloseRangeMask(reach, options.close_range_s)
///   when the caller already has it (it is computed otherwise).
void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach,
          const robot::Model& model, const robot::Data& data, double now_s,
          const FusionOptions& options, ObstacleMap& out,
          const std::vector<std::uint8_t>* close_mask = nullptr);

/// Cells within the close range (ReachabilityGrid::CloseRange), as a mask
/// for ClassifyCells and Fuse.
std::vector<std::uint8_t> CloseRangeMask(const ReachabilityGrid& reach, double close_range_s);

}  // namespace vigil::fusion
