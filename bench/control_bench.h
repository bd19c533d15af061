#pragma once
/// @file
/// `vigil bench control`: closed-loop runs of the controllers on obstacle
/// spheres given directly (no perception), the robot integrated
/// kinematically (q += Ts·v):
///  - "static": the Fig. 4 set-up, an end-effector reference that takes
///    the platform through the gap between two groups of obstacle cells,
///    for each obstacle selection case 1–4;
///  - "approach": a block of cells that moves towards the arm, stays, and
///    leaves, while the end-effector holds its pose (case 4).
/// Per run: the time per control step (median, p99, max; the controller,
/// the shield's verification, and both), Ipopt
/// iterations, fallbacks, the largest end-effector position error, the
/// smallest clearance between robot and obstacle spheres, and constraint
/// violations. Then the Ipopt option variants, each against the default on
/// the same steps, and both baselines on the static run.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bench/harness.h"
#include "control/controller.h"
#include "robot/model.h"

namespace vigil::bench {

/// A closed-loop scenario on obstacle spheres of one cell size.
struct ControlScenario {
  std::string name;
  double duration_s = 20.0;
  double cell_m = 0.1;  ///< Obstacle spheres r_O = (√3/2)·cell_m.
  /// The end-effector reference at time t [s] (p, quat w x y z).
  std::function<Eigen::Matrix<double, 7, 1>(double t)> reference;
  /// The obstacle cell centres at time t.
  std::function<std::vector<Eigen::Vector3d>(double t)> obstacles;
};

/// The built-in scenarios, for the robot at its home configuration.
ControlScenario StaticGapScenario(const robot::Model& model);
ControlScenario ApproachScenario(const robot::Model& model);

/// One step of a run, for plots and debugging.
struct ControlStepTrace {
  double t_s = 0;
  double position_error_m = 0;
  double clearance_m = 0;
  int iterations = 0;
  int active_rows = 0;
  double step_ms = 0;
  control::ProposalKind proposal = control::ProposalKind::kSolve;
  safety::Source source = safety::Source::kController;  ///< The shield's decision.
  Eigen::VectorXd q;  ///< After the step.
};

struct ControlRunStats {
  std::vector<double> step_ms;    ///< The controller's step.
  std::vector<double> shield_ms;  ///< The shield's verification alone.
  std::vector<double> total_ms;   ///< Both: the control step including verification.
  std::vector<int> iterations;     ///< Ipopt iterations, or the SQP's QPs.
  std::vector<int> qp_iterations;  ///< The SQP's interior-point iterations.
  int qp_resolves = 0;             ///< The SQP's QPs solved again (no descent).
  int qp_dense_iterations = 0;     ///< Its interior-point iterations on the dense system.
  int fallbacks = 0;
  int failsafe_steps = 0;  ///< Steps the shield refused the proposal.
  int steps = 0;
  /// Steps after which a robot sphere is closer than d_s to an obstacle
  /// sphere, or two robot spheres of a self-collision pair overlap.
  int constraint_violations = 0;
  int collisions = 0;  ///< Steps with a robot sphere inside an obstacle sphere.
  double max_position_error_m = 0.0;
  double final_position_error_m = 0.0;
  double min_clearance_m = 0.0;
  double mean_active_rows = 0.0;
  std::vector<ControlStepTrace> trace;  ///< Filled when asked for.
};

/// Runs `controller` from home through the scenario, every proposal through
/// a safety shield (safety/shield.h) with margin d_safety; `max_steps` < 0: all.
ControlRunStats RunControlScenario(const robot::Model& model, control::Controller& controller,
                                   const ControlScenario& scenario, double d_safety, int max_steps = -1,
                                   bool keep_trace = false);

struct ControlBenchOptions {
  std::filesystem::path robot;
  std::filesystem::path controller;  ///< Controller YAML (NMPC settings).
  /// Steps of the static case-4 run each Ipopt variant is timed on.
  int variant_steps = 60;
  int variant_rounds = 2;
  /// Steps of the slow variants (limited-memory Hessian, every row).
  int slow_variant_steps = 8;
  /// Steps of every other run at most (< 0: the whole scenario).
  int max_steps = -1;
  bool variants = true;
  bool baselines = true;
  /// "both" (the ratios need both), "ipopt" or "sqp" (for profiling one).
  std::string backends = "both";
  /// The closed-loop runs to time (static_case1 … static_case4, approach_case4);
  /// empty: all of them.
  std::vector<std::string> runs;
};

Report RunControlBench(const ControlBenchOptions& options);

}  // namespace vigil::bench
