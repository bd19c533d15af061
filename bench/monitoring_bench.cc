#include "bench/monitoring_bench.h"

#include <octomap/OcTree.h>
#include <tbb/global_control.h>

#include "fusion/monitor.h"
#include "perception/world_truth.h"

namespace vigil::bench {

namespace {

// The reference: per sensor, OctoMap key rays from the sensor to each
// obstacle return (free), the return's key (occupied), and the ray continued
// to max_range (occluded); fused as Vigil fuses. Returns the obstacle count.
long ReferencePipeline(const perception::SensorRig& rig, const fusion::MonitorResult& result,
                       const kernels::VoxelGrid& grid) {
  octomap::OcTree tree(grid.resolution_m);  // only for its key arithmetic
  const int n = static_cast<int>(result.labelled.size());
  std::vector<octomap::KeySet> free(n), blocked(n);
  octomap::KeyRay ray;
  for (int s = 0; s < n; ++s) {
    const perception::LabelledFrame& frame = result.labelled[s];
    const Eigen::Vector3d o = frame.X_WS.translation();
    const octomap::point3d origin(o.x(), o.y(), o.z());
    const double max_range = rig.sensors[s].max_range;
    for (const Eigen::Vector3f& p : frame.obstacle_points_W) {
      const octomap::point3d end(p.x(), p.y(), p.z());
      if (tree.computeRayKeys(origin, end, ray)) free[s].insert(ray.begin(), ray.end());
      octomap::OcTreeKey key;
      if (tree.coordToKeyChecked(end, key)) blocked[s].insert(key);
      const octomap::point3d far = origin + (end - origin).normalized() * static_cast<float>(max_range);
      if (tree.computeRayKeys(end, far, ray)) blocked[s].insert(ray.begin(), ray.end());
    }
  }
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
