#pragma once
/// @file
/// Fusion of the sensor volumes into the obstacle map and its obstacle
/// arrival-time field (paper, Section II and Fig. 1, with time added).
///
/// T_A(c), the obstacle arrival time, is the earliest time at which an
/// obstacle can be in cell c. At fusion time t each monitored cell is
///  - kObstacle: some sensor finds it occupied or occluded by an obstacle,
///    and no sensor whose frame is at least as new proves it free. T_A = t.
///  - kFree: proven free at t, by
///      (a) a sensor's free cells: from a frame of age a = t − stamp only
///          those deeper than v_h·a inside that frame's free region (an
///          obstacle may have walked in since), eroded as a box of whole
///          cells;
///      (b) the robot's own volume (cells its sphere model touches);
///      (c) the previous step's field: T_A_prev > t.
///    T_A = max(T_A_prev, t + d(c, N) / v_h), N being every cell not proven
///    free at t plus the grid's sides and top, d the distance between the
///    cells' boxes: an obstacle in N needs that long to reach any part of c.
///    Free space is thus a claim with an expiry: a cell the arm has just
///    left, in its own shadow, stays free only until a person could have
///    walked in from the nearest space nobody sees.
///  - kUnknown: nothing proves it free (unseen, robot-occluded, a blinded
///    or stale sensor's only view). T_A = t: an obstacle may be there now.
///  - kRobot: cells the robot's sphere model touches (b). They get no
///    obstacle sphere: an obstacle within one cell diagonal of the sphere
///    model that no sensor sees is taken for the robot (a model margin, one
///    of the assumptions in the README's safety section).
///  - kOutside: beyond the close range (cells no robot part can reach
///    within close_range_s): not monitored, and in N.
/// The floor is not a source: nothing enters the grid from below its
/// lowest face (the floor clearance of the grid is unmonitored by design).
///
/// Every cell whose T_A lies within the controller's horizon becomes an
/// obstacle sphere carrying T_A − t (fusion/monitor.h); a pair's row at
/// prediction step k is active only when the obstacle can be there by then.
///
/// Frames older than max_age_s at fusion time are dropped (counted in
/// ObstacleMap::stale_sensors): without them their cells are unknown, which
/// is what an old frame proves about a moving world.

#include <cstdint>
#include <limits>
#include <vector>

#include "fusion/reachability.h"
#include "fusion/sensor_volume.h"
#include "kernels/voxel_grid.h"

namespace vigil::fusion {

enum class CellState : std::uint8_t {
  kOutside = 0,   ///< Beyond the close range: not monitored.
  kUnknown = 1,   ///< Nothing proves it free: an obstacle may be there now.
  kFree = 2,      ///< Proven free now; an obstacle can arrive at T_A.
  kObstacle = 3,  ///< Occupied or occluded, and no sensor at least as new frees it.
  kRobot = 4,     ///< The robot's own spheres touch it.
};

/// Which cells become the controller's obstacle spheres.
enum class ObstacleSpheres {
  /// Every monitored cell where an obstacle can be within the horizon:
  /// obstacle, unknown, and free cells whose T_A − t ≤ sphere_horizon_s
  /// (below). The default: nothing unseen is invisible.
  kArrival,
  /// Only cells with obstacle evidence (measured or occluded), each with
  /// T_A − t = 0: the paper's Fig. 1 map. Unknown and robot-shadow space
  /// is then invisible to the controller; `vigil audit` counts it.
  kEvidence,
};

struct FusionOptions {
  double close_range_s = 1.0;  ///< Monitor cells reachable within this time.
  double max_age_s = 0.5;      ///< Older frames are dropped.
  /// v_h: the fastest an obstacle moves [m/s] (ISO 13855's walking speed).
  double obstacle_speed_mps = 1.6;
  /// Grids finer than this compute the walk from unproven space on blocks
  /// of whole cells about this size: T_A is then lower (safer) by up to one
  /// block's walk (0.1 m: 62 ms at 1.6 m/s), for a transform 8× cheaper at
  /// 5 cm.
  double field_cell_m = 0.1;
  /// Cells touching the robot's spheres grown by this much are the robot's.
  double robot_margin_m = 0.0;
  /// The start-up check (off by default): when the field starts (the first
  /// step, or after a reset), cells that some sensor finds hidden by the
  /// robot, and none finds occupied or occluded by an obstacle, are taken
  /// as free, as if an operator had checked the robot's shadow before
  /// starting. Without it, the shadow is unknown until seen, and the robot
  /// cannot move into it (the ahead-of-the-arm shadow of mast cameras).
  /// An obstacle already in the shadow at start-up is then missed until it
  /// moves out of it: the assumption the README's safety section names.
  bool robot_shadow_clear_at_start = false;
  /// Which cells become the controller's obstacle spheres
  /// (ObstacleMap::sphere_flags).
  ObstacleSpheres spheres = ObstacleSpheres::kArrival;
  /// With kArrival, free cells whose obstacle arrival time lies within this
  /// many seconds become obstacle spheres too (the controller's horizon and
  /// T_safety; Pipeline sets it from its controller).
  double sphere_horizon_s = 1.2;
};

/// The field T_A that one step hands to the next: per cell of `grid`,
/// T_A − time_s [s] (≥ 0; 0: an obstacle may be there at time_s).
struct ArrivalField {
  kernels::VoxelGrid grid;
  double time_s = -std::numeric_limits<double>::infinity();
  std::vector<float> arrival_s;
  bool empty() const { return arrival_s.empty(); }
};

/// The fused map over a VoxelGrid.
struct ObstacleMap {
  kernels::VoxelGrid grid;
  double time_s = 0.0;                 ///< Fusion time t.
  std::vector<CellState> states;       ///< Per cell.
  std::vector<std::uint8_t> occupied;  ///< Per obstacle cell: 1 if measured, 0 if only occluded.
  /// Per cell: T_A − t [s], ≥ 0 (0 for obstacle, unknown and outside cells).
  std::vector<float> arrival_s;
  /// Per cell, the controller's obstacle spheres (FusionOptions::spheres):
  /// bit 0 (kSphere) set for a sphere, bit 1 (kSphereNow) for one whose
  /// obstacle may be there now (T_A = t).
  std::vector<std::uint8_t> sphere_flags;
  static constexpr std::uint8_t kSphere = 1, kSphereNow = 2;
  std::vector<int> stale_sensors;    ///< Sensors whose frames were dropped for age.
  std::vector<int> blinded_sensors;  ///< Sensors whose frames were blinded (free nothing).
  std::int64_t Count(CellState state) const;
};

/// Fuses the volumes (one per sensor, all over `reach.grid()`) at time
/// now_s, and updates `field` (the previous step's; empty at the start or
/// after a reset) to this step's. `data` holds the robot's sphere centres.
/// A field on another grid is moved onto this one (cells new to the grid
/// start unknown); a field from the future (time going backwards) is reset.
/// @param close_mask optional: CloseRangeMask(reach, options.close_range_s)
///   when the caller already has it (it is computed otherwise).
void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach,
          const robot::Model& model, const robot::Data& data, double now_s,
          const FusionOptions& options, ArrivalField& field, ObstacleMap& out,
          const std::vector<std::uint8_t>* close_mask = nullptr);

/// The same without history: every cell that this step's frames (and the
/// robot) do not prove free is unknown.
void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach,
          const robot::Model& model, const robot::Data& data, double now_s,
          const FusionOptions& options, ObstacleMap& out,
          const std::vector<std::uint8_t>* close_mask = nullptr);

/// Cells within the close range (ReachabilityGrid::CloseRange), as a mask
/// for ClassifyCells and Fuse.
std::vector<std::uint8_t> CloseRangeMask(const ReachabilityGrid& reach, double close_range_s);

/// Box-to-box distance from every cell to the nearest cell with
/// seeds[c] != 0, or to the grid's sides and top when `open_sides` [m]
/// (0 for seeds and the cells that touch them, faces, edges or corners).
/// Exact: an exact Euclidean distance transform of the seeds dilated by one
/// cell (tests/fusion/fuse_test.cc checks it against brute force).
void BoxDistanceToSeeds(const kernels::VoxelGrid& grid, const std::vector<std::uint8_t>& seeds, bool open_sides,
                        std::vector<float>& distance_m);

}  // namespace vigil::fusion
