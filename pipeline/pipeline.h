#pragma once
/// @file
/// Vigil's public entry point: the whole dataflow of one control step, in
/// the paper's order —
///   sensors → self-filter → per-sensor update → fusion → reachability →
///   nearest pairs → controller → safety shield —
/// with every stage timed. Embed it as a perception front end: feed the
/// latest frame of each sensor and the joint state; get back the obstacle
/// map, the robot–obstacle sphere pairs and the velocity command.
///
/// @code
///   vigil::robot::Model model = vigil::robot::LoadRobot("robot.yaml");
///   vigil::perception::SensorRig rig = vigil::perception::LoadSensorRig("rig.yaml", model);
///   vigil::pipeline::Pipeline pipeline(model, rig,
///       vigil::control::LoadControllerConfig("nmpc.yaml"));
///   // every Ts:
///   const vigil::pipeline::StepOutput& out = pipeline.Step(frames, q, v, t, y_ref);
///   send(out.command.v);                // what the shield lets through
///   use(out.monitor.map, out.monitor.pairs);
/// @endcode
///
/// The robot and rig must outlive the pipeline. One Step at a time; the
/// stages use TBB internally (per sensor, per grid slab).
///
/// Overlap (PipelineOptions::overlap, off by default). The monitoring of
/// this step's frames then runs concurrently with the controller, which
/// works on the previous step's obstacle spheres made safe for their age
/// dt: each grows by obstacle_speed_mps·dt (nothing in the cell moves
/// faster) and its reachability time T_O shrinks by dt (the robot may have
/// come closer since), so eq. (23) prunes no pair it would need. The step
/// takes about the longer of the two instead of their sum; the command
/// reacts to a new obstacle one step later, and StepOutput::monitor is this
/// step's map. The first step (no previous map) runs in sequence.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "control/controller.h"
#include "control/controller_config.h"
#include "control/progress.h"
#include "fusion/monitor.h"
#include "perception/frame.h"
#include "perception/sensor.h"
#include "raycast/robot_scene.h"
#include "raycast/scene.h"
#include "robot/model.h"
#include "safety/shield.h"

namespace vigil::pipeline {

/// Wall time of every stage of one step [ms], in pipeline order.
struct StageTimings {
  fusion::MonitorTimings monitoring;  ///< self-filter … nearest pairs.
  double control = 0.0;
  double shield = 0.0;  ///< The safety shield's verification.
  double total = 0.0;

  std::vector<std::pair<std::string, double>> Named() const;
};

struct StepOutput {
  fusion::MonitorResult monitor;  ///< Map, obstacle spheres, pairs, per-sensor results.
  control::ControlCommand command;
  /// Whether the robot is blocked: at rest for over 1 s while the task
  /// wants motion, and why (control/progress.h).
  control::Progress progress;
  StageTimings timings;
};

struct PipelineOptions {
  fusion::MonitorOptions monitor;
  /// Run the controller on the previous map while this step's frames are
  /// processed (file comment).
  bool overlap = false;
  /// The fastest any obstacle moves [m/s]: 1.6, the walking speed of
  /// ISO 13855's separation distance.
  double obstacle_speed_mps = 1.6;
  /// The safety shield's clearance to every obstacle sphere [m] (its Ts is
  /// the controller's).
  double shield_margin_m = 0.05;
};

class Pipeline {
 public:
  /// Builds the robot's Embree scene from its meshes.
  Pipeline(const robot::Model& model, const perception::SensorRig& rig,
           const control::ControllerConfig& controller, const PipelineOptions& options = {});
  ~Pipeline();

  /// One control step at time t: frames[s] is sensor s's latest frame
  /// (empty values: none this step), q and v the measured joint state,
  /// y_ref the end-effector reference at t + k·Ts, k = 1 … horizon().
  /// @throws InputError for frames that do not match their sensors.
  /// StepOutput::timings.total is the step's wall time; with overlap,
  /// monitoring and control ran at once and overlap in it.
  const StepOutput& Step(const std::vector<perception::DepthFrame>& frames, const Eigen::VectorXd& q,
                         const Eigen::VectorXd& v, double t_s,
                         const std::vector<Eigen::Matrix<double, 7, 1>>& y_ref);

  int horizon() const { return controller_->horizon(); }
  double Ts() const { return controller_->Ts(); }
  const control::Controller& controller() const { return *controller_; }
  const safety::Shield& shield() const { return *shield_; }
  raycast::RobotScene& robot_scene() { return *robot_scene_; }
  /// The Embree device of the robot's scene (a simulated world shares it).
  const raycast::Device& device() const { return device_; }
  const robot::Model& model() const { return model_; }
  const perception::SensorRig& rig() const { return rig_; }

 private:
  const robot::Model& model_;
  const perception::SensorRig& rig_;
  raycast::Device device_;
  std::unique_ptr<raycast::RobotScene> robot_scene_;
  std::unique_ptr<fusion::Monitor> monitor_;
  std::unique_ptr<control::Controller> controller_;
  std::unique_ptr<safety::Shield> shield_;
  control::ProgressMonitor progress_;
  robot::Data data_;  // the end-effector and spheres at the measured q, for progress_
  PipelineOptions options_;
  StepOutput out_;
  fusion::MonitorResult next_;  // overlap: this step's map, filled while the controller runs
  double map_t_s_ = 0.0;        // when out_.monitor's frames were taken
};

}  // namespace vigil::pipeline
