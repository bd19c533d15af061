#pragma once
/// @file
/// `vigil audit`: the monitoring on simulated frames of a world, with
/// faults injected, checked cell by cell against the world's exact geometry
/// (perception/world_truth.h). This is how a user validates a sensor
/// placement, and the acceptance check of the monitoring's safety claim:
/// no cell that holds an obstacle is free, and none inside the close range
/// is hidden from the controller.
///
/// Per step t = t0 + k·Ts the robot stands at q (its base moving at
/// base_velocity), every sensor renders the world at its frame's stamp
/// t − latency (sensors mounted on the robot from the robot's pose then),
/// faults are applied, and Monitor::Step runs at t with the joint state at
/// t. Truth: every world object but planes (the floor) at time t.
///  - false_free_cells: cells meeting a true obstacle that are kFree (proven
///    free now, whatever their T_A);
///  - invisible_obstacle_cells: cells inside the close range meeting a true
///    obstacle that give the controller no obstacle sphere: kRobot cells,
///    free cells whose T_A lies beyond the horizon, and (with
///    ObstacleSpheres::kEvidence) unknown and every free cell. A cell left
///    out as the interior of a block of T_A = t cells counts as visible: its
///    neighbours stand for it (fusion/monitor.cc);
///  - true_obstacle_cells, reported_obstacle_cells (kObstacle);
///  - coverage: monitored cells that ≥ 1 and ≥ 2 sensors see free or occupied.
/// Every count is the worst (largest; coverage: smallest) over the steps.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fusion/monitor.h"
#include "perception/sensor.h"
#include "perception/world.h"
#include "robot/model.h"

namespace vigil::pipeline {

struct AuditOptions {
  fusion::MonitorOptions monitor;  ///< resolution, grid, fusion, spheres.
  int steps = 10;
  double t0_s = 0.0;       ///< The world's time at the first step.
  double Ts_s = 0.1;       ///< Between steps.
  Eigen::VectorXd q;       ///< Joint state at t0 (empty: the model's home).
  /// Platform velocity in the world frame [m/s] (x, y): the base joints
  /// move by it each step (a robot driving past the world).
  Eigen::Vector2d base_velocity_mps = Eigen::Vector2d::Zero();
  double base_yaw_rate_rps = 0.0;  ///< And turns at this rate [rad/s].
  /// Covered sensors: the fraction of rows (from the top) without a return.
  std::map<std::string, double> blind;
  /// Sensors that send nothing from this world time on.
  std::map<std::string, double> stale_after_s;
  double latency_s = 0.0;  ///< Frames are this much older than the joint state.
  /// Place every frame with the joint state at the step's time instead of
  /// its stamp (the wrong rule, to show what it costs; tests).
  bool place_at_step_time = false;
  double dropout = 0.0;    ///< Extra probability that a ray loses its return.
  bool noise = true;
  std::uint64_t seed = 1;
  std::filesystem::path out;  ///< If set: DIR/coverage.ot and DIR/map.ot of the last step.
};

struct AuditResult {
  long false_free_cells = 0;
  long invisible_obstacle_cells = 0;
  long true_obstacle_cells = 0;
  long reported_obstacle_cells = 0;
  long monitored_cells = 0;
  long covered_once = 0, covered_twice = 0;  ///< Cells seen by ≥ 1, ≥ 2 sensors.
  std::vector<std::string> blinded_sensors;  ///< Blinded on any step.
  int steps = 0;
  /// Where the worst false-free or invisible cell was (world, m), for the message.
  std::vector<Eigen::Vector3d> failures_W;
};

/// Runs the audit (file comment).
/// @throws InputError for a blind or stale sensor the rig does not have.
AuditResult RunAudit(const robot::Model& model, const perception::SensorRig& rig, const perception::World& world,
                     const AuditOptions& options);

}  // namespace vigil::pipeline
