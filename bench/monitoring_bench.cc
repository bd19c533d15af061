#include "bench/monitoring_bench.h"

#include <octomap/OcTree.h>
#include <tbb/parallel_for.h>
#include <tbb/global_control.h>

#include "fusion/monitor.h"
#include "perception/world_truth.h"

namespace vigil::bench {

namespace {

// Clips the segment a → b to the box [lo, hi] (slab method); false when it
// misses the box.
bool ClipSegment(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Eigen::Vector3d& a, Eigen::Vector3d& b) {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector3d d = b - a;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (a[k] < lo[k] || a[k] > hi[k]) return false;
      continue;
    }
    double u0 = (lo[k] - a[k]) / d[k], u1 = (hi[k] - a[k]) / d[k];
    if (u0 > u1) std::swap(u0, u1);
    t0 = std::max(t0, u0);
    t1 = std::min(t1, u1);
    if (t0 > t1) return false;
  }
  const Eigen::Vector3d a0 = a;
  a = a0 + t0 * d;
  b = a0 + t1 * d;
  return true;
}

// The reference, built as OctoMap's users build it: per sensor, one key ray
// per end cell (insertPointCloud's discretize), rays clipped to the grid,
// the end cell occupied and the ray continued past it to the grid's
// boundary as occluded; the sensors in parallel on the same threads as
// Vigil; then a cell is obstacle when some sensor blocks it and no other
// sensor's rays pass through it. It does less than Vigil: no noise margin,
// no rays without a return or inside min_range, no robot occlusion, no
// planar-scan rule, no time (T_A), no close range; it reuses Vigil's
// self-filtered obstacle returns. Returns the obstacle cells in the grid.
long ReferencePipeline(const perception::SensorRig& rig, const fusion::MonitorResult& result,
                       const kernels::VoxelGrid& grid) {
  const int n = static_cast<int>(result.labelled.size());
  const double r = grid.resolution_m;
  const Eigen::Vector3d lo = grid.origin_W;
  const Eigen::Vector3d hi = lo + r * Eigen::Vector3d(grid.dims[0], grid.dims[1], grid.dims[2]);
  // Slightly inside, so that clipped end points fall in boundary cells.
  const Eigen::Vector3d lo_in = lo + Eigen::Vector3d::Constant(1e-6), hi_in = hi - Eigen::Vector3d::Constant(1e-6);
  std::vector<octomap::KeySet> free(n), blocked(n);
  tbb::parallel_for(0, n, [&](int s) {
    octomap::OcTree tree(r);  // only for its key arithmetic
    const perception::LabelledFrame& frame = result.labelled[s];
    const Eigen::Vector3d o = frame.X_WS.translation();
    octomap::KeySet ends;
    for (const Eigen::Vector3f& p : frame.obstacle_points_W) {
      octomap::OcTreeKey key;
      if (tree.coordToKeyChecked(octomap::point3d(p.x(), p.y(), p.z()), key)) ends.insert(key);
    }
    (void)rig;
    octomap::KeyRay ray;
    for (const octomap::OcTreeKey& key : ends) {
      const octomap::point3d e = tree.keyToCoord(key);
      const Eigen::Vector3d end(e.x(), e.y(), e.z());
      Eigen::Vector3d a = o, b = end;
      if (ClipSegment(lo_in, hi_in, a, b) &&
          tree.computeRayKeys(octomap::point3d(a.x(), a.y(), a.z()), octomap::point3d(b.x(), b.y(), b.z()), ray)) {
        free[s].insert(ray.begin(), ray.end());
      }
      // The end cell and the ray past it, to the grid's boundary.
      const Eigen::Vector3d beyond = end + (end - o).normalized() * (hi - lo).norm();
      Eigen::Vector3d c = end, d = beyond;
      if (ClipSegment(lo_in, hi_in, c, d)) {
        blocked[s].insert(key);
        if (tree.computeRayKeys(octomap::point3d(c.x(), c.y(), c.z()), octomap::point3d(d.x(), d.y(), d.z()), ray)) {
          blocked[s].insert(ray.begin(), ray.end());
        }
      }
    }
  });
  octomap::OcTree tree(r);
  octomap::KeySet obstacle;
  for (int s = 0; s < n; ++s) {
    for (const octomap::OcTreeKey& key : blocked[s]) {
      bool cleared = false;
      for (int other = 0; other < n && !cleared; ++other) cleared = other != s && free[other].count(key);
      if (!cleared) obstacle.insert(key);
    }
  }
  long inside = 0;
  for (const octomap::OcTreeKey& key : obstacle) {
    const octomap::point3d p = tree.keyToCoord(key);
    inside += grid.Contains(grid.Coordinate(p.x(), 0), grid.Coordinate(p.y(), 1), grid.Coordinate(p.z(), 2));
  }
  return inside;
}

}  // namespace

Report RunMonitoringBench(const MonitoringBenchOptions& options) {
  const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, options.source.threads);
  SimulatedFrameSet set(options.source);
  const robot::Model& model = set.model;
  const perception::SensorRig& rig = set.rig;
  const perception::World& world = set.world;

  Report report;
  report.benchmark = "monitoring";
  for (const double resolution : {0.10, 0.05}) {
    const std::string tag = resolution > 0.07 ? "10cm_" : "5cm_";
    fusion::MonitorOptions monitor_options;
    monitor_options.resolution_m = resolution;
    monitor_options.size_m << 6, 6, 2.5;
    fusion::Monitor monitor(model, rig, *set.robot, monitor_options);
    fusion::MonitorResult result;
    std::map<std::string, std::vector<double>> samples;
    for (int i = 0; i < options.iterations + 3; ++i) {
      monitor.Step(set.frames, model.home, options.source.time_s, result);
      if (i < 3) continue;  // warm-up
      for (const auto& [stage, ms] : result.timings.Named()) samples[stage].push_back(ms);
    }
    for (const auto& [stage, unused] : result.timings.Named()) {
      const std::string name = std::string(stage) == "total" ? "end_to_end" : stage;
      report.results.push_back(Summarise(tag + name, "ms", samples[stage]));
    }
    // The reference casts rays to the obstacle returns: list them (untimed).
    for (size_t s = 0; s < result.labelled.size(); ++s) {
      perception::ListObstacleReturns(rig.sensors[s], set.frames[s], result.labelled[s]);
    }
    report.results.push_back(TimeEach(tag + "reference_octomap_rays", "ms", 0, options.reference_iterations,
                                      [&](int) { ReferencePipeline(rig, result, result.map.grid); }));
    report.AddRatio(tag + "end_to_end", tag + "reference_octomap_rays");

    // Conservativeness against the world's true geometry.
    const kernels::VoxelGrid& grid = result.map.grid;
    long false_free = 0, truth = 0;
    const std::vector<std::uint8_t> true_cell = perception::TrueObstacleCells(grid, world, options.source.time_s);
    for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
      if (!true_cell[c] || result.map.states[c] == fusion::CellState::kOutside) continue;
      ++truth;
      false_free += result.map.states[c] == fusion::CellState::kFree;
    }
    const long reported = result.map.Count(fusion::CellState::kObstacle);
    report.metrics.push_back({tag + "false_free_cells", static_cast<double>(false_free)});
    report.metrics.push_back({tag + "true_obstacle_cells", static_cast<double>(truth)});
    report.metrics.push_back({tag + "reported_obstacle_cells", static_cast<double>(reported)});
    report.metrics.push_back({tag + "reported_over_true", truth ? static_cast<double>(reported) / truth : 0.0});
    report.metrics.push_back({tag + "reference_obstacle_cells",
                              static_cast<double>(ReferencePipeline(rig, result, grid))});
    report.metrics.push_back({tag + "grid_cells", static_cast<double>(grid.num_cells())});
  }
  report.metrics.push_back({"threads", static_cast<double>(options.source.threads)});
  return report;
}

}  // namespace vigil::bench
