#include "bench/selffilter_bench.h"

#include <atomic>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "perception/ray_tiles.h"
#include "perception/self_filter.h"

namespace vigil::bench {

Report RunSelfFilterBench(const SelfFilterBenchOptions& options) {
  const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, options.source.threads);
  SimulatedFrameSet set(options.source);
  const robot::Model& model = set.model;
  const perception::SensorRig& rig = set.rig;
  raycast::RobotScene& robot_scene = *set.robot;
  const robot::Data& data = set.data;
  const std::vector<perception::DepthFrame>& frames = set.frames;
  const std::vector<Eigen::Isometry3d>& poses = set.poses;
  const int num_sensors = static_cast<int>(rig.sensors.size());
  const long total_rays = set.rays;

  const perception::SelfFilter filter(model, rig);
  std::vector<perception::LabelledFrame> labelled(num_sensors);
  const int n = options.iterations;
  const int warmup = std::max(1, n / 10);
  Report report;
  report.benchmark = "selffilter";
  report.results.push_back(TimeEach("selffilter_frame_set", "ms", warmup, n, [&](int) {
    tbb::parallel_for(0, num_sensors, [&](int s) {
      filter.Apply(frames[s], poses[s], robot_scene, data, labelled[s]);
    });
  }));
  long cast = 0, edge = 0;
  for (const auto& l : labelled) cast += l.num_robot_rays_cast, edge += l.num_edge_rays;

  // The edge test's cost (SelfFilterOptions::edge_margin_px): the same
  // frames with it off, interleaved in time with the default above.
  perception::SelfFilterOptions rays_only;
  rays_only.edge_margin_px = 0;
  const perception::SelfFilter filter_rays_only(model, rig, rays_only);
  report.results.push_back(TimeEach("selffilter_frame_set_without_edge_test", "ms", warmup, n, [&](int) {
    tbb::parallel_for(0, num_sensors, [&](int s) {
      filter_rays_only.Apply(frames[s], poses[s], robot_scene, data, labelled[s]);
    });
  }));
  report.AddRatio("selffilter_frame_set", "selffilter_frame_set_without_edge_test");

  report.results.push_back(TimeEach("robot_scene_update", "ms", warmup, n, [&](int) {
    robot_scene.Update(data);
  }));

  // The ceiling: every ray of the frame set, 16 at a time, straight into
  // Embree, nothing else.
  std::vector<perception::RayTiles> tiles;
  for (const auto& sensor : rig.sensors) tiles.emplace_back(sensor);
  std::atomic<long> hits{0};
  report.results.push_back(TimeEach("raw_packet_loop", "ms", warmup, n, [&](int) {
    tbb::parallel_for(0, num_sensors, [&](int s) {
      const Eigen::Isometry3f X = poses[s].cast<float>();
      float t_far[16];
      std::fill(t_far, t_far + 16, static_cast<float>(rig.sensors[s].max_range));
      tbb::parallel_for(0, tiles[s].num_tiles(), [&](int tile) {
        int rays[16];
        const int count = tiles[s].Rays(tile, rays);
        raycast::RayHitPacket16 packet;
        tiles[s].FillPacket(X, rays, count, t_far, packet);
        robot_scene.scene().Intersect16(packet);
        int h = 0;
        for (int lane = 0; lane < count; ++lane) h += packet.geom_id[lane] != raycast::kNoHit;
        hits.fetch_add(h, std::memory_order_relaxed);
      });
    });
  }));
  report.AddRatio("selffilter_frame_set", "raw_packet_loop");

  const double filter_ms = report.Find("selffilter_frame_set").median;
  const double raw_ms = report.Find("raw_packet_loop").median;
  const double filter_cast_mrays = cast / (filter_ms * 1e3);
  const double raw_mrays = total_rays / (raw_ms * 1e3);
  report.metrics.push_back({"rays_per_frame_set", static_cast<double>(total_rays)});
  report.metrics.push_back({"robot_rays_cast_per_frame_set", static_cast<double>(cast)});
  report.metrics.push_back({"edge_rays_per_frame_set", static_cast<double>(edge)});
  report.metrics.push_back({"selffilter_effective_mrays_per_s", total_rays / (filter_ms * 1e3)});
  report.metrics.push_back({"selffilter_cast_mrays_per_s", filter_cast_mrays});
  report.metrics.push_back({"raw_packet_mrays_per_s", raw_mrays});
  report.metrics.push_back({"threads", static_cast<double>(options.source.threads)});
  report.ratios.push_back({"selffilter_cast_mrays_per_s", "raw_packet_mrays_per_s", filter_cast_mrays / raw_mrays});
  return report;
}

}  // namespace vigil::bench
