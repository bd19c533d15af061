#include "perception/simulator.h"

#include <cmath>
#include <random>

#include <tbb/parallel_for.h>

#include "perception/ray_tiles.h"

namespace vigil::perception {

namespace {

// SplitMix64: decorrelates the seeds of neighbouring tiles.
std::uint64_t Mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

SimulatedFrame SimulateFrame(const SensorRig& rig, int s, const Eigen::Isometry3d& X_WS,
                             const WorldScene& world, const raycast::RobotScene& robot,
                             double stamp_s, std::uint64_t frame_index,
                             const SimulationOptions& options) {
  const Sensor& sensor = rig.sensors[s];
  SimulatedFrame out;
  out.frame.sensor = s;
  out.frame.stamp_s = stamp_s;
  out.frame.width = sensor.width();
  out.frame.height = sensor.height();
  const int n = sensor.num_rays();
  out.frame.values.assign(n, kNoReturn);
  out.truth.assign(n, kTruthNothing);
  out.true_values.assign(n, kNoReturn);

  const RayTiles tiles(sensor);
  const Eigen::Isometry3f X = X_WS.cast<float>();
  const std::uint64_t stream = Mix(Mix(Mix(options.seed) ^ frame_index) ^ static_cast<std::uint64_t>(s));
  tbb::parallel_for(0, tiles.num_tiles(), [&](int tile) {
    int rays[16];
    const int count = tiles.Rays(tile, rays);
    float t_far[16];
    std::fill(t_far, t_far + 16, static_cast<float>(sensor.max_range * 1.5));
    raycast::RayHitPacket16 world_hits, robot_hits;
    tiles.FillPacket(X, rays, count, t_far, world_hits);
    robot_hits = world_hits;
    world.scene().Intersect16(world_hits);
    robot.scene().Intersect16(robot_hits);

    std::mt19937_64 rng(Mix(stream ^ static_cast<std::uint64_t>(tile)));
    std::normal_distribution<float> gauss(0.0f, 1.0f);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    for (int lane = 0; lane < count; ++lane) {
      const bool hit_world = world_hits.geom_id[lane] != raycast::kNoHit;
      const bool hit_robot = robot_hits.geom_id[lane] != raycast::kNoHit;
      if (!hit_world && !hit_robot) continue;
      const bool robot_first =
          hit_robot && (!hit_world || robot_hits.tfar[lane] <= world_hits.tfar[lane]);
      const float value = robot_first ? robot_hits.tfar[lane] : world_hits.tfar[lane];
      const int i = rays[lane];
      out.truth[i] = robot_first ? kTruthRobot : world.ObjectOfGeometry(world_hits.geom_id[lane]);
      // A surface inside min_range is reported at its value: the sensor is
      // blocked (as a scanner or a ToF camera reports a too-near target).
      if (!sensor.IsReturn(value) && !sensor.IsBlocked(value)) continue;
      out.true_values[i] = value;
      float measured = value;
      if (options.noise) {
        if (uniform(rng) < sensor.noise.dropout) continue;
        measured += static_cast<float>(sensor.noise.Sigma(value)) * gauss(rng);
      }
      if (sensor.IsReturn(measured) || sensor.IsBlocked(measured)) out.frame.values[i] = measured;
    }
  });
  return out;
}

}  // namespace vigil::perception
