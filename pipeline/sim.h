#pragma once
/// @file
/// `vigil sim`: the closed loop of the paper's Section V in simulation. The
/// robot is integrated kinematically (q += Ts·v, as in the paper); the
/// rig's sensors render the world (perception/simulator.h, with the noise
/// model); the whole pipeline (pipeline.h) perceives and controls. Every
/// step is judged against the world's true geometry, not the map.
///
/// Scenario YAML (data/scenarios/README.md): robot, rig, world, controller,
/// duration, seed, noise, monitor resolution, and the end-effector
/// reference as waypoints (offsets from the home pose, linear in time) plus
/// an optional sine wave. A `random:` block replaces the world by a seeded
/// random layout (boxes beside the path and a person crossing it).

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "control/controller_config.h"
#include "fusion/monitor.h"
#include "perception/world.h"

namespace vigil::pipeline {

struct ReferenceWaypoint {
  double t_s = 0.0;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  ///< From the home end-effector position, world.
};

struct RandomLayout {
  bool enabled = false;
  int boxes = 6;      ///< Boxes beside the path.
  bool person = true;  ///< A person who crosses the path.
};

struct Scenario {
  std::string name;
  std::filesystem::path file;
  std::filesystem::path robot, rig, world, controller;
  double duration_s = 20.0;
  std::uint64_t seed = 1;
  bool noise = true;
  double resolution_m = 0.1;
  /// The monitored grid starts this high above the floor [m]: the floor's
  /// own measurements would otherwise be obstacles under the platform.
  double floor_clearance_m = 0.1;
  /// Which cells the controller gets as obstacle spheres (MonitorOptions::
  /// spheres): "arrival" (unknown space too) or "evidence" (the default
  /// here: the shipped rig does not see the platform's surroundings, so
  /// with "arrival" the robot would not move; see the README).
  std::string obstacle_spheres = "evidence";
  std::vector<ReferenceWaypoint> reference;
  Eigen::Vector3d wave_amplitude_m = Eigen::Vector3d::Zero();
  double wave_period_s = 10.0;
  RandomLayout random;
  bool remove_people = false;      ///< Runs the world without its people (Fig. 8's comparison).
  std::string obstacle_selection;  ///< Overrides the controller file's (case1 … case4); empty: keep.

  /// The end-effector reference at time t for a robot whose home pose is y0.
  Eigen::Matrix<double, 7, 1> Reference(const Eigen::Matrix<double, 7, 1>& y0, double t_s) const;
};

/// @throws InputError "<file>:<line>: <field>: <problem>".
Scenario LoadScenario(const std::filesystem::path& file);

/// A reference file for `vigil replay`: `waypoints:` and optional `wave:`
/// as in a scenario's `reference:` (offsets from the end-effector pose at
/// the recording's start). Returns a Scenario holding only the reference.
Scenario LoadReference(const std::filesystem::path& file);

/// The seeded random world of a `random:` scenario (floor, boxes beside the
/// reference path, a person crossing it) for run `run` of the set.
perception::World RandomWorld(const Scenario& scenario, const Eigen::Vector3d& ee_home, int run);

struct SimOptions {
  std::filesystem::path out;  ///< Folder for metrics.csv and summary.json (created).
  std::string controller_override;  ///< A controller YAML instead of the scenario's.
  /// Changes the loaded controller settings before the run (parameter
  /// sweeps: `vigil paper-table`'s clearance trade-off).
  std::function<void(control::ControllerConfig&)> adjust_controller;
  /// Random scenarios: runs first_run … first_run + runs − 1 of the set
  /// (run r's world is seeded by seed + 7919·r, its noise by seed + r).
  int runs = 1;
  int first_run = 0;
  int max_steps = -1;          ///< < 0: the whole duration.
  bool progress = false;       ///< A progress line on stderr.
  bool report = true;          ///< Write report.html (pipeline/report.h) for the first run.
  int report_frame_every = 5;  ///< Steps between 3D replay frames.
  /// For a world with people, run it once more without them for the
  /// report's platform-path comparison (written to out/without_people).
  bool compare_without_people = true;
  /// The controller on the previous map while this step's frames are
  /// processed (PipelineOptions::overlap).
  bool overlap = false;
  /// The world's clock runs this far ahead of the robot's [s] (negative:
  /// behind): its people walk the same paths earlier or later (`vigil
  /// paper-table --seeds`: the person's timing as a seed).
  double world_time_offset_s = 0.0;
};

/// Per-run summary (also summary.json).
struct SimSummary {
  std::string scenario, controller;
  int run = 0;  ///< Index in a random set (SimOptions::first_run + i).
  int steps = 0;
  double max_position_error_m = 0, mean_position_error_m = 0;
  double max_orientation_error_deg = 0, mean_orientation_error_deg = 0;
  double min_distance_m = 0;  ///< Robot spheres to world objects, true geometry.
  int collisions = 0;         ///< Steps with a true distance below zero.
  int fallbacks = 0;          ///< Steps the controller proposed a fallback (no solve).
  /// Steps the shield refused the proposal and executed its failsafe, and
  /// those whose failsafe no longer verified (an assumption broke).
  int failsafe_steps = 0, unverified_steps = 0;
  /// Steps where the reference moves and the robot does not, in stretches
  /// longer than 1 s.
  int stuck_steps = 0;
  /// Steps the pipeline reported the robot blocked (control/progress.h),
  /// and stuck steps it did not report (0: every stuck stretch was said).
  int blocked_steps = 0, unreported_stuck_steps = 0;
  /// Why the shield refused proposals: each reason with its numbers
  /// replaced by '#', and how many steps gave it.
  std::map<std::string, int> failsafe_reasons;
  /// The held failsafe after each step, rolled out against the true world
  /// at the times it would run: its smallest true distance [m], and the
  /// steps whose failsafe would touch an object.
  double min_failsafe_distance_m = 0;
  int failsafe_collisions = 0;
  std::string obstacle_spheres;  ///< "arrival" or "evidence" (Scenario::obstacle_spheres).
  /// Per sensor name: steps whose frame was blinded (freed nothing) or
  /// dropped for its age.
  std::map<std::string, int> blinded_steps, stale_steps;
  std::vector<Eigen::Vector2d> base_path;  ///< The platform's x, y after each step.
  /// Per stage: median, p99, max [ms].
  std::vector<std::pair<std::string, std::array<double, 3>>> stages;
};

/// Runs the scenario (for random scenarios, every run) and writes
/// metrics.csv (one row per step; runs > 1: run column), summary.json and
/// report.html.
std::vector<SimSummary> RunSimulation(const Scenario& scenario, const SimOptions& options);

/// The closest robot sphere and world object at time t, true geometry
/// (planes, i.e. the floor, and meshes excluded).
struct TrueClosest {
  double distance_m = std::numeric_limits<double>::infinity();  ///< Sphere surface to object [m].
  int sphere = -1;  ///< Robot sphere index; −1: no object.
  int object = -1;  ///< Index into World::objects.
};
TrueClosest TrueClosestPair(const robot::Model& model, const robot::Data& data, const perception::World& world,
                            double t_s);

/// TrueClosestPair's distance [m].
double TrueMinimumDistance(const robot::Model& model, const robot::Data& data, const perception::World& world,
                           double t_s);

}  // namespace vigil::pipeline
