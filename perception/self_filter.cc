#include "perception/self_filter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/parallel_for.h>

#include "kernels/window_min.h"
#include "perception/ray_tiles.h"
#include "robot/errors.h"

namespace vigil::perception {

int LabelledFrame::Count(PixelLabel label) const {
  return static_cast<int>(std::count(labels.begin(), labels.end(), label));
}

SelfFilter::SelfFilter(const robot::Model& model, const SensorRig& rig,
                       const SelfFilterOptions& options)
    : model_(model), rig_(rig), options_(options) {
  if (options.padding_m < 0 || options.padding_sigmas < 0) {
    throw InputError("self-filter: padding cannot be negative");
  }
  link_padding_.assign(model.num_links(), static_cast<float>(options.padding_m));
  for (const auto& [name, padding] : options.link_padding_m) {
    const int link = model.FindLink(name);
    if (link < 0) throw InputError("self-filter: link_padding names unknown link '" + name + "'");
    if (padding < 0) throw InputError("self-filter: padding of '" + name + "' cannot be negative");
    link_padding_[link] = static_cast<float>(padding);
  }
  max_padding_ = *std::max_element(link_padding_.begin(), link_padding_.end());
}

namespace {

// The pixel interval [lo, hi] covered by a sphere's projection along one
// image axis: the tangent planes through the camera centre that contain the
// other image axis touch the sphere at angles α ± β, where α is the
// centre's bearing in that plane and sin β = r / distance.
// Returns false when the sphere is entirely behind the camera on this axis.
bool ProjectedInterval(double lateral, double z, double r, double f, double c, double& lo,
                       double& hi) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double d = std::hypot(lateral, z);
  if (d <= r) {
    lo = -kInf;
    hi = kInf;
    return true;
  }
  const double alpha = std::atan2(lateral, z);
  const double beta = std::asin(r / d);
  const double a0 = alpha - beta;
  const double a1 = alpha + beta;
  if (a0 >= M_PI / 2 || a1 <= -M_PI / 2) return false;
  lo = a0 <= -M_PI / 2 ? -kInf : f * std::tan(a0) + c;
  hi = a1 >= M_PI / 2 ? kInf : f * std::tan(a1) + c;
  return true;
}

}  // namespace

std::vector<std::uint8_t> SelfFilter::RobotTiles(int s, const Eigen::Isometry3d& X_WS,
                                                 const raycast::RobotScene& robot,
                                                 const robot::Data& data) const {
  const Sensor& sensor = rig_.sensors[s];
  const RayTiles tiles(sensor);
  if (sensor.type != SensorType::kDepthCamera) return std::vector<std::uint8_t>(tiles.num_tiles(), 1);
  std::vector<std::uint8_t> mask(tiles.num_tiles(), 0);
  const PinholeIntrinsics& cam = sensor.camera;
  const Eigen::Isometry3d X_SW = X_WS.inverse();
  // Only a ray that meets the robot's geometry can be labelled robot or
  // robot shadow (the padding reaches along rays, not across them), so the
  // spheres need no widening beyond float round-off.
  constexpr double kWiden = 1e-3;
  for (int l = 0; l < model_.num_links(); ++l) {
    for (const raycast::LinkBound& sphere : robot.cull_spheres()[l]) {
      const Eigen::Vector3d c_S = X_SW * (data.p_WL[l] + data.R_WL[l] * sphere.centre_L);
      const double r = sphere.radius + kWiden;
      if (c_S.z() + r <= 0 || c_S.z() - r > sensor.max_range) continue;
      double u0, u1, v0, v1;
      if (!ProjectedInterval(c_S.x(), c_S.z(), r, cam.fx, cam.cx, u0, u1)) continue;
      if (!ProjectedInterval(c_S.y(), c_S.z(), r, cam.fy, cam.cy, v0, v1)) continue;
      // Pixel u covers [u − ½, u + ½). Clamped in double before the cast: a
      // sphere almost tangent to a side plane projects to a finite interval
      // far beyond int (a review found the write out of bounds it caused).
      const double w = cam.width, h = cam.height;
      if (!(u1 >= -0.5 && u0 < w - 0.5 && v1 >= -0.5 && v0 < h - 0.5)) continue;  // also NaN
      const int pu0 = static_cast<int>(std::floor(std::clamp(u0 + 0.5, 0.0, w - 1.0)));
      const int pu1 = static_cast<int>(std::floor(std::clamp(u1 + 0.5, 0.0, w - 1.0)));
      const int pv0 = static_cast<int>(std::floor(std::clamp(v0 + 0.5, 0.0, h - 1.0)));
      const int pv1 = static_cast<int>(std::floor(std::clamp(v1 + 0.5, 0.0, h - 1.0)));
      if (pu0 > pu1 || pv0 > pv1) continue;
      for (int ty = pv0 / RayTiles::kTile; ty <= pv1 / RayTiles::kTile; ++ty) {
        for (int tx = pu0 / RayTiles::kTile; tx <= pu1 / RayTiles::kTile; ++tx) {
          mask[ty * tiles.tiles_x() + tx] = 1;
        }
      }
    }
  }
  return mask;
}

void SelfFilter::Apply(const DepthFrame& frame, const Eigen::Isometry3d& X_WS,
                       const raycast::RobotScene& robot, const robot::Data& data,
                       LabelledFrame& out) const {
  if (frame.sensor < 0 || frame.sensor >= static_cast<int>(rig_.sensors.size())) {
    throw InputError("self-filter: frame names sensor " + std::to_string(frame.sensor) +
                     ", but the rig has " + std::to_string(rig_.sensors.size()));
  }
  const Sensor& sensor = rig_.sensors[frame.sensor];
  if (frame.width != sensor.width() || frame.height != sensor.height() ||
      static_cast<int>(frame.values.size()) != sensor.num_rays()) {
    throw InputError("sensor '" + sensor.name + "': frame is " + std::to_string(frame.width) + "x" +
                     std::to_string(frame.height) + " with " + std::to_string(frame.values.size()) +
                     " values, the sensor has " + std::to_string(sensor.width()) + "x" +
                     std::to_string(sensor.height()));
  }
  const int n = sensor.num_rays();
  out.sensor = frame.sensor;
  out.stamp_s = frame.stamp_s;
  out.X_WS = X_WS;
  out.width = frame.width;
  out.height = frame.height;
  out.labels.resize(n);
  out.robot_values.resize(n);

  const RayTiles tiles(sensor);
  const std::vector<std::uint8_t> robot_tiles = RobotTiles(frame.sensor, X_WS, robot, data);
  const Eigen::Isometry3f X = X_WS.cast<float>();
  const float sigmas = static_cast<float>(options_.padding_sigmas);
  const float max_range = static_cast<float>(sensor.max_range);
  const auto padding = [&](int link, float value) {
    return link_padding_[link] + sigmas * static_cast<float>(sensor.noise.Sigma(value));
  };

  // Per row of tiles: every ray is obstacle or no-return unless its tile
  // may hold the robot; those tiles are traced and relabelled. Then
  // ListObstacleReturns, if asked for.
  const int rows = tiles.tiles_y();
  const int per_row = tiles.tiles_x();
  const int row_height = sensor.type == SensorType::kDepthCamera ? RayTiles::kTile : 1;
  const auto row_range = [&](int row) {
    const int begin = row * row_height * frame.width;
    return std::pair<int, int>(begin, std::min(n, begin + row_height * frame.width));
  };
  std::vector<int> row_cast(rows, 0);
  tbb::parallel_for(0, rows, [&](int row) {
    const auto [begin, end] = row_range(row);
    {
      // Sensor::IsReturn on locals (byte stores would otherwise make the
      // compiler reload the range per pixel, and not vectorise).
      const float lo = static_cast<float>(sensor.min_range), hi = static_cast<float>(sensor.max_range);
      const float* __restrict values = frame.values.data();
      PixelLabel* __restrict labels = out.labels.data();
      float* __restrict robot_values = out.robot_values.data();
      for (int i = begin; i < end; ++i) {
        static_assert(static_cast<int>(PixelLabel::kObstacle) == 1 && static_cast<int>(PixelLabel::kNoReturn) == 0 &&
                      static_cast<int>(PixelLabel::kBlocked) == 4);
        // Return → 1, a positive reading nearer than min_range → 4, else 0
        // (comparisons are false for NaN).
        const float v = values[i];
        labels[i] = static_cast<PixelLabel>(((v >= lo) & (v <= hi)) | (((v > 0.0f) & (v < lo)) << 2));
        robot_values[i] = kNoReturn;
      }
    }
    for (int tile = row * per_row; tile < (row + 1) * per_row; ++tile) {
      if (!robot_tiles[tile]) continue;
      int rays[16];
      const int count = tiles.Rays(tile, rays);
      float t_far[16];
      for (int lane = 0; lane < count; ++lane) {
        const float m = frame.values[rays[lane]];
        t_far[lane] = sensor.IsReturn(m)
                          ? std::min(max_range, m + max_padding_ + sigmas * static_cast<float>(sensor.noise.Sigma(m)))
                          : max_range;
      }
      raycast::RayHitPacket16 packet;
      tiles.FillPacket(X, rays, count, t_far, packet);
      robot.scene().Intersect16(packet);
      row_cast[row] += count;
      for (int lane = 0; lane < count; ++lane) {
        if (packet.geom_id[lane] == raycast::kNoHit) continue;
        const int i = rays[lane];
        const float m = frame.values[i];
        const float r = packet.tfar[lane];
        out.robot_values[i] = r;
        // A reading inside min_range where the robot itself is that near
        // (an arm link passing close to the lens) is the robot.
        if (sensor.IsBlocked(m) && r <= static_cast<float>(sensor.min_range) + max_padding_) {
          out.labels[i] = PixelLabel::kRobot;
          continue;
        }
        if (!sensor.IsReturn(m)) continue;
        const float pad = padding(robot.LinkOfInstance(packet.inst_id[lane]), m);
        if (std::abs(m - r) <= pad) {
          out.labels[i] = PixelLabel::kRobot;
        } else if (r < m - pad) {
          out.labels[i] = PixelLabel::kRobotShadow;
        }
      }
    }
  });
  out.num_robot_rays_cast = std::accumulate(row_cast.begin(), row_cast.end(), 0);
  out.num_edge_rays = 0;
  if (sensor.type == SensorType::kDepthCamera && options_.edge_margin_px > 0 && out.num_robot_rays_cast > 0) {
    LabelEdges(sensor, frame, data, out);
  }
  if (options_.obstacle_points) {
    ListObstacleReturns(sensor, frame, out);
  } else {
    out.obstacle_points_W.clear();
    out.obstacle_rays.clear();
  }
}

void SelfFilter::LabelEdges(const Sensor& sensor, const DepthFrame& frame, const robot::Data& data,
                            LabelledFrame& out) const {
  const int w = frame.width, h = frame.height, M = options_.edge_margin_px;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // The window around the rays that met the robot: the rows with a robot
  // value (a loop the compiler vectorises), then their first and last.
  int u_lo = w, u_hi = -1, v_lo = h, v_hi = -1;
  for (int v = 0; v < h; ++v) {
    const float* __restrict row = out.robot_values.data() + static_cast<size_t>(v) * w;
    int hits = 0;
    for (int u = 0; u < w; ++u) hits += std::abs(row[u]) < kInf;  // finite (NaN: no robot)
    if (hits == 0) continue;
    int first = 0, last = w - 1;
    while (!(std::abs(row[first]) < kInf)) ++first;
    while (!(std::abs(row[last]) < kInf)) --last;
    u_lo = std::min(u_lo, first), u_hi = std::max(u_hi, last), v_lo = std::min(v_lo, v), v_hi = std::max(v_hi, v);
  }
  if (u_hi < 0) return;
  u_lo = std::max(0, u_lo - M), u_hi = std::min(w - 1, u_hi + M);
  v_lo = std::max(0, v_lo - M), v_hi = std::min(h - 1, v_hi + M);
  const int bw = u_hi - u_lo + 1, bh = v_hi - v_lo + 1;
  // Nearest robot surface within M pixels (Chebyshev): a min filter of
  // width 2M + 1 over the robot values (no hit: +inf), separable, each
  // axis by doubling (kernels::WindowMin): about log2(2M + 1) passes instead of
  // 2M + 1 per robot pixel.
  std::vector<float> nearest(static_cast<size_t>(bw) * bh);
  for (int y = 0; y < bh; ++y) {
    const float* __restrict row = out.robot_values.data() + static_cast<size_t>(v_lo + y) * w + u_lo;
    float* __restrict n = nearest.data() + static_cast<size_t>(y) * bw;
    for (int u = 0; u < bw; ++u) n[u] = std::abs(row[u]) < kInf ? row[u] : kInf;
  }
  kernels::WindowMin(nearest.data(), bw, bh, M);
  // The sphere model at this configuration, as arrays of floats (padded
  // to whole lanes with spheres nothing is inside).
  const int num_spheres = model_.num_spheres(), lanes = (num_spheres + 7) / 8 * 8;
  std::vector<float> cx(lanes, 0.0f), cy(lanes, 0.0f), cz(lanes, 0.0f), r2(lanes, -1.0f);
  for (int k = 0; k < num_spheres; ++k) {
    const robot::Sphere& s = model_.spheres[k];
    const Eigen::Vector3d c = data.p_WL[s.link] + data.R_WL[s.link] * s.p_LC;
    cx[k] = static_cast<float>(c.x()), cy[k] = static_cast<float>(c.y()), cz[k] = static_cast<float>(c.z());
    const float r = static_cast<float>(s.radius);
    r2[k] = r * r;
  }
  const Eigen::Isometry3f X = out.X_WS.cast<float>();
  const CameraRayBasis basis(sensor.camera, X.linear());
  const Eigen::Vector3f o = X.translation();
  const float front = static_cast<float>(options_.edge_front_m);
  std::vector<int> row_relabelled(bh, 0);
  tbb::parallel_for(v_lo, v_hi + 1, [&](int v) {
    const Eigen::Vector3f d_row = basis.Row(v);
    const float* near_row = nearest.data() + static_cast<size_t>(v - v_lo) * bw;  // indexed by u − u_lo
    for (int u = u_lo; u <= u_hi; ++u) {
      const int i = v * w + u;
      const float r = near_row[u - u_lo];
      if (!(r < kInf) || out.labels[i] != PixelLabel::kObstacle) continue;
      const float m = frame.values[i];
      if (m < r - front) continue;
      const Eigen::Vector3f p = o + m * (d_row + static_cast<float>(u) * basis.du);
      // Inside any sphere (a loop the compiler vectorises; no early exit).
      const float px = p.x(), py = p.y(), pz = p.z();
      const float* __restrict sx = cx.data();
      const float* __restrict sy = cy.data();
      const float* __restrict sz = cz.data();
      const float* __restrict sr = r2.data();
      int inside = 0;
      for (int k = 0; k < lanes; ++k) {
        const float dx = px - sx[k], dy = py - sy[k], dz = pz - sz[k];
        inside |= dx * dx + (dy * dy + dz * dz) < sr[k];  // Eigen's squaredNorm order: the same labels
      }
      if (!inside) continue;
      out.labels[i] = PixelLabel::kRobot;
      out.robot_values[i] = m;  // free up to the return, the robot's beyond
      ++row_relabelled[v - v_lo];
    }
  });
  const int relabelled = std::accumulate(row_relabelled.begin(), row_relabelled.end(), 0);
  out.num_edge_rays = relabelled;
}

void ListObstacleReturns(const Sensor& sensor, const DepthFrame& frame, LabelledFrame& out) {
  const int n = sensor.num_rays();
  VIGIL_DEMAND(static_cast<int>(out.labels.size()) == n && static_cast<int>(frame.values.size()) == n,
               "a labelled frame sized as its sensor");
  out.obstacle_rays.resize(n);
  out.obstacle_points_W.resize(n);
  // In parallel over bands of rows: count each band's obstacles, then each
  // band writes its points at its offset (rows are contiguous in memory).
  const int band = sensor.type == SensorType::kDepthCamera ? RayTiles::kTile * frame.width : n;
  const int bands = (n + band - 1) / band;
  const auto band_range = [&](int b) { return std::pair<int, int>(b * band, std::min(n, (b + 1) * band)); };
  std::vector<int> band_obstacles(bands + 1, 0);
  tbb::parallel_for(0, bands, [&](int b) {
    const auto [begin, end] = band_range(b);
    int obstacles = 0;
    for (int i = begin; i < end; ++i) obstacles += out.labels[i] == PixelLabel::kObstacle;
    band_obstacles[b + 1] = obstacles;
  });
  std::partial_sum(band_obstacles.begin(), band_obstacles.end(), band_obstacles.begin());

  // p_W = o + value · R_WS · dir_S(i).
  const Eigen::Isometry3f X = out.X_WS.cast<float>();
  const Eigen::Vector3f o = X.translation();
  const Eigen::Matrix3f R = X.linear();
  const bool camera = sensor.type == SensorType::kDepthCamera;
  const CameraRayBasis basis = camera ? CameraRayBasis(sensor.camera, R) : CameraRayBasis();
  tbb::parallel_for(0, bands, [&](int b) {
    const auto [begin, end] = band_range(b);
    int k = band_obstacles[b];
    if (!camera) {
      for (int i = begin; i < end; ++i) {
        if (out.labels[i] != PixelLabel::kObstacle) continue;
        out.obstacle_points_W[k] = o + frame.values[i] * (R * sensor.RayDirection(i).cast<float>());
        out.obstacle_rays[k++] = i;
      }
      return;
    }
    // Branch-free: every pixel writes at k, and only obstacles advance it.
    // Obstacle and other pixels alternate unpredictably at every edge and
    // dropout. A row stops once it has all its obstacles, so it never writes
    // into the next row's part.
    Eigen::Vector3f* points = out.obstacle_points_W.data();
    int* rays = out.obstacle_rays.data();
    const int row_end = band_obstacles[b + 1];
    for (int v = begin / frame.width; v < end / frame.width && k < row_end; ++v) {
      const Eigen::Vector3f d_row = basis.Row(v);
      for (int u = 0, i = v * frame.width; u < frame.width && k < row_end; ++u, ++i) {
        points[k] = o + frame.values[i] * (d_row + static_cast<float>(u) * basis.du);
        rays[k] = i;
        k += out.labels[i] == PixelLabel::kObstacle;
      }
    }
  });
  const int total = band_obstacles[bands];
  out.obstacle_rays.resize(total);
  out.obstacle_points_W.resize(total);
}

}  // namespace vigil::perception
