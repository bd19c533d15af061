#pragma once
/// @file
/// Per-sensor classification of the monitored cells (paper, Section II):
/// what one sensor's self-filtered frame says about each cell of the grid.
///
/// Projective and conservative. For a camera the bounding rectangle of the
/// cell's projected corners gives a pixel rectangle (the cell is convex, so
/// its projection is their hull) and the corners' depths its depth
/// interval; for a laser the cell's bounding sphere (radius h, half the
/// cell diagonal) gives a bearing interval and a range interval. (The
/// camera once used the cube of edge 2h around the bounding sphere: its
/// rectangle, √3 wider, took returns 20 cm beside a cell for its own and
/// walled the platform in beside tall boxes.) Over the rectangle
/// (with MinPyramid, a superset of its pixels) three minima decide, with the
/// interval widened by the sensor's noise (ClassifyOptions):
///  - the nearest obstacle return: within the interval → kOccupied; nearer
///    → kOccludedByObstacle;
///  - the nearest robot surface: nearer than the far end → kOccludedByRobot;
///  - the nearest "free limit" (the return or the robot surface; a ray
///    without a return proves nothing, unless its scanner is configured
///    free_to_max_range; a blocked ray, nearer than min_range, proves
///    nothing and is an obstacle at the lens): beyond the far end, with the
///    whole cell inside the field of view and range (for a planar scanner,
///    inside its beam's vertical footprint: never at 5 or 10 cm without
///    divergence) → kFree.
/// Anything else is kUnseen. Obstacle evidence wins over robot occlusion.
/// A camera's footprint holds every ray less than one pixel from the cell's
/// projection, so an obstacle whose image is a pixel across and reaches
/// into the cell's meets one of them.
/// Assumption: an obstacle spans at least two rays across in a sensor that
/// frees space around it (2·z/fx: 1.9 cm at 5 m for a Kinect). So a lone
/// ray without a return between two returns in its row (a random dropout)
/// takes the nearer of their free limits; every other no-return ray keeps
/// its cells from being free.
/// The margin is the noise at the worse end of the interval (σ is not
/// monotonic for every sensor), so a cell's margin never exceeds its
/// block's.
/// A superset of pixels only ever adds obstacle evidence and removes free
/// space. A laser covers the cells its scan plane passes through (one cell
/// thick): their obstacles and occlusion; it frees only cells its beam
/// covers in height. A frame whose rays are mostly blocked or silent is
/// blinded and frees nothing.
///
/// The cost is O(cells), independent of the number of rays. Blocks of
/// cells are decided first where one answer holds for every cell (wholly
/// free, out of view, occluded, or clear: see sensor_volume.cc); the result
/// is the per-cell one (ClassifyOptions::blocks = false), only faster.

#include <cstdint>
#include <limits>
#include <vector>

#include "kernels/min_pyramid.h"
#include "kernels/voxel_grid.h"
#include "perception/frame.h"
#include "perception/self_filter.h"
#include "perception/sensor.h"

namespace vigil::fusion {

enum class CellClass : std::uint8_t {
  kUnseen = 0,
  kFree = 1,
  kOccupied = 2,
  kOccludedByObstacle = 3,
  kOccludedByRobot = 4,
};

/// One sensor's view of the grid.
struct SensorVolume {
  int sensor = -1;
  double stamp_s = 0.0;
  std::vector<CellClass> cells;  ///< Per VoxelGrid linear index.
  /// Rays blocked (inside min_range) or without a return, over all rays
  /// (no-returns of a free_to_max_range scanner do not count).
  double silent_fraction = 0.0;
  /// silent_fraction > ClassifyOptions::blinded_fraction: the frame frees
  /// no cell (a covered camera, a dazzled scanner).
  bool blinded = false;
};

struct ClassifyOptions {
  /// Returns within this many noise σ (the sensor's NoiseModel at the cell's
  /// far end) beyond a cell still count as in it, and never prove it free.
  double noise_sigmas = 3.0;
  /// The grid's floor (world z) [m]: obstacle returns below it on
  /// downward rays are floor, which frees the space in front of it but
  /// occupies and occludes nothing inside the grid. −inf: none.
  double floor_z_m = -std::numeric_limits<double>::infinity();
  /// The floor plane (world z) [m]: returns within their noise margin of it
  /// (floor_sigmas · σ(value), projected on the vertical) are floor too.
  /// −inf: none. Monitor takes it from the rig.
  double floor_plane_z_m = -std::numeric_limits<double>::infinity();
  /// The floor test is per return, with no minimum over a footprint to
  /// absorb outliers: at 3 σ one return in 740 of a flat floor would be an
  /// obstacle (hundreds per frame set). 5 σ: one in 3.5 million. Objects
  /// lower than that (7.5 cm at 5 m for a Kinect) are floor; the grid's
  /// floor clearance normally lies above it anyway.
  double floor_sigmas = 5.0;
  /// A frame with more than this fraction of blocked or no-return rays is
  /// blinded and frees nothing.
  double blinded_fraction = 0.5;
  /// Settle blocks of cells first where one query decides them all (the
  /// default). false: query every cell alone — the reference the block
  /// shortcuts reproduce exactly (tests compare the two).
  bool blocks = true;
};

/// Reusable per-thread scratch for ClassifyCells.
struct ClassifyScratch {
  std::vector<float> obstacle, limit, robot;
  /// Cameras: the min-mipmap of the three channels per pixel (obstacle,
  /// robot, limit, and an unused fourth: 16-byte texels), from level 1 up.
  /// Lasers use the arrays above.
  kernels::BasicMinPyramid<kernels::MinTexel<4>> camera_min;
  /// Lasers: the obstacle and limit channels as one-row min-mipmaps.
  kernels::MinPyramid laser_obstacle, laser_limit;
  /// Upper bounds on the obstacle and limit channels' block minima
  /// (cameras: of camera_min; lasers: of laser_obstacle and laser_limit),
  /// to tell a block whose every cell is occluded, or whose every cell is
  /// unseen (no split needed).
  kernels::MinMaxPyramid obstacle_max, limit_max;
};

/// Classifies every cell of `grid` from one frame of `sensor` and its
/// self-filter labels.
/// @param cell_mask optional: only cells with a non-zero entry are
///   classified (the close range); the rest stay kUnseen.
void ClassifyCells(const perception::Sensor& sensor, const perception::DepthFrame& frame,
                   const perception::LabelledFrame& labelled, const kernels::VoxelGrid& grid,
                   const std::vector<std::uint8_t>* cell_mask, const ClassifyOptions& options,
                   ClassifyScratch& scratch, SensorVolume& out);

}  // namespace vigil::fusion
