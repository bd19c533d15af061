#pragma once
/// @file
/// Whether the robot still makes progress on its task. A safety layer that
/// refuses every motion, or an NMPC whose every solve converges to standing
/// still, leaves a robot that is safe but does nothing; a tool that stops
/// without saying so is not one a cell can be run with. So the pipeline
/// reports the robot BLOCKED when, for longer than `after_s`, the executed
/// command is rest while the task wants motion: the end-effector reference
/// moves (one step ahead, more than `reference_step_m` since the last
/// step), or the end-effector is more than `error_m` off it. The report
/// names why the command is rest (the shield's reason, the controller's
/// fallback, or a controller that proposes rest) and the nearest obstacle.
/// Blocked is a report, not a state: the robot is at rest already, and the
/// controller keeps proposing; the first motion ends it.

#include <limits>
#include <string>

#include <Eigen/Core>

#include "control/controller.h"

namespace vigil::control {

struct ProgressOptions {
  double after_s = 1.0;             ///< At rest for longer than this: blocked.
  double rest_speed = 1e-3;         ///< Every joint slower than this [m/s, rad/s]: rest.
  double reference_step_m = 1e-3;   ///< The reference moves: more than this per step.
  double error_m = 0.01;            ///< The end-effector is off the reference: farther than this.
};

struct Progress {
  bool blocked = false;
  double still_s = 0.0;  ///< How long the command has been rest while the task wants motion.
  std::string why;       ///< While blocked: why the command is rest.
};

class ProgressMonitor {
 public:
  ProgressMonitor(double Ts, const ProgressOptions& options = {});

  /// After each executed command: the reference's position one step ahead,
  /// the end-effector's position now, the command, and the robot's
  /// smallest clearance to the obstacle spheres (+inf: none).
  const Progress& Update(const Eigen::Vector3d& reference_p, const Eigen::Vector3d& ee_p,
                         const ControlCommand& command,
                         double clearance_m = std::numeric_limits<double>::infinity());
  void Reset();
  const Progress& progress() const { return progress_; }

 private:
  double Ts_;
  ProgressOptions options_;
  int still_steps_ = 0;
  bool have_reference_ = false;
  Eigen::Vector3d last_reference_ = Eigen::Vector3d::Zero();
  Progress progress_;
};

}  // namespace vigil::control
