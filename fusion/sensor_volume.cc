#include "fusion/sensor_volume.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "perception/ray_tiles.h"
#include "robot/errors.h"

namespace vigil::fusion {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// The camera texel's channels.
constexpr int kObstacle = 0, kRobot = 1, kLimit = 2;

// One ray's channels from its label, value and robot value (NaN: no
// robot): the obstacle return unless it is floor, the robot surface, and
// how far the ray proves space free. `no_return_limit` is how far a ray
// without a return proves space free: 0 (it proves nothing), or max_range
// for a scanner configured free_to_max_range. A blocked ray (a reading
// inside min_range) is an obstacle at the lens: it occludes its whole ray
// and frees nothing. `free_scale` is 0 for a blinded sensor (no free
// space at all), else 1. Selects only, so that loops over rays vectorise.
inline void RayChannels(perception::PixelLabel label, float value, float robot_value, bool floor,
                        float no_return_limit, float free_scale, float& obstacle, float& robot, float& limit) {
  using perception::PixelLabel;
  const float r = std::abs(robot_value) < kInf ? robot_value : kInf;
  const bool blocked = label == PixelLabel::kBlocked;
  obstacle = (label == PixelLabel::kObstacle) & !floor ? value : (blocked ? 0.0f : kInf);
  robot = r;
  limit = free_scale * std::min(label == PixelLabel::kNoReturn ? no_return_limit : (blocked ? 0.0f : value), r);
}

// A ray without a return between two rays with returns, in a row of an
// image or a scan, takes the nearer of their free limits: an obstacle
// spanning at least two rays across (ClassifyOptions) would have returned
// on one of them. Any other ray without a return keeps 0: it proves
// nothing. Leaves a free_to_max_range scanner's rays as they are.
inline void FillIsolatedDropouts(const perception::PixelLabel* __restrict label, int n,
                                 const float* __restrict limit, float* __restrict out) {
  // From the unfilled limits: a ray without a return has limit 0, so a
  // neighbour that is itself filled would give the same minimum (0), and
  // adding the fill to it is the select (limits are finite: a loop the
  // compiler vectorises).
  if (n <= 0) return;
  out[0] = limit[0];
  const int last = n - 1;
  for (int u = 1; u < last; ++u) {
    const float a = limit[u - 1], b = limit[u + 1];
    const float fill = b < a ? b : a;
    out[u] = limit[u] + fill * static_cast<float>(label[u] == perception::PixelLabel::kNoReturn);
  }
  if (n > 1) out[n - 1] = limit[n - 1];
}

// A return that is not floor between two floor returns in its row is a
// floor outlier (one in 3.5 million at 5 σ, hundreds of cells of phantom
// obstacle a minute): an obstacle spanning at least two rays across
// would not leave both neighbours on the floor. `floor` holds per ray 1 for
// a floor return; `out` gets the flags RayChannels reads.
inline void FloorOutliers(const perception::PixelLabel* __restrict label, int n, const std::uint8_t* __restrict floor,
                          std::uint8_t* __restrict out) {
  if (n <= 0) return;
  out[0] = floor[0];
  for (int u = 1; u + 1 < n; ++u) {
    out[u] = floor[u] | (floor[u - 1] & floor[u + 1] & (label[u] == perception::PixelLabel::kObstacle));
  }
  if (n > 1) out[n - 1] = floor[n - 1];
}

// The floor test of one return: an obstacle return below `below` (the
// grid's floor and the sensor), or within k · σ(value) of the floor plane,
// projected on the vertical (|d_z|, d the ray's world direction per unit
// value; σ = a + b·(value − c)²). Plain floats, so that loops over rays
// vectorise.
struct FloorTest {
  float below, plane_z, k, a, b, c;
  bool operator()(perception::PixelLabel label, float value, float z, float d_z) const {
    const float sigma = a + b * (value - c) * (value - c);
    return (label == perception::PixelLabel::kObstacle) & ((z < below) | (z < plane_z + k * sigma * std::abs(d_z)));
  }
};

// Per ray: the nearest obstacle return, the robot surface, and how far the
// ray proves space free. Lasers write them into three arrays; cameras
// straight into the min-mipmap's level 1 (minima over 2×2 pixels): at the
// grid resolutions Vigil runs, a cell's footprint spans more than 8 pixels
// within a camera's range (5 cm at 5 m: 9), so no query would read level 0.
// Each return's height from its ray (so the obstacle points need not be
// listed); cameras in parallel over rows.
void BuildChannels(const perception::Sensor& sensor, const perception::DepthFrame& frame,
                   const perception::LabelledFrame& labelled, const ClassifyOptions& options, bool blinded,
                   ClassifyScratch& scratch) {
  const int n = frame.num_rays();
  VIGIL_DEMAND(static_cast<int>(labelled.labels.size()) == n && static_cast<int>(labelled.robot_values.size()) == n,
               "a labelled frame sized as its frame");
  const double floor_z_m = options.floor_z_m;
  const float no_return_limit =
      sensor.no_return == perception::NoReturn::kFreeToMaxRange ? static_cast<float>(sensor.max_range) : 0.0f;
  const float free_scale = blinded ? 0.0f : 1.0f;
  // Floor returns: a return below the grid's floor on a downward ray
  // occupies no cell of the grid, and all it occludes lies lower still,
  // outside the grid; it still proves the space in front of it free. As an
  // obstacle return it would only turn the cells whose footprint it shares
  // with nearer pixels into "occluded" (the min-mipmap is conservative):
  // phantom obstacles along the platform's edges. "Below" is below both the
  // floor and the sensor (−inf: no floor).
  const double below = std::isfinite(floor_z_m) ? std::min(floor_z_m, labelled.X_WS.translation().z())
                                                : -std::numeric_limits<double>::infinity();
  // The floor test in float: z < below_f exactly when (double) z < below.
  float below_f = static_cast<float>(below);
  if (static_cast<double>(below_f) < below) below_f = std::nextafter(below_f, kInf);
  // And the floor plane: a return within floor_sigmas · σ of it (FloorTest;
  // −inf plane: none).
  const FloorTest floor_test{below_f,
                             std::isfinite(options.floor_plane_z_m) ? static_cast<float>(options.floor_plane_z_m) : -kInf,
                             static_cast<float>(options.floor_sigmas), static_cast<float>(sensor.noise.sigma_base),
                             static_cast<float>(sensor.noise.sigma_quadratic),
                             static_cast<float>(sensor.noise.sigma_offset)};
  if (sensor.type != perception::SensorType::kDepthCamera) {
    scratch.obstacle.resize(n);
    scratch.limit.resize(n);
    scratch.robot.resize(n);
    // A return's height, as ListObstacleReturns computes its point.
    const Eigen::Isometry3f X = labelled.X_WS.cast<float>();
    std::vector<std::uint8_t> floor_return(n), floor(n);
    for (int i = 0; i < n; ++i) {
      const float v = frame.values[i];
      const float d_z = (X.linear() * sensor.RayDirection(i).cast<float>()).z();
      floor_return[i] = floor_test(labelled.labels[i], v, X.translation().z() + v * d_z, d_z);
    }
    FloorOutliers(labelled.labels.data(), n, floor_return.data(), floor.data());
    std::vector<float> limit(n);
    for (int i = 0; i < n; ++i) {
      RayChannels(labelled.labels[i], frame.values[i], labelled.robot_values[i], floor[i], no_return_limit,
                  free_scale, scratch.obstacle[i], scratch.robot[i], limit[i]);
    }
    if (no_return_limit == 0.0f) {
      FillIsolatedDropouts(labelled.labels.data(), n, limit.data(), scratch.limit.data());
    } else {
      scratch.limit = limit;
    }
    scratch.laser_obstacle.Build(scratch.obstacle.data(), n, 1);
    scratch.laser_limit.Build(scratch.limit.data(), n, 1);
    scratch.obstacle_max.Build(scratch.laser_obstacle, [](float v) { return v; });
    scratch.limit_max.Build(scratch.laser_limit, [](float v) { return v; });
    return;
  }
  // A camera return's height, as the self-filter computes its point:
  // o + value · (row direction + u · du).
  const Eigen::Isometry3f X = labelled.X_WS.cast<float>();
  const perception::CameraRayBasis basis(sensor.camera, X.linear());
  const float o_z = X.translation().z(), du_z = basis.du.z();
  const int w = frame.width, h = frame.height;
  kernels::MinTexel<4>* level1 = scratch.camera_min.Base(w, h, 1);
  const int w1 = (w + 1) / 2, h1 = (h + 1) / 2;
  const float* values = frame.values.data();
  const perception::PixelLabel* labels = labelled.labels.data();
  const float* robot_values = labelled.robot_values.data();
  // One image row's channels in three arrays (entry w: +inf, for an odd
  // width): a loop of selects that the compiler vectorises.
  const auto row_channels = [&](int v, float* __restrict obstacle, float* __restrict robot, float* __restrict limit,
                                float* __restrict limit_unfilled, std::uint8_t* __restrict floor_return,
                                std::uint8_t* __restrict floor) {
    const float row_z = basis.Row(v).z();
    const float* __restrict value = values + static_cast<size_t>(v) * w;
    const perception::PixelLabel* __restrict label = labels + static_cast<size_t>(v) * w;
    const float* __restrict robot_value = robot_values + static_cast<size_t>(v) * w;
    // Copies: read through the lambda's captures, they keep the loops from
    // vectorising.
    const float no_return = no_return_limit, scale = free_scale, z0 = o_z, dz = du_z;
    const FloorTest test = floor_test;
    for (int u = 0; u < w; ++u) {
      const float v = value[u];
      const float d_z = row_z + static_cast<float>(u) * dz;
      floor_return[u] = test(label[u], v, z0 + v * d_z, d_z);
    }
    FloorOutliers(label, w, floor_return, floor);
    float* __restrict raw = no_return == 0.0f ? limit_unfilled : limit;
    for (int u = 0; u < w; ++u) {
      RayChannels(label[u], value[u], robot_value[u], floor[u], no_return, scale, obstacle[u], robot[u], raw[u]);
    }
    if (no_return == 0.0f) FillIsolatedDropouts(label, w, limit_unfilled, limit);
    obstacle[w] = robot[w] = limit[w] = kInf;
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, h1, 8), [&](const tbb::blocked_range<int>& range) {
    std::vector<float> rows(6 * static_cast<size_t>(w + 1)), limit_unfilled(w);
    std::vector<std::uint8_t> floor_return(w), floor(w);
    float* const top[3] = {&rows[0], &rows[w + 1], &rows[2 * (w + 1)]};
    float* const bottom[3] = {&rows[3 * (w + 1)], &rows[4 * (w + 1)], &rows[5 * (w + 1)]};
    for (int v1 = range.begin(); v1 < range.end(); ++v1) {
      // Image rows 2·v1 and 2·v1 + 1 (the first twice when h is odd).
      row_channels(2 * v1, top[kObstacle], top[kRobot], top[kLimit], limit_unfilled.data(), floor_return.data(),
                   floor.data());
      row_channels(std::min(2 * v1 + 1, h - 1), bottom[kObstacle], bottom[kRobot], bottom[kLimit],
                   limit_unfilled.data(), floor_return.data(), floor.data());
      kernels::MinTexel<4>* out = level1 + static_cast<size_t>(v1) * w1;
      // (Written out per channel, with plain selects: a loop the compiler
      // vectorises.)
      const auto min4 = [](float a, float b, float c, float d) {
        const float ab = b < a ? b : a, cd = d < c ? d : c;
        return cd < ab ? cd : ab;
      };
      for (int u1 = 0; u1 < w1; ++u1) {
        const int u = 2 * u1;
        out[u1].v[kObstacle] = min4(top[kObstacle][u], top[kObstacle][u + 1], bottom[kObstacle][u], bottom[kObstacle][u + 1]);
        out[u1].v[kRobot] = min4(top[kRobot][u], top[kRobot][u + 1], bottom[kRobot][u], bottom[kRobot][u + 1]);
        out[u1].v[kLimit] = min4(top[kLimit][u], top[kLimit][u + 1], bottom[kLimit][u], bottom[kLimit][u + 1]);
        out[u1].v[3] = kInf;
      }
    }
  });
  scratch.camera_min.BuildAbove();
  scratch.obstacle_max.Build(scratch.camera_min, [](const kernels::MinTexel<4>& t) { return t.v[kObstacle]; });
  scratch.limit_max.Build(scratch.camera_min, [](const kernels::MinTexel<4>& t) { return t.v[kLimit]; });
}

// The noise margin for values in [near, far]: σ is a convex quadratic of
// the value, so its largest value there is at an end. A cell inside a block
// has its interval inside the block's, so its margin is never the larger.
float Margin(const perception::Sensor& sensor, double sigmas, double near, double far) {
  return static_cast<float>(sigmas * std::max(sensor.noise.Sigma(near), sensor.noise.Sigma(far)));
}

// The decision shared by cameras and lasers, from the minima over the
// cell's footprint and its value interval [near, far]. `margin` widens the
// interval by the sensor's noise: a return measured up to `margin` beyond a
// surface inside the cell still counts as inside, and never proves it free.
CellClass Decide(float obstacle, float robot, float limit, float near, float far, float margin,
                 bool whole_cell_seen, float min_range) {
  if (obstacle <= far + margin) {
    return obstacle >= near - margin ? CellClass::kOccupied : CellClass::kOccludedByObstacle;
  }
  if (robot < far + margin) return CellClass::kOccludedByRobot;
  if (whole_cell_seen && near >= min_range && limit > far + margin) return CellClass::kFree;
  return CellClass::kUnseen;
}

// What a query saw besides the class: the footprint (pixels; for a laser,
// beams u0..u1 and v0 = v1 = 0) and the value interval with its margin
// (valid when `valid`).
struct Footprint {
  bool valid = false, inside = false;
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;
  float near = 0, far = 0, margin = 0;
  /// Neither an obstacle nor the robot within the interval, and the rays
  /// free beyond it: only the view (image or scan edges, min_range) can
  /// keep the block from being free. Then each part of it is free where it
  /// is seen whole and unseen elsewhere, whatever its own minima (they are
  /// no smaller, its interval and margin no larger): its queries are skipped.
  bool clear = false;
};

// The Footprint's `clear`: Decide's three tests on the minima all pass.
bool IsClear(float obstacle, float robot, float limit, const Footprint& f) {
  return obstacle > f.far + f.margin && !(robot < f.far + f.margin) && limit > f.far + f.margin;
}

// Both classifiers set *out_of_view when the cell lies wholly outside the
// sensor's view (range, image, scan plane): then so does every part of it.
//
// A camera's footprint is the bounding rectangle of the projected corners
// of the cell (the cell is a convex box, so its projection is their convex
// hull), and its depth interval the corners' depths. `corners_S` holds the
// corners' offsets from the centre, in the sensor frame; `h` is the cell's
// half diagonal, used only where the cell reaches the lens plane.
CellClass ClassifyCameraCell(const perception::Sensor& sensor, const ClassifyScratch& s,
                             const Eigen::Vector3d& p_S, const Eigen::Matrix<double, 3, 8>& corners_S, double h,
                             double sigmas, bool known_clear, bool* out_of_view, Footprint* footprint) {
  const perception::PinholeIntrinsics& cam = sensor.camera;
  const double reach_z = corners_S.row(2).maxCoeff();  // the corners come in ± pairs
  const double near = p_S.z() - reach_z, far = p_S.z() + reach_z;
  footprint->valid = false;
  // Cells inside min_range are in view: a blocked ray (a reading nearer
  // than min_range) makes them obstacles; they are never free.
  *out_of_view = near > sensor.max_range || far <= 1e-3;
  if (*out_of_view) return CellClass::kUnseen;
  if (near <= 1e-3) {
    // The cell reaches the lens plane: no footprint. Out of view when its
    // bounding sphere lies wholly outside one of the four planes through
    // the lens that bound the view (u = −½, u = width − ½, likewise v):
    // together they are the view's cone, z ≥ 0.
    const double x = p_S.x(), y = p_S.y(), z = p_S.z();
    const double l = cam.cx + 0.5, rt = cam.width - 0.5 - cam.cx, t = cam.cy + 0.5, b = cam.height - 0.5 - cam.cy;
    *out_of_view = cam.fx * x + l * z < -h * std::hypot(cam.fx, l) || -cam.fx * x + rt * z < -h * std::hypot(cam.fx, rt) ||
                   cam.fy * y + t * z < -h * std::hypot(cam.fy, t) || -cam.fy * y + b * z < -h * std::hypot(cam.fy, b);
    return CellClass::kUnseen;
  }
  // x/z and y/z over the corners (all in front of the lens: near > 0),
  // widened by far more than their rounding so that no pixel the cell
  // covers is dropped at an edge.
  double ax0 = kInf, ax1 = -kInf, ay0 = kInf, ay1 = -kInf;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p = p_S + corners_S.col(c);
    const double inv_z = 1.0 / p.z();
    ax0 = std::min(ax0, p.x() * inv_z);
    ax1 = std::max(ax1, p.x() * inv_z);
    ay0 = std::min(ay0, p.y() * inv_z);
    ay1 = std::max(ay1, p.y() * inv_z);
  }
  constexpr double kWiden = 1e-9;
  ax0 -= kWiden;
  ay0 -= kWiden;
  ax1 += kWiden;
  ay1 += kWiden;
  // Ray k passes through pixel k's centre. The footprint holds every ray
  // less than one pixel from the projection [p0, p1]: floor(p0) … floor(p1
  // + 1). An obstacle whose image is at least a pixel across and reaches
  // into the cell's then meets one of its rays (with only the rays whose
  // pixels meet the projection, it could reach ½ px into the cell unseen:
  // 4.6 mm at 5 m).
  const int u0 = kernels::FloorToInt(cam.fx * ax0 + cam.cx);
  const int u1 = kernels::FloorToInt(cam.fx * ax1 + cam.cx + 1.0);
  const int v0 = kernels::FloorToInt(cam.fy * ay0 + cam.cy);
  const int v1 = kernels::FloorToInt(cam.fy * ay1 + cam.cy + 1.0);
  if (u1 < 0 || v1 < 0 || u0 >= cam.width || v0 >= cam.height) {
    *out_of_view = true;
    return CellClass::kUnseen;
  }
  const bool inside = u0 >= 0 && v0 >= 0 && u1 < cam.width && v1 < cam.height;
  // Inside a clear block, no query: the minima cannot decide (Footprint).
  const kernels::MinTexel<4> m = known_clear ? kernels::MinTexel<4>::Infinity() : s.camera_min.Query(u0, v0, u1, v1);
  *footprint = {true, inside, u0, v0, u1, v1, static_cast<float>(near), static_cast<float>(far),
                Margin(sensor, sigmas, near, far)};
  footprint->clear = IsClear(m.v[kObstacle], m.v[kRobot], m.v[kLimit], *footprint);
  return Decide(m.v[kObstacle], m.v[kRobot], m.v[kLimit], footprint->near, footprint->far, footprint->margin,
                inside, static_cast<float>(sensor.min_range));
}

// The min-mipmap level L whose texels every cell of a block holds whole
// (-1: none), so that over the part of the block's footprint `rect` the
// largest level-L minimum bounds each cell's own minimum from above
// (MinMaxPyramid). `cell_h` is the radius of a sphere about the cell's
// centre whose projection each cell's footprint holds: for a camera the
// cell's inscribed sphere (r/2; the footprint bounds the projected
// corners), for a laser its bounding sphere (the half diagonal). Each
// cell's footprint lies inside the block's and spans at least
// fx·2h / far_block pixels per axis (fy for v); with 2^(L+1) − 1 of them it
// holds a whole level-L texel. A laser likewise: a cell's beams lie inside
// its block's, and a cell no farther than far_block spans at least
// 2·asin(h / far_block) / increment beams (its disk of radius h seen from
// the scanner).
int WholeTexelLevel(const perception::Sensor& sensor, const kernels::MinMaxPyramid& pyramid, const Footprint& f,
                    double cell_h) {
  const double pixels = (sensor.type == perception::SensorType::kDepthCamera
                             ? std::min(sensor.camera.fx, sensor.camera.fy) * 2 * cell_h / f.far
                             : 2 * std::asin(std::min(1.0, cell_h / f.far)) / sensor.scan.angle_increment) -
                        1e-3;
  size_t level = pyramid.base();
  if (pixels < (2 << level) - 1) return -1;
  while (level + 1 < pyramid.num_levels() && pixels >= (4 << level) - 1) ++level;
  return static_cast<int>(level);
}

// Whether every cell of a block that classified kOccludedByObstacle is
// kOccludedByObstacle too (then the block need not split): the largest
// level-L obstacle minimum over its footprint (WholeTexelLevel) lies below
// the block's near end less its margin, so it occludes every cell: a
// cell's near end is no nearer and its margin no larger (Margin). The
// block must be inside the image and the range, so that no cell is clipped
// or out of view.
bool WholeBlockOccluded(const perception::Sensor& sensor, const ClassifyScratch& s, const Footprint& f,
                        double cell_h) {
  if (!f.valid || !f.inside || f.near < sensor.min_range || f.far > sensor.max_range) return false;
  const int level = WholeTexelLevel(sensor, s.obstacle_max, f, cell_h);
  // 1 µm below the threshold: the cells' own depths round separately.
  return level >= 0 && s.obstacle_max.QueryMax(level, f.u0, f.v0, f.u1, f.v1) < f.near - f.margin - 1e-6f;
}

// Whether every cell of a block that classified kUnseen is kUnseen too
// (then the block need not split). Its minima over the footprint showed
// no obstacle and no robot within its interval and margin, and a cell's
// are no smaller, its interval and margin no larger, so no cell is
// occupied, occluded or robot-occluded. No cell is free either when the
// largest level-L limit minimum over the footprint (WholeTexelLevel) is no
// farther than the block's near end: a cell's limit is then no farther
// than its own far end. Cells not wholly inside the image (or the scan)
// are never free; the others hold their texel inside the footprint's part
// within the image, which is where the query looks. This is what keeps
// the rays without a return (limit 0) from splitting every block they
// cross down to single cells.
bool WholeBlockUnseen(const perception::Sensor& sensor, const ClassifyScratch& s, const Footprint& f,
                      double cell_h) {
  if (!f.valid) return false;
  // A planar scanner without divergence frees nothing (ClassifyLaserCell).
  if (sensor.type != perception::SensorType::kDepthCamera && !(sensor.beam_divergence_rad > 0)) return true;
  const int level = WholeTexelLevel(sensor, s.limit_max, f, cell_h);
  if (level < 0) return false;
  const bool camera = sensor.type == perception::SensorType::kDepthCamera;
  const int width = camera ? sensor.camera.width : sensor.num_rays(), height = camera ? sensor.camera.height : 1;
  const int u0 = std::max(f.u0, 0), v0 = std::max(f.v0, 0), u1 = std::min(f.u1, width - 1),
            v1 = std::min(f.v1, height - 1);
  if (u0 > u1 || v0 > v1) return true;  // nothing of it in view: out of view
  return s.limit_max.QueryMax(level, u0, v0, u1, v1) <= f.near;
}

CellClass ClassifyLaserCell(const perception::Sensor& sensor, const ClassifyScratch& s,
                            const Eigen::Vector3d& p_S, double h, double plane_reach, double sigmas,
                            bool known_clear, bool* out_of_view, Footprint* footprint) {
  // plane_reach: the cell's half extent along the scan plane's normal.
  footprint->valid = false;
  // The scan plane is z_S = 0; it meets the (world-aligned) cell iff the
  // centre is within plane_reach of it.
  *out_of_view = std::abs(p_S.z()) > plane_reach;
  if (*out_of_view) return CellClass::kUnseen;
  const double rho = p_S.head<2>().norm();
  if (rho <= h) return CellClass::kUnseen;  // the cell holds the scanner
  const double near = rho - h, far = rho + h;
  *out_of_view = near > sensor.max_range;  // inside min_range: as for cameras
  if (*out_of_view) return CellClass::kUnseen;
  const perception::ScanGeometry& scan = sensor.scan;
  const double bearing = std::atan2(p_S.y(), p_S.x());
  const double half = std::asin(h / rho);
  // Beam i covers [angle_min + (i − ½)·inc, angle_min + (i + ½)·inc).
  const int n = sensor.num_rays();
  const int i0 = static_cast<int>(std::floor((bearing - half - scan.angle_min) / scan.angle_increment + 0.5));
  const int i1 = static_cast<int>(std::floor((bearing + half - scan.angle_min) / scan.angle_increment + 0.5));
  if (i1 < 0 || i0 >= n) {
    *out_of_view = true;
    return CellClass::kUnseen;
  }
  float obstacle = kInf, robot = kInf, limit = kInf;
  for (int i = std::max(i0, 0); i <= std::min(i1, n - 1) && !known_clear; ++i) {
    obstacle = std::min(obstacle, s.obstacle[i]);
    robot = std::min(robot, s.robot[i]);
    limit = std::min(limit, s.limit[i]);
  }
  *footprint = {true, i0 >= 0 && i1 < n, i0, 0, i1, 0, static_cast<float>(near), static_cast<float>(far),
                Margin(sensor, sigmas, near, far)};
  footprint->clear = IsClear(obstacle, robot, limit, *footprint);
  // A planar beam sees the cell whole only where its vertical footprint,
  // from its divergence at the cell's near end, covers the cell's whole
  // height about the plane. A block that passes, passes for each of its
  // cells: a cell's extent along the normal lies inside the block's, and
  // its near end is no nearer.
  const double beam_half = near * std::tan(0.5 * sensor.beam_divergence_rad);
  const bool whole_height = std::abs(p_S.z()) + plane_reach <= beam_half;
  return Decide(obstacle, robot, limit, footprint->near, footprint->far, footprint->margin,
                footprint->inside && whole_height, static_cast<float>(sensor.min_range));
}

}  // namespace

void ClassifyCells(const perception::Sensor& sensor, const perception::DepthFrame& frame,
                   const perception::LabelledFrame& labelled, const kernels::VoxelGrid& grid,
                   const std::vector<std::uint8_t>* cell_mask, const ClassifyOptions& options,
                   ClassifyScratch& scratch, SensorVolume& out) {
  out.sensor = labelled.sensor;
  out.stamp_s = labelled.stamp_s;
  out.cells.assign(grid.num_cells(), CellClass::kUnseen);
  // Blinded: most rays blocked or without a return (a covered or dazzled
  // sensor). Its frame then frees nothing; its obstacles still count.
  {
    const bool silence_is_free = sensor.no_return == perception::NoReturn::kFreeToMaxRange;
    long silent = 0;
    for (const perception::PixelLabel l : labelled.labels) {
      silent += (l == perception::PixelLabel::kBlocked) | (!silence_is_free & (l == perception::PixelLabel::kNoReturn));
    }
    out.silent_fraction = labelled.labels.empty() ? 1.0 : static_cast<double>(silent) / labelled.labels.size();
    out.blinded = out.silent_fraction > options.blinded_fraction;
  }
  BuildChannels(sensor, frame, labelled, options, out.blinded, scratch);
  const bool camera = sensor.type == perception::SensorType::kDepthCamera;
  const Eigen::Isometry3d X_SW = labelled.X_WS.inverse();
  const double h = grid.half_diagonal_m();
  // A plane with unit normal n meets an axis-aligned cube of edge r whose
  // centre lies within (r/2)·(|n_x| + |n_y| + |n_z|) of it.
  const double plane_reach = 0.5 * grid.resolution_m * labelled.X_WS.linear().col(2).cwiseAbs().sum();
  const double sigmas = options.noise_sigmas;
  // Blocks of 2^l cells per axis, l = 0 … kLevels (see below).
  constexpr int kLevels = 2;
  constexpr int kTop = 1 << kLevels;
  // A camera's footprint and depth interval come from the cell's corners
  // (ClassifyCameraCell): their offsets for a block at each level. Its
  // footprint then holds the projection of the cell's inscribed sphere
  // (radius r/2), which is what the whole-block tests may count on; a
  // laser's holds the bounding sphere's (radius h).
  std::array<Eigen::Matrix<double, 3, 8>, kLevels + 1> corners_S;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d unit((c & 1) ? 0.5 : -0.5, (c & 2) ? 0.5 : -0.5, (c & 4) ? 0.5 : -0.5);
    corners_S[0].col(c) = X_SW.linear() * (grid.resolution_m * unit);
  }
  for (int l = 1; l <= kLevels; ++l) corners_S[l] = (1 << l) * corners_S[0];
  const double footprint_radius = camera ? 0.5 * grid.resolution_m : h;
  const auto classify = [&](const Eigen::Vector3d& p_S, int size, double half_diagonal, double reach,
                            bool known_clear, bool* out, Footprint* footprint) {
    const int level = std::countr_zero(static_cast<unsigned>(size));  // size = 2^level
    return camera ? ClassifyCameraCell(sensor, scratch, p_S, corners_S[level], half_diagonal, sigmas, known_clear,
                                       out, footprint)
                  : ClassifyLaserCell(sensor, scratch, p_S, half_diagonal, reach, sigmas, known_clear, out,
                                      footprint);
  };
  // Blocks first, coarse to fine (4×4×4, then 2×2×2 cells): a block seen
  // wholly free has only free cells (for a laser: those its plane passes
  // through), and a block wholly out of view only unseen ones, since each
  // cell lies inside its blocks, so its footprint, depths and noise margin
  // are inside theirs; a block whose every cell is occluded by an obstacle
  // (WholeBlockOccluded) has only such cells; in a block that only the view
  // keeps from being free (Footprint::clear), no part needs a query. Other
  // blocks split into their eight children. The result is the per-cell one
  // (options.blocks = false), only faster.
  const double r = grid.resolution_m;
  const auto masked_in = [&](int i0, int j0, int k0, int size) {
    if (!cell_mask) return true;
    for (int k = k0; k < std::min(k0 + size, grid.dims[2]); ++k)
      for (int j = j0; j < std::min(j0 + size, grid.dims[1]); ++j)
        for (int i = i0; i < std::min(i0 + size, grid.dims[0]); ++i)
          if ((*cell_mask)[grid.Index(i, j, k)]) return true;
    return false;
  };
  // A step of one cell along each grid axis, in the sensor frame: children
  // and cells are placed from their block's centre by additions.
  const Eigen::Matrix3d step_S = X_SW.linear() * r;
  // Settles every cell of the block [i0, i0 + size)³ (clipped to the grid)
  // centred at p_S (sensor frame); known_clear: it lies in a clear block
  // (Footprint::clear).
  const auto settle = [&](const auto& self, int i0, int j0, int k0, int size, const Eigen::Vector3d& p_S,
                          bool known_clear) -> void {
    if (i0 >= grid.dims[0] || j0 >= grid.dims[1] || k0 >= grid.dims[2]) return;
    if (size == 1 && cell_mask && !(*cell_mask)[grid.Index(i0, j0, k0)]) return;  // stays kUnseen
    bool out_of_view = false;
    Footprint footprint;
    const CellClass c = classify(p_S, size, size * h, size * plane_reach, known_clear, &out_of_view, &footprint);
    if (size == 1) {
      out.cells[grid.Index(i0, j0, k0)] = c;
      return;
    }
    // Every cell stays kUnseen; the mask is read only for blocks in view
    // (a laser's plane misses most blocks).
    if (out_of_view || (size == kTop && !masked_in(i0, j0, k0, size))) return;
    if (c == CellClass::kUnseen && !footprint.clear &&
        WholeBlockUnseen(sensor, scratch, footprint, footprint_radius)) {
      return;  // every cell stays kUnseen
    }
    const bool occluded =
        c == CellClass::kOccludedByObstacle && WholeBlockOccluded(sensor, scratch, footprint, footprint_radius);
    if (occluded || c == CellClass::kFree) {
      // A laser sees only the cells its plane passes through: those whose
      // centre's z_S (from the block's, by steps) is within plane_reach.
      const double o = 0.5 - 0.5 * size;
      const Eigen::Vector3d dz = step_S.row(2).transpose();
      for (int k = k0; k < std::min(k0 + size, grid.dims[2]); ++k) {
        const double z_k = p_S.z() + dz.z() * (k - k0 + o);
        for (int j = j0; j < std::min(j0 + size, grid.dims[1]); ++j) {
          const double z_kj = z_k + dz.y() * (j - j0 + o);
          for (int i = i0; i < std::min(i0 + size, grid.dims[0]); ++i) {
            const std::int64_t index = grid.Index(i, j, k);
            if (cell_mask && !(*cell_mask)[index]) continue;
            if (camera || std::abs(z_kj + dz.x() * (i - i0 + o)) <= plane_reach) out.cells[index] = c;
          }
        }
      }
      return;
    }
    const int half = size / 2;
    for (int dk = 0; dk < 2; ++dk) {
      for (int dj = 0; dj < 2; ++dj) {
        for (int di = 0; di < 2; ++di) {
          // The child's centre: its half-size offset from the block's.
          const Eigen::Vector3d child =
              p_S + step_S * (0.25 * size * Eigen::Vector3d(2 * di - 1, 2 * dj - 1, 2 * dk - 1));
          self(self, i0 + di * half, j0 + dj * half, k0 + dk * half, half, child,
               known_clear || footprint.clear);
        }
      }
    }
  };
  if (!options.blocks) {
    tbb::parallel_for(0, grid.dims[2], [&](int k) {
      for (int j = 0; j < grid.dims[1]; ++j) {
        for (int i = 0; i < grid.dims[0]; ++i) settle(settle, i, j, k, 1, X_SW * grid.Centre(i, j, k), false);
      }
    });
    return;
  }
  const int bx = (grid.dims[0] + kTop - 1) / kTop, by = (grid.dims[1] + kTop - 1) / kTop,
            bz = (grid.dims[2] + kTop - 1) / kTop;
  const Eigen::Vector3d step_x = step_S.col(0) * kTop;  // from one top block to the next along x
  tbb::parallel_for(0, bz, [&](int kb) {
    for (int jb = 0; jb < by; ++jb) {
      Eigen::Vector3d p_S = X_SW * (grid.origin_W + r * (Eigen::Vector3d(0, jb, kb) * kTop +
                                                         Eigen::Vector3d::Constant(0.5 * kTop)));
      for (int ib = 0; ib < bx; ++ib, p_S += step_x) {
        // A laser's plane misses most blocks: the same test as the
        // classifier's, before any call.
        if (!camera && std::abs(p_S.z()) > kTop * plane_reach) continue;
        settle(settle, ib * kTop, jb * kTop, kb * kTop, kTop, p_S, false);
      }
    }
  });
}

}  // namespace vigil::fusion
