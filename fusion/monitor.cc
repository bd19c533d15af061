#include "fusion/monitor.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::fusion {

namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

Monitor::Monitor(const robot::Model& model, const perception::SensorRig& rig,
                 raycast::RobotScene& robot, const MonitorOptions& options)
    : model_(model),
      rig_(rig),
      robot_(robot),
      options_(options),
      filter_(model, rig, [&] {
        perception::SelfFilterOptions filter = options.self_filter;
        filter.obstacle_points = options.obstacle_points;
        return filter;
      }()),
      data_(model),
      scratch_(rig.sensors.size()) {
  RequirePositive(options.resolution_m, "monitor: resolution_m");
  for (int a = 0; a < 3; ++a) RequirePositive(options.size_m[a], "monitor: size_m");
  RequireWithinLimit((options.size_m / options.resolution_m).array().ceil().prod(), Limits().grid_cells, "grid_cells",
                     "grid cells", "monitor: a grid of " + FormatNumber(options.size_m.x()) + " × " +
                                       FormatNumber(options.size_m.y()) + " × " + FormatNumber(options.size_m.z()) +
                                       " m at " + FormatNumber(options.resolution_m) + " m");
  RequirePositive(options.fusion.close_range_s, "monitor: close_range_s");
  RequirePositive(options.fusion.max_age_s, "monitor: max_age_s");
  RequirePositive(options.fusion.obstacle_speed_mps, "monitor: obstacle_speed_mps");
  RequirePositive(options.fusion.field_cell_m, "monitor: field_cell_m");
  RequireNonNegative(options.fusion.sphere_horizon_s, "monitor: sphere_horizon_s");
  RequireFinite(options.floor_z_m, "monitor: floor_z_m");
}

kernels::VoxelGrid Monitor::GridAround(const robot::Data& data) const {
  // The base origin: the first URDF link below the omni joints, or the root.
  int base = 0;
  while (base < model_.num_links() && model_.links[base].is_virtual) ++base;
  const double r = options_.resolution_m;
  kernels::VoxelGrid grid;
  grid.resolution_m = r;
  for (int a = 0; a < 3; ++a) grid.dims[a] = static_cast<int>(std::ceil(options_.size_m[a] / r - 1e-9));
  // Origins on multiples of r: cells stay put as the robot drives, and they
  // are OctoMap's leaves (whose keys are centred on multiples of r).
  const Eigen::Vector3d p = data.p_WL[base];
  grid.origin_W << std::round(p.x() / r - 0.5 * grid.dims[0]) * r,
      std::round(p.y() / r - 0.5 * grid.dims[1]) * r, std::round(options_.floor_z_m / r) * r;
  return grid;
}

void Monitor::Step(const std::vector<perception::DepthFrame>& frames, const Eigen::VectorXd& q,
                   double now_s, MonitorResult& out, const std::vector<Eigen::VectorXd>* frame_q) {
  const auto start = Clock::now();
  const int num_sensors = static_cast<int>(rig_.sensors.size());
  VIGIL_DEMAND(static_cast<int>(frames.size()) == num_sensors, "one frame slot per sensor");
  robot::ForwardKinematics(model_, data_, q);
  robot::ComputeSphereCentres(model_, data_);
  robot_.Update(data_);

  auto t = Clock::now();
  const kernels::VoxelGrid grid = GridAround(data_);
  if (!reach_ || reach_->grid().origin_W != grid.origin_W || reach_->grid().dims != grid.dims) {
    reach_ = std::make_unique<ReachabilityGrid>(model_, grid);
  }
  reach_->Update(data_);
  reach_->CloseRange(options_.fusion.close_range_s, close_);
  const std::vector<std::uint8_t>& close = close_;
  out.timings.reachability = MsSince(t);

  out.labelled.resize(num_sensors);
  out.volumes.resize(num_sensors);
  std::vector<double> filter_ms(num_sensors, 0.0), classify_ms(num_sensors, 0.0);
  // Which sensors' frames were taken at another joint state than q: each is
  // filtered and placed with its own (eq. the robot where the frame saw it).
  // (Checked first: comparing vectors of other sizes is undefined.)
  if (frame_q) {
    VIGIL_DEMAND(static_cast<int>(frame_q->size()) == num_sensors, "one frame joint state per sensor");
    for (int s = 0; s < num_sensors; ++s) {
      if ((*frame_q)[s].size() > 0 && ((*frame_q)[s].size() != model_.num_dofs() || !(*frame_q)[s].allFinite())) {
        throw InputError("monitor: sensor '" + rig_.sensors[s].name + "': its frame's joint state is not " +
                         std::to_string(model_.num_dofs()) + " finite values");
      }
    }
  }
  const auto own_q = [&](int s) {
    return frame_q && (*frame_q)[s].size() > 0 && (*frame_q)[s] != q;
  };
  bool per_frame = false;
  for (int s = 0; s < num_sensors; ++s) per_frame |= !frames[s].values.empty() && own_q(s);
  const auto classify = [&](int s) {
    auto ts = Clock::now();
    ClassifyOptions options = options_.classify;
    options.floor_z_m = grid.origin_W.z();  // the grid's lowest face
    if (!std::isfinite(options.floor_plane_z_m)) options.floor_plane_z_m = rig_.floor_z_m;
    ClassifyCells(rig_.sensors[s], frames[s], out.labelled[s], grid, &close, options, scratch_[s], out.volumes[s]);
    classify_ms[s] = MsSince(ts);
  };
  const auto empty = [&](int s) {
    if (!frames[s].values.empty()) return false;
    SensorVolume& volume = out.volumes[s];
    volume.sensor = s;
    volume.stamp_s = -std::numeric_limits<double>::infinity();
    volume.cells.assign(grid.num_cells(), CellClass::kUnseen);
    return true;
  };
  if (!per_frame) {
    // Every frame at q: each sensor's filter and classification in one task.
    tbb::parallel_for(0, num_sensors, [&](int s) {
      if (empty(s)) return;
      const Eigen::Isometry3d X_WS = perception::SensorPose(rig_.sensors[s], data_);
      auto ts = Clock::now();
      filter_.Apply(frames[s], X_WS, robot_, data_, out.labelled[s]);
      filter_ms[s] = MsSince(ts);
      classify(s);
    });
  } else {
    // Frames at their own joint states: the robot's one Embree scene is moved
    // to each in turn for the self-filter (sensors sharing a joint state run
    // together), then every frame is classified in parallel.
    std::vector<int> pending;
    for (int s = 0; s < num_sensors; ++s) {
      if (!empty(s)) pending.push_back(s);
    }
    robot::Data frame_data(model_);
    while (!pending.empty()) {
      const Eigen::VectorXd q_s = own_q(pending.front()) ? (*frame_q)[pending.front()] : q;
      std::vector<int> group, rest;
      for (const int s : pending) ((own_q(s) ? (*frame_q)[s] : q) == q_s ? group : rest).push_back(s);
      robot::ForwardKinematics(model_, frame_data, q_s);
      robot::ComputeSphereCentres(model_, frame_data);
      robot_.Update(frame_data);
      tbb::parallel_for(0, static_cast<int>(group.size()), [&](int g) {
        const int s = group[g];
        const Eigen::Isometry3d X_WS = perception::SensorPose(rig_.sensors[s], frame_data);
        auto ts = Clock::now();
        filter_.Apply(frames[s], X_WS, robot_, frame_data, out.labelled[s]);
        filter_ms[s] = MsSince(ts);
      });
      pending = std::move(rest);
    }
    robot_.Update(data_);  // back at q, as Step leaves it
    tbb::parallel_for(0, num_sensors, [&](int s) {
      if (!frames[s].values.empty()) classify(s);
    });
  }
  // Sensors run concurrently: report the summed work of each stage.
  out.timings.self_filter = 0;
  out.timings.classification = 0;
  for (int s = 0; s < num_sensors; ++s) {
    out.timings.self_filter += filter_ms[s];
    out.timings.classification += classify_ms[s];
  }

  t = Clock::now();
  Fuse(out.volumes, *reach_, model_, data_, now_s, options_.fusion, field_, out.map, &close);
  out.timings.fusion = MsSince(t);

  t = Clock::now();
  // The controller's obstacle spheres: the cells the fusion flags
  // (FusionOptions::spheres), in index order. A cell whose six neighbours
  // are all spheres with T_A = t, as it is, adds nothing: any point outside
  // their boxes is nearer to one of them, so no nearest pair changes
  // (robot sphere centres lie in kRobot cells).
  const bool evidence_only = options_.fusion.spheres == ObstacleSpheres::kEvidence;
  // One pass over z slabs, each listing its spheres in index order; then
  // the slabs' lists end to end. Per row, which cells are listed (flagged
  // and not interior) is a loop of byte ANDs that the compiler vectorises;
  // the listing then skips the row's empty 8-byte words (most of a row: at
  // 5 cm about 52 000 of 720 000 cells are listed, and 540 000 flagged
  // cells are interior). The lists keep their storage from step to step.
  const int nz = grid.dims[2];
  slab_spheres_.resize(nz);
  tbb::parallel_for(0, nz, [&](int k) {
    std::vector<ObstacleSphere>& list = slab_spheres_[k];
    list.clear();
    // Locals: read through the lambda's captures, which byte stores may
    // alias, they keep the loops below from vectorising.
    const int nx = grid.dims[0], ny = grid.dims[1];
    const std::int64_t slab = static_cast<std::int64_t>(nx) * ny;
    const std::uint8_t* const flags = out.map.sphere_flags.data();
    // Padded to whole words (zero past nx).
    const int words = (nx + 7) / 8;
    std::vector<std::uint8_t> row(8 * static_cast<size_t>(words), 0);
    std::uint8_t* __restrict keep = row.data();
    const bool inner_k = k > 0 && k + 1 < nz;
    for (int j = 0; j < ny; ++j) {
      const std::int64_t first = grid.Index(0, j, k);
      const std::uint8_t* __restrict e = flags + first;
      if (inner_k && j > 0 && j + 1 < ny && nx > 2) {
        const std::uint8_t* __restrict below = e - nx;
        const std::uint8_t* __restrict above = e + nx;
        const std::uint8_t* __restrict down = e - slab;
        const std::uint8_t* __restrict up = e + slab;
        keep[0] = e[0] & 1;
        keep[nx - 1] = e[nx - 1] & 1;
        for (int i = 1; i + 1 < nx; ++i) {
          const unsigned interior = e[i] & e[i - 1] & e[i + 1] & below[i] & above[i] & down[i] & up[i] & 2u;
          keep[i] = static_cast<std::uint8_t>(e[i] & ((interior >> 1) ^ 1u));
        }
      } else {
        for (int i = 0; i < nx; ++i) keep[i] = e[i] & 1;
      }
      for (int w = 0; w < words; ++w) {
        std::uint64_t word;
        std::memcpy(&word, keep + 8 * w, 8);
        if (word == 0) continue;
        for (int i = 8 * w; i < 8 * w + 8; ++i) {
          if (!keep[i]) continue;
          list.push_back({grid.Centre(i, j, k), reach_->time(i, j, k),
                          evidence_only ? 0.0f : out.map.arrival_s[first + i]});
        }
      }
    }
  });
  std::vector<ObstacleSphere> spheres;
  {
    size_t total = 0;
    for (const std::vector<ObstacleSphere>& list : slab_spheres_) total += list.size();
    spheres.reserve(total);
    for (const std::vector<ObstacleSphere>& list : slab_spheres_) spheres.insert(spheres.end(), list.begin(), list.end());
  }
  const double r_o = 0.5 * std::sqrt(3.0) * grid.resolution_m;  // Section IV-C: r_O = (√3/2)·r
  // Free cells whose T_A lies beyond the sphere horizon have no sphere.
  const double horizon_s = evidence_only ? std::numeric_limits<double>::infinity() : options_.fusion.sphere_horizon_s;
  out.nearest = std::make_shared<const NearestObstacles>(std::move(spheres), r_o, 4 * grid.resolution_m, horizon_s);
  out.timings.spheres = MsSince(t);

  t = Clock::now();
  out.pairs = out.nearest->PerSphere(model_, data_);
  out.link_pairs = LinkPairsOf(model_, out.pairs);  // PerLink, without searching again
  out.timings.nearest_pairs = MsSince(t);
  out.timings.total = MsSince(start);
}

std::vector<std::int64_t> ObstacleCellsInRobotSpheres(const ObstacleMap& map, const robot::Model& model,
                                                      const robot::Data& data) {
  const kernels::VoxelGrid& grid = map.grid;
  std::vector<std::int64_t> cells;
  for (int s = 0; s < model.num_spheres(); ++s) {
    const Eigen::Vector3d c = data.p_WS.col(s);
    const double r = model.spheres[s].radius;
    std::array<int, 3> lo, hi;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max(0, grid.Coordinate(c[a] - r, a));
      hi[a] = std::min(grid.dims[a] - 1, grid.Coordinate(c[a] + r, a));
    }
    for (int k = lo[2]; k <= hi[2]; ++k) {
      for (int j = lo[1]; j <= hi[1]; ++j) {
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const std::int64_t index = grid.Index(i, j, k);
          if (map.states[index] != CellState::kObstacle) continue;
          const Eigen::Vector3d box_lo = grid.origin_W + grid.resolution_m * Eigen::Vector3d(i, j, k);
          const Eigen::Vector3d nearest =
              c.cwiseMax(box_lo).cwiseMin(box_lo + Eigen::Vector3d::Constant(grid.resolution_m));
          if ((nearest - c).norm() < r) cells.push_back(index);
        }
      }
    }
  }
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  return cells;
}

}  // namespace vigil::fusion
