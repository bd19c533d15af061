#include "bench/control_bench.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "control/baselines.h"
#include "control/controller_config.h"
#include "control/obstacle_selection.h"
#include "fusion/nearest_obstacles.h"
#include "fusion/reachability.h"
#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::bench {

namespace {

using Pose7 = Eigen::Matrix<double, 7, 1>;

Pose7 HomePose(const robot::Model& model) {
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  return robot::EndEffectorPoseVector(model, data);
}

Eigen::Vector3d LinkOrigin(const robot::Model& model, const std::string& link) {
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  const int index = model.FindLink(link);
  return index >= 0 ? data.p_WL[index] : data.p_WL[model.ee_link];
}

}  // namespace

ControlScenario StaticGapScenario(const robot::Model& model) {
  const Pose7 start = HomePose(model);
  ControlScenario s;
  s.name = "static";
  s.duration_s = 20.0;
  // 0.1 m/s forwards with a 5 cm vertical wave: the platform has to drive
  // the arm through the gap while the end-effector follows.
  s.reference = [start](double t) {
    Pose7 y = start;
    y[0] += 0.1 * t;
    y[2] += 0.05 * std::sin(2 * M_PI * t / 10.0);
    return y;
  };
  // Two groups of 10 cm cells beside the platform's path, 0.3 m thick, from
  // the floor to 1.2 m. The platform's spheres reach 0.563 m to either side:
  // the right group's inner cells (y = −0.80) leave them 0.15 m, the left
  // group's (y = 0.72) 0.07 m, inside the obstacle cost's range (d_s + 0.1 m)
  // and 2 cm from the safety distance: the platform has to give way while
  // the end-effector stays on its reference.
  std::vector<Eigen::Vector3d> cells;
  for (int ix = 0; ix < 7; ++ix) {
    for (int iy = 0; iy < 3; ++iy) {
      for (int iz = 0; iz < 12; ++iz) {
        cells.emplace_back(1.05 + 0.1 * ix, 0.72 + 0.1 * iy, 0.05 + 0.1 * iz);
        cells.emplace_back(1.05 + 0.1 * ix, -(0.80 + 0.1 * iy), 0.05 + 0.1 * iz);
      }
    }
  }
  s.obstacles = [cells](double) { return cells; };
  return s;
}

ControlScenario ApproachScenario(const robot::Model& model) {
  const Pose7 start = HomePose(model);
  const Eigen::Vector3d elbow = LinkOrigin(model, "iiwa_link_4");
  ControlScenario s;
  s.name = "approach";
  s.duration_s = 12.0;
  s.reference = [start](double) { return start; };
  // A 30 cm block (3×3×3 cells) comes from 1.3 m to the arm's left at
  // 0.3 m/s until its centre is 0.25 m from the elbow (its nearest cells
  // then overlap the elbow's spheres at home), stays 3 s, and leaves.
  s.obstacles = [elbow](double t) {
    const double in = (1.3 - 0.25) / 0.3;  // 3.5 s
    double offset = 1.3;
    if (t < in) {
      offset = 1.3 - 0.3 * t;
    } else if (t < in + 3.0) {
      offset = 0.25;
    } else {
      offset = std::min(1.3, 0.25 + 0.3 * (t - in - 3.0));
    }
    std::vector<Eigen::Vector3d> cells;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        for (int k = -1; k <= 1; ++k) cells.push_back(elbow + Eigen::Vector3d(0.1 * i, offset + 0.1 * j, 0.1 * k));
      }
    }
    return cells;
  };
  return s;
}

ControlRunStats RunControlScenario(const robot::Model& model, control::Controller& controller,
                                   const ControlScenario& scenario, double d_safety, int max_steps,
                                   bool keep_trace) {
  controller.Reset();
  const double Ts = controller.Ts();
  safety::ShieldOptions shield_options = control::ShieldOptionsFor(controller);
  shield_options.margin_m = d_safety;
  safety::Shield shield(model, shield_options);
  const double r_O = 0.5 * std::sqrt(3.0) * scenario.cell_m;
  const std::vector<double> speed = fusion::SphereSpeedBounds(model);
  robot::Data data(model);
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(model.num_dofs());
  ControlRunStats stats;
  stats.min_clearance_m = std::numeric_limits<double>::infinity();
  int steps = static_cast<int>(std::round(scenario.duration_s / Ts));
  if (max_steps >= 0) steps = std::min(steps, max_steps);
  double rows = 0;
  control::ControlCommand command;
  for (int step = 0; step < steps; ++step) {
    const double t = step * Ts;
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    // Obstacle spheres with T_O from the reachability bound (the
    // monitoring's ReachabilityGrid gives the same for its cells).
    std::vector<fusion::ObstacleSphere> spheres;
    for (const Eigen::Vector3d& c : scenario.obstacles(t)) {
      spheres.push_back({c, static_cast<float>(fusion::BallReachTime(model, speed, data, c, r_O))});
    }
    const fusion::NearestObstacles obstacles(std::move(spheres), r_O, 0.3);
    control::ControllerInput input;
    input.time_s = t;
    input.q = q;
    input.v = v;
    for (int k = 1; k <= controller.horizon(); ++k) input.y_ref.push_back(scenario.reference(t + k * Ts));
    input.obstacles = &obstacles;
    controller.Step(input, command);  // its storage kept between steps
    control::ApplyShield(shield, model, input, command);
    stats.step_ms.push_back(command.step_ms);
    stats.shield_ms.push_back(command.shield.verify_ms);
    stats.total_ms.push_back(command.step_ms + command.shield.verify_ms);
    stats.iterations.push_back(command.iterations);
    stats.qp_iterations.push_back(command.qp_iterations);
    stats.qp_resolves += command.qp_resolves;
    stats.qp_dense_iterations += command.qp_dense_iterations;
    stats.fallbacks += command.is_fallback();
    stats.failsafe_steps += command.is_failsafe();
    rows += command.active_rows;
    v = command.v;
    q += Ts * v;
    // Judge the new state against the obstacles of the next instant.
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    const fusion::NearestObstacles next(
        [&] {
          std::vector<fusion::ObstacleSphere> s;
          for (const Eigen::Vector3d& c : scenario.obstacles(t + Ts)) s.push_back({c, 0.0f});
          return s;
        }(),
        r_O, 0.3);
    const double clearance = control::MinimumClearance(model, data, next);
    stats.min_clearance_m = std::min(stats.min_clearance_m, clearance);
    bool self_violation = false;
    for (const robot::SelfCollisionPair& pair : model.self_collision_pairs) {
      self_violation |= (data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm() < pair.min_distance - 1e-4;
    }
    stats.constraint_violations += clearance < d_safety - 1e-4 || self_violation;
    stats.collisions += clearance < 0.0;
    const double error = (robot::EndEffectorPoseVector(model, data).head<3>() - scenario.reference(t + Ts).head<3>()).norm();
    stats.max_position_error_m = std::max(stats.max_position_error_m, error);
    stats.final_position_error_m = error;
    ++stats.steps;
    if (keep_trace) {
      stats.trace.push_back({t + Ts, error, clearance, command.iterations, command.active_rows, command.step_ms,
                             command.proposal, command.shield.source, q});
    }
  }
  stats.mean_active_rows = stats.steps ? rows / stats.steps : 0.0;
  return stats;
}

namespace {

void AddRun(Report& report, const std::string& name, const ControlRunStats& stats, bool details = true) {
  report.results.push_back(Summarise(name + "_step", "ms", stats.step_ms));
  if (!details) return;
  report.results.push_back(Summarise(name + "_shield", "ms", stats.shield_ms));
  report.results.push_back(Summarise(name + "_step_with_shield", "ms", stats.total_ms));
  report.metrics.push_back({name + "_failsafe_steps", double(stats.failsafe_steps)});
  const double iterations = std::accumulate(stats.iterations.begin(), stats.iterations.end(), 0.0);
  // Ipopt iterations, or the SQP's QPs and their interior-point iterations.
  report.metrics.push_back({name + "_iterations_mean", stats.steps ? iterations / stats.steps : 0.0});
  report.metrics.push_back(
      {name + "_iterations_max",
       stats.iterations.empty() ? 0.0 : double(*std::max_element(stats.iterations.begin(), stats.iterations.end()))});
  const double qp_iterations = std::accumulate(stats.qp_iterations.begin(), stats.qp_iterations.end(), 0.0);
  if (qp_iterations > 0) {
    report.metrics.push_back({name + "_qp_iterations_mean", stats.steps ? qp_iterations / stats.steps : 0.0});
    report.metrics.push_back({name + "_qp_resolves", double(stats.qp_resolves)});
    report.metrics.push_back({name + "_qp_dense_iteration_percent", 100.0 * stats.qp_dense_iterations / qp_iterations});
  }
  report.metrics.push_back({name + "_fallbacks", double(stats.fallbacks)});
  report.metrics.push_back({name + "_fallback_percent", stats.steps ? 100.0 * stats.fallbacks / stats.steps : 0.0});
  report.metrics.push_back({name + "_max_position_error_m", stats.max_position_error_m});
  report.metrics.push_back({name + "_min_clearance_m", stats.min_clearance_m});
  report.metrics.push_back({name + "_constraint_violations", double(stats.constraint_violations)});
  report.metrics.push_back({name + "_collisions", double(stats.collisions)});
  report.metrics.push_back({name + "_active_rows_mean", stats.mean_active_rows});
  report.metrics.push_back({name + "_steps", double(stats.steps)});
}

}  // namespace

Report RunControlBench(const ControlBenchOptions& options) {
  robot::RobotLoadOptions load;
  load.load_meshes = false;
  const robot::Model model = robot::LoadRobot(options.robot, load);
  const control::ControllerConfig config = control::LoadControllerConfig(options.controller);
  const double d_s = config.nmpc.nmpc.d_safety;
  const ControlScenario gap = StaticGapScenario(model);
  const ControlScenario approach = ApproachScenario(model);
  const double budget_ms = 1e3 * config.nmpc.budget_fraction * config.nmpc.nmpc.Ts;

  Report report;
  report.benchmark = "control";
  // Both backends on the same runs, in this process; each name carries
  // its backend's prefix.
  VIGIL_DEMAND(options.backends == "both" || options.backends == "ipopt" || options.backends == "sqp",
               "bench control backends: both, ipopt or sqp");
  const auto wanted = [&](const std::string& run) {
    return options.runs.empty() || std::find(options.runs.begin(), options.runs.end(), run) != options.runs.end();
  };
  for (const auto& [prefix, solver] : {std::pair{"ipopt_", control::NmpcSolver::kIpopt},
                                       std::pair{"sqp_", control::NmpcSolver::kSqp}}) {
    if (options.backends != "both" && options.backends + "_" != prefix) continue;
    for (int c = 1; c <= 4; ++c) {
      if (!wanted("static_case" + std::to_string(c))) continue;
      control::NmpcControllerOptions o = config.nmpc;
      o.solver = solver;
      o.selection = static_cast<control::ObstacleSelection>(c);
      control::NmpcController nmpc(model, o);
      const ControlRunStats stats = RunControlScenario(model, nmpc, gap, d_s, options.max_steps);
      const std::string name = prefix + std::string("static_case") + std::to_string(c);
      AddRun(report, name, stats);
      const int over = static_cast<int>(std::count_if(stats.step_ms.begin(), stats.step_ms.end(),
                                                      [&](double ms) { return ms > budget_ms; }));
      report.metrics.push_back({name + "_steps_over_budget", double(over)});
    }
    if (!wanted("approach_case4")) continue;
    control::NmpcControllerOptions o = config.nmpc;
    o.solver = solver;
    o.selection = control::ObstacleSelection::kCase4;
    control::NmpcController nmpc(model, o);
    const ControlRunStats stats = RunControlScenario(model, nmpc, approach, d_s, options.max_steps);
    const std::string name = prefix + std::string("approach_case4");
    AddRun(report, name, stats);
    const int over = static_cast<int>(std::count_if(stats.step_ms.begin(), stats.step_ms.end(),
                                                    [&](double ms) { return ms > budget_ms; }));
    report.metrics.push_back({name + "_steps_over_budget", double(over)});
  }
  for (const char* run : {"static_case1_step", "static_case4_step", "static_case4_step_with_shield",
                          "approach_case4_step_with_shield"}) {
    const std::string base = std::string(run).substr(0, std::string(run).find("_step"));
    if (options.backends == "both" && wanted(base)) report.AddRatio(std::string("sqp_") + run, std::string("ipopt_") + run);
  }
  report.metrics.push_back({"step_budget_ms", budget_ms});

  if (options.variants) {
    // Each Ipopt choice against the configured one, on the same first steps
    // of the static case-4 run, in this process.
    // The slow ones (hundreds of ms per step) run the first `slow_steps`
    // only, against the configured options on those same steps.
    struct Variant {
      std::string name;
      std::function<void(control::NmpcControllerOptions&)> apply;
      bool slow = false;
    };
    const std::vector<Variant> variants = {
        {"configured", [](control::NmpcControllerOptions&) {}},
        {"configured_short", [](control::NmpcControllerOptions&) {}, true},
        {"hessian_limited_memory", [](control::NmpcControllerOptions& o) { o.ipopt.hessian = "limited-memory"; }, true},
        {"mu_adaptive", [](control::NmpcControllerOptions& o) { o.ipopt.mu_strategy = "adaptive"; }},
        {"adaptive_ipopt_defaults",  // the adaptive quality-function μ, mu_init, bound_push, no fast steps
         [](control::NmpcControllerOptions& o) {
           o.ipopt.mu_strategy = "adaptive";
           o.ipopt.mu_init = 0.1;
           o.ipopt.bound_push = 0.01;
           o.ipopt.fast_steps = false;
         }},
        {"adaptive_probing", [](control::NmpcControllerOptions& o) { o.ipopt.mu_strategy = "adaptive"; o.ipopt.mu_oracle = "probing"; }},
        {"adaptive_loqo", [](control::NmpcControllerOptions& o) { o.ipopt.mu_strategy = "adaptive"; o.ipopt.mu_oracle = "loqo"; }},
        {"mu_init_0.1", [](control::NmpcControllerOptions& o) { o.ipopt.mu_init = 0.1; }},
        {"mu_init_1e-3", [](control::NmpcControllerOptions& o) { o.ipopt.mu_init = 1e-3; }},
        {"bound_push_0.01", [](control::NmpcControllerOptions& o) { o.ipopt.bound_push = 0.01; }},
        {"no_fast_steps", [](control::NmpcControllerOptions& o) { o.ipopt.fast_steps = false; }},
        {"obstacle_cost_literal", [](control::NmpcControllerOptions& o) { o.nmpc.obstacle_cost_range_m = -1.0; }},
        // "all_rows" (row_activation_m < 0, the literal formulation) is not
        // run: with a slack per obstacle row and every acceleration row its
        // MUMPS factorisations took over 100 s a step (1.1 s before the
        // soft margin); not yet understood.
        {"rows_within_0.1", [](control::NmpcControllerOptions& o) { o.nmpc.row_activation_m = 0.1; }},
        {"no_structure_reuse", [](control::NmpcControllerOptions& o) { o.ipopt.reuse_structure = false; }},
        {"mumps_scaling_77", [](control::NmpcControllerOptions& o) { o.ipopt.mumps_scaling = 77; }},
        {"least_square_multipliers", [](control::NmpcControllerOptions& o) { o.ipopt.least_square_multipliers = true; }},
        {"tolerance_1e-6", [](control::NmpcControllerOptions& o) { o.ipopt.tolerance = 1e-6; }},
    };
    // Round robin, `variant_rounds` times, so that the machine's drift
    // spreads over every variant alike; the samples of all rounds are pooled.
    std::vector<ControlRunStats> pooled(variants.size());
    for (int round = 0; round < options.variant_rounds; ++round) {
      for (size_t v = 0; v < variants.size(); ++v) {
        control::NmpcControllerOptions o = config.nmpc;
        o.selection = control::ObstacleSelection::kCase4;
        o.budget_fraction = 0;  // a variant may be slow; it is measured, not cut off
        o.solver = control::NmpcSolver::kIpopt;  // the variants are Ipopt's options
        variants[v].apply(o);
        // The slow variants (limited-memory Hessian, every row) run into
        // the iteration cap on most steps: 100, as when they were tuned,
        // keeps their cost per step comparable from run to run.
        if (variants[v].slow) o.ipopt.max_iterations = std::min(o.ipopt.max_iterations, 100);
        control::NmpcController nmpc(model, o);
        const int steps = variants[v].slow ? std::min(options.slow_variant_steps, options.variant_steps)
                                           : options.variant_steps;
        const ControlRunStats stats = RunControlScenario(model, nmpc, gap, d_s, steps);
        ControlRunStats& all = pooled[v];
        all.step_ms.insert(all.step_ms.end(), stats.step_ms.begin(), stats.step_ms.end());
        all.iterations.insert(all.iterations.end(), stats.iterations.begin(), stats.iterations.end());
        all.steps += stats.steps;
        all.fallbacks += stats.fallbacks;
        all.max_position_error_m = std::max(all.max_position_error_m, stats.max_position_error_m);
      }
    }
    for (size_t v = 0; v < variants.size(); ++v) {
      const ControlRunStats& stats = pooled[v];
      const std::string name = "variant_" + variants[v].name;
      AddRun(report, name, stats, false);
      const double iterations = std::accumulate(stats.iterations.begin(), stats.iterations.end(), 0.0);
      report.metrics.push_back({name + "_ipopt_iterations_mean", stats.steps ? iterations / stats.steps : 0.0});
      report.metrics.push_back({name + "_fallbacks", double(stats.fallbacks)});
      report.metrics.push_back({name + "_max_position_error_m", stats.max_position_error_m});
      if (variants[v].name.rfind("configured", 0) != 0) {
        report.AddRatio(name + "_step", variants[v].slow ? "variant_configured_short_step" : "variant_configured_step");
      }
    }
  }

  if (options.baselines) {
    control::PotentialFieldController pf(model, config.potential_field);
    AddRun(report, "static_potential_field", RunControlScenario(model, pf, gap, d_s, options.max_steps));
    control::SeparationMonitoringController ssm(model, config.separation_monitoring);
    AddRun(report, "static_separation_monitoring", RunControlScenario(model, ssm, gap, d_s, options.max_steps));
  }
  return report;
}

}  // namespace vigil::bench
