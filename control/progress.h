#pragma once
/// @file
/// Whether the robot still makes progress on its task. A safety layer that
/// refuses every motion, or an NMPC whose every solve converges to standing
/// still, leaves a robot that is safe but does nothing; a tool that stops
/// without saying so is not one a cell can be run with. So the pipeline
/// reports the robot BLOCKED when, over the last `after_s` (the last
/// ⌈after_s/Ts⌉ + 1 steps), the task wanted motion at every step — the
/// end-effector reference moved (more than `reference_step_m` since the
/// last step) or the end-effector was more than `error_m` off it — while
/// the end-effector moved less than `still_m` and its error did not shrink
/// by `still_m`: the robot may creep, or stop and go, and still be blocked.
/// Without a joint state the end-effector is unknown and counts as still.
/// The report names why the command is rest (the shield's reason, the
/// controller's fallback, or a controller that proposes too little) and
/// the nearest obstacle. Blocked is a report, not a state: the controller
/// keeps proposing; the first progress ends it.

#include <deque>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "control/controller.h"

namespace vigil::control {

struct ProgressOptions {
  double after_s = 1.0;            ///< No progress for longer than this: blocked.
  double reference_step_m = 1e-3;  ///< The reference moves: more than this per step.
  double error_m = 0.01;           ///< The end-effector is off the reference: farther than this.
  double still_m = 0.005;          ///< Progress: the end-effector moves or gains this much.
};

struct Progress {
  bool blocked = false;
  std::string why;  ///< While blocked: why.
};

class ProgressMonitor {
 public:
  ProgressMonitor(double Ts, const ProgressOptions& options = {});

  /// Each step, with the command that is executed: the reference's position
  /// one step ahead, the end-effector's position now (non-finite: no joint
  /// state), and the robot's smallest clearance to the obstacle spheres
  /// (+inf: none). `previous_reference` stands in for the last step's
  /// reference on the first call (null: the reference counts as still).
  const Progress& Update(const Eigen::Vector3d& reference_p, const Eigen::Vector3d& ee_p,
                         const ControlCommand& command,
                         double clearance_m = std::numeric_limits<double>::infinity(),
                         const Eigen::Vector3d* previous_reference = nullptr);
  void Reset();
  const Progress& progress() const { return progress_; }

 private:
  struct Sample {
    Eigen::Vector3d ee;
    double error = 0.0;
    bool wants_motion = false;
  };
  double Ts_;
  ProgressOptions options_;
  std::deque<Sample> window_;
  bool have_reference_ = false;
  Eigen::Vector3d last_reference_ = Eigen::Vector3d::Zero();
  Progress progress_;
};

}  // namespace vigil::control
