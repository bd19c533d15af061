#include "pipeline/audit.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "fusion/octree_export.h"
#include "perception/simulator.h"
#include "perception/world_truth.h"
#include "raycast/robot_scene.h"
#include "raycast/scene.h"
#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/kinematics.h"

namespace vigil::pipeline {

namespace {

// Whether the controller gets a sphere for cell c (the fusion's flags;
// rule; interior cells count as visible, see audit.h).
bool Visible(const fusion::ObstacleMap& map, std::int64_t c) {
  return (map.sphere_flags[c] & fusion::ObstacleMap::kSphere) != 0;
}

int SensorIndex(const perception::SensorRig& rig, const std::string& name, const char* option) {
  const int s = rig.Find(name);
  if (s < 0) throw InputError(std::string(option) + ": the rig has no sensor '" + name + "'");
  return s;
}

}  // namespace

AuditResult RunAudit(const robot::Model& model, const perception::SensorRig& rig, const perception::World& world,
                     const AuditOptions& options) {
  if (options.steps < 1) throw InputError("audit: --steps must be at least 1");
  if (!(options.Ts_s > 0) || !std::isfinite(options.Ts_s)) throw InputError("audit: the step must be positive");
  if (!(options.latency_s >= 0) || !std::isfinite(options.latency_s)) {
    throw InputError("audit: --latency must be a finite number >= 0");
  }
  if (!(options.dropout >= 0 && options.dropout <= 1)) throw InputError("audit: --dropout is a probability in [0, 1]");
  const int num_sensors = static_cast<int>(rig.sensors.size());
  std::vector<double> blind(num_sensors, 0.0), stale_after(num_sensors, std::numeric_limits<double>::infinity());
  for (const auto& [name, fraction] : options.blind) {
    if (!(fraction > 0 && fraction <= 1)) throw InputError("--blind " + name + ": the fraction is in (0, 1]");
    blind[SensorIndex(rig, name, "--blind")] = fraction;
  }
  for (const auto& [name, t] : options.stale_after_s) {
    if (!std::isfinite(t)) throw InputError("--stale " + name + ": the time must be finite");
    stale_after[SensorIndex(rig, name, "--stale")] = t;
  }
  Eigen::VectorXd q0 = options.q.size() ? options.q : model.home;
  if (q0.size() != model.num_dofs() || !q0.allFinite()) {
    throw InputError("audit: the joint state needs " + std::to_string(model.num_dofs()) + " finite values");
  }
  // The base's x and y joints, which base_velocity moves (omni bases).
  int base_x = -1, base_y = -1, base_yaw = -1;
  for (int d = 0; d < model.num_dofs(); ++d) {
    if (model.dofs[d].name.find("base_x") != std::string::npos) base_x = d;
    if (model.dofs[d].name.find("base_y") != std::string::npos) base_y = d;
    if (model.dofs[d].name.find("base_yaw") != std::string::npos) base_yaw = d;
  }
  if ((!options.base_velocity_mps.isZero() || options.base_yaw_rate_rps != 0) &&
      (base_x < 0 || base_y < 0 || base_yaw < 0)) {
    throw InputError("audit: --base-velocity needs a robot with base_x, base_y and base_yaw joints");
  }
  const auto q_at = [&](double t) {
    Eigen::VectorXd q = q0;
    if (base_x >= 0 && base_y >= 0 && base_yaw >= 0) {
      q[base_x] += options.base_velocity_mps.x() * (t - options.t0_s);
      q[base_y] += options.base_velocity_mps.y() * (t - options.t0_s);
      q[base_yaw] += options.base_yaw_rate_rps * (t - options.t0_s);
    }
    return q;
  };

  const raycast::Device device;
  raycast::RobotScene monitor_robot(device, model);  // the monitor moves it to the joint state
  raycast::RobotScene render_robot(device, model);   // the robot as the sensors saw it
  perception::WorldScene scene(device, world);
  fusion::Monitor monitor(model, rig, monitor_robot, options.monitor);
  fusion::MonitorResult result;
  robot::Data data(model);
  perception::SimulationOptions sim;
  sim.noise = options.noise;
  sim.seed = options.seed;
  std::mt19937_64 rng(options.seed * 7919 + 13);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);

  AuditResult audit;
  audit.covered_once = audit.covered_twice = std::numeric_limits<long>::max();
  std::vector<std::uint8_t> seen;
  for (int step = 0; step < options.steps; ++step) {
    const double t = options.t0_s + step * options.Ts_s;
    const double stamp = t - options.latency_s;
    scene.SetTime(stamp);
    robot::ForwardKinematics(model, data, q_at(stamp));
    render_robot.Update(data);
    std::vector<perception::DepthFrame> frames(num_sensors);
    for (int s = 0; s < num_sensors; ++s) {
      frames[s].sensor = s;
      if (stamp >= stale_after[s]) continue;  // silent: no frame
      frames[s] = perception::SimulateFrame(rig, s, perception::SensorPose(rig.sensors[s], data), scene,
                                            render_robot, stamp, static_cast<std::uint64_t>(step), sim)
                      .frame;
      perception::DepthFrame& f = frames[s];
      const int covered_rows = static_cast<int>(std::ceil(blind[s] * f.height));
      for (int i = 0; i < covered_rows * f.width; ++i) f.values[i] = perception::kNoReturn;
      if (options.dropout > 0) {
        for (float& v : f.values) {
          if (unit(rng) < options.dropout) v = perception::kNoReturn;
        }
      }
    }
    scene.SetTime(t);
    // Each frame placed with the joint state at its stamp (the monitor's
    // stamp rule), unless the audit is told to check the wrong placement.
    const std::vector<Eigen::VectorXd> frame_q(num_sensors, options.place_at_step_time ? Eigen::VectorXd()
                                                                                       : q_at(stamp));
    monitor.Step(frames, q_at(t), t, result, &frame_q);
    const fusion::ObstacleMap& map = result.map;
    const kernels::VoxelGrid& grid = map.grid;
    ++audit.steps;
    for (const int s : map.blinded_sensors) {
      if (std::find(audit.blinded_sensors.begin(), audit.blinded_sensors.end(), rig.sensors[s].name) ==
          audit.blinded_sensors.end()) {
        audit.blinded_sensors.push_back(rig.sensors[s].name);
      }
    }
    long false_free = 0, invisible = 0, truth = 0;
    std::vector<Eigen::Vector3d> failures;
    const std::vector<std::uint8_t> hit = perception::TrueObstacleCells(grid, world, t);
    for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
      if (!hit[c]) continue;
      const bool monitored = map.states[c] != fusion::CellState::kOutside;
      truth += monitored;
      if (map.states[c] == fusion::CellState::kFree) {
        ++false_free;
        failures.push_back(grid.Centre(c));
      }
      if (monitored && !Visible(map, c)) {
        ++invisible;
        if (map.states[c] != fusion::CellState::kFree) failures.push_back(grid.Centre(c));
      }
    }
    // Coverage over the monitored cells.
    seen.assign(grid.num_cells(), 0);
    for (const fusion::SensorVolume& v : result.volumes) {
      if (v.cells.size() != seen.size()) continue;
      for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
        seen[c] += v.cells[c] == fusion::CellClass::kFree || v.cells[c] == fusion::CellClass::kOccupied;
      }
    }
    long monitored = 0, once = 0, twice = 0;
    for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
      if (map.states[c] == fusion::CellState::kOutside) continue;
      ++monitored;
      once += seen[c] >= 1;
      twice += seen[c] >= 2;
    }
    if (false_free + invisible > audit.false_free_cells + audit.invisible_obstacle_cells) audit.failures_W = failures;
    audit.false_free_cells = std::max(audit.false_free_cells, false_free);
    audit.invisible_obstacle_cells = std::max(audit.invisible_obstacle_cells, invisible);
    audit.true_obstacle_cells = std::max(audit.true_obstacle_cells, truth);
    audit.reported_obstacle_cells = std::max(audit.reported_obstacle_cells, map.Count(fusion::CellState::kObstacle));
    audit.monitored_cells = std::max(audit.monitored_cells, monitored);
    audit.covered_once = std::min(audit.covered_once, once);
    audit.covered_twice = std::min(audit.covered_twice, twice);
  }
  if (!options.out.empty()) {
    RequireOutputFolder(options.out, "--out");
    std::vector<std::uint8_t> coverage(seen.size(), fusion::kNotMonitored);
    for (size_t c = 0; c < seen.size(); ++c) {
      if (result.map.states[c] != fusion::CellState::kOutside) coverage[c] = seen[c];
    }
    fusion::WriteCoverageOctree(result.map.grid, coverage, options.out / "coverage.ot");
    fusion::WriteOctree(result.map, options.out / "map.ot");
  }
  return audit;
}

}  // namespace vigil::pipeline
