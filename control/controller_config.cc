#include "control/controller_config.h"

#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/yaml_reader.h"

namespace vigil::control {

void ControllerConfig::SetTs(double Ts) {
  nmpc.nmpc.Ts = Ts;
  potential_field.tracker.Ts = Ts;
  separation_monitoring.tracker.Ts = Ts;
}

namespace {

void ReadTracker(const YamlReader& yaml, const YAML::Node& node, TrackerGains& g) {
  if (node["k_position"]) g.k_position = yaml.Positive(node["k_position"], "k_position");
  if (node["k_orientation"]) g.k_orientation = yaml.Positive(node["k_orientation"], "k_orientation");
  if (node["damping"]) g.damping = yaml.Positive(node["damping"], "damping");
  if (node["k_home"]) g.k_home = yaml.Number(node["k_home"], "k_home");
}

double NonNegative(const YamlReader& yaml, const YAML::Node& node, const std::string& field) {
  const double v = yaml.Number(node, field);
  if (v < 0) yaml.Fail(node, field, "must be >= 0");
  return v;
}

}  // namespace

ControllerConfig LoadControllerConfig(const std::filesystem::path& file) {
  const YamlReader yaml(file);
  const YAML::Node root = yaml.Load();
  yaml.CheckKeys(root, "controller file",
                 {"controller", "Ts", "nmpc", "ipopt", "sqp", "potential_field", "separation_monitoring"});
  ControllerConfig config;
  if (root["controller"]) {
    config.type = yaml.String(root["controller"], "controller");
    if (config.type != "nmpc" && config.type != "potential_field" && config.type != "separation_monitoring") {
      yaml.Fail(root["controller"], "controller",
                "expected nmpc, potential_field or separation_monitoring, found '" + config.type + "'");
    }
  }
  if (root["Ts"]) config.SetTs(yaml.NumberIn(root["Ts"], 1e-4, 1.0, "Ts"));

  if (const YAML::Node n = root["nmpc"]) {
    yaml.CheckKeys(n, "nmpc",
                   {"Np", "Qv", "Qq", "Qq_base", "Qe_position", "Qe_orientation", "Re_factor", "Rq",
                    "c_obstacle", "f_obstacle", "d_safety", "slack_l1", "slack_l2", "T_safety", "barrier_delta_m",
                    "obstacle_cost_range_m",
                    "row_activation_m", "obstacle_selection", "budget_fraction", "max_solves", "solver"});
    NmpcSettings& s = config.nmpc.nmpc;
    if (n["Np"]) {
      s.Np = yaml.Integer(n["Np"], "Np");
      if (s.Np < 1) yaml.Fail(n["Np"], "Np", "must be >= 1");
      if (s.Np > Limits().horizon_steps) {
        yaml.Fail(n["Np"], "Np", "exceeds the limit of " + std::to_string(Limits().horizon_steps) +
                                     " steps (vigil --limit horizon_steps=N <command> raises it)");
      }
    }
    const auto non_negative = [&](const char* key, double& value) {
      if (n[key]) value = NonNegative(yaml, n[key], key);
    };
    non_negative("Qv", s.Qv);
    non_negative("Qq", s.Qq);
    non_negative("Qq_base", s.Qq_base);
    non_negative("Qe_position", s.Qe_position);
    non_negative("Qe_orientation", s.Qe_orientation);
    non_negative("Re_factor", s.Re_factor);
    non_negative("Rq", s.Rq);
    non_negative("c_obstacle", s.c_obstacle);
    non_negative("f_obstacle", s.f_obstacle);
    non_negative("d_safety", s.d_safety);
    non_negative("slack_l1", s.slack_l1);
    non_negative("slack_l2", s.slack_l2);
    non_negative("T_safety", s.T_safety);
    if (n["barrier_delta_m"]) s.barrier_delta_m = yaml.Positive(n["barrier_delta_m"], "barrier_delta_m");
    if (n["obstacle_cost_range_m"]) {
      s.obstacle_cost_range_m = yaml.Number(n["obstacle_cost_range_m"], "obstacle_cost_range_m");
    }
    if (s.obstacle_cost_range_m >= 0 && s.obstacle_cost_range_m <= s.barrier_delta_m) {
      const char* key = n["obstacle_cost_range_m"] ? "obstacle_cost_range_m" : "barrier_delta_m";
      yaml.Fail(n[key], key,
                "obstacle_cost_range_m must be negative (every distance) or larger than barrier_delta_m (" +
                    std::to_string(s.barrier_delta_m) + " m)");
    }
    if (n["row_activation_m"]) s.row_activation_m = yaml.Number(n["row_activation_m"], "row_activation_m");
    if (n["obstacle_selection"]) {
      try {
        config.nmpc.selection = ParseObstacleSelection(yaml.String(n["obstacle_selection"], "obstacle_selection"));
      } catch (const InputError& e) {
        yaml.Fail(n["obstacle_selection"], "obstacle_selection", "expected case1, case2, case3 or case4");
      }
    }
    if (n["budget_fraction"]) {
      config.nmpc.budget_fraction = yaml.NumberIn(n["budget_fraction"], 1e-3, 1.0, "budget_fraction");
    }
    if (n["solver"]) {
      const std::string solver = yaml.String(n["solver"], "solver");
      if (solver != "auto" && solver != "ipopt" && solver != "sqp") {
        yaml.Fail(n["solver"], "solver", "expected auto, sqp or ipopt, found '" + solver + "'");
      }
      config.nmpc.solver = solver == "sqp" ? NmpcSolver::kSqp : solver == "ipopt" ? NmpcSolver::kIpopt : NmpcSolver::kAuto;
    }
    if (n["max_solves"]) {
      config.nmpc.max_solves = yaml.Integer(n["max_solves"], "max_solves");
      if (config.nmpc.max_solves < 1) yaml.Fail(n["max_solves"], "max_solves", "must be >= 1");
    }
  }
  if (const YAML::Node n = root["ipopt"]) {
    yaml.CheckKeys(n, "ipopt", {"max_iterations", "tolerance", "hessian", "mu_strategy", "mu_init",
                                "bound_push", "fast_steps", "mumps_scaling", "reuse_structure", "mu_oracle", "cold_mu_init",
                                "resume_mu_init", "least_square_multipliers"});
    IpoptOptions& o = config.nmpc.ipopt;
    if (n["max_iterations"]) o.max_iterations = yaml.IntegerIn(n["max_iterations"], 1, 100000, "max_iterations");
    if (n["tolerance"]) o.tolerance = yaml.Positive(n["tolerance"], "tolerance");
    if (n["hessian"]) {
      o.hessian = yaml.String(n["hessian"], "hessian");
      if (o.hessian != "exact" && o.hessian != "limited-memory") {
        yaml.Fail(n["hessian"], "hessian", "expected exact or limited-memory");
      }
    }
    if (n["mu_strategy"]) {
      o.mu_strategy = yaml.String(n["mu_strategy"], "mu_strategy");
      if (o.mu_strategy != "adaptive" && o.mu_strategy != "monotone") {
        yaml.Fail(n["mu_strategy"], "mu_strategy", "expected adaptive or monotone");
      }
    }
    if (n["mu_oracle"]) {
      o.mu_oracle = yaml.String(n["mu_oracle"], "mu_oracle");
      if (o.mu_oracle != "quality-function" && o.mu_oracle != "probing" && o.mu_oracle != "loqo") {
        yaml.Fail(n["mu_oracle"], "mu_oracle", "expected quality-function, probing or loqo");
      }
    }
    if (n["mu_init"]) o.mu_init = yaml.Positive(n["mu_init"], "mu_init");
    if (n["cold_mu_init"]) o.cold_mu_init = yaml.Positive(n["cold_mu_init"], "cold_mu_init");
    if (n["resume_mu_init"]) o.resume_mu_init = yaml.Positive(n["resume_mu_init"], "resume_mu_init");
    if (n["bound_push"]) o.bound_push = yaml.Positive(n["bound_push"], "bound_push");
    if (n["fast_steps"]) o.fast_steps = yaml.Bool(n["fast_steps"], "fast_steps");
    if (n["mumps_scaling"]) o.mumps_scaling = yaml.Integer(n["mumps_scaling"], "mumps_scaling");
    if (n["reuse_structure"]) o.reuse_structure = yaml.Bool(n["reuse_structure"], "reuse_structure");
    if (n["least_square_multipliers"]) {
      o.least_square_multipliers = yaml.Bool(n["least_square_multipliers"], "least_square_multipliers");
    }
  }
  if (const YAML::Node n = root["sqp"]) {
    yaml.CheckKeys(n, "sqp", {"max_iterations", "tolerance", "qp_tolerance", "qp_max_iterations", "qp_tolerance_ratio",
                              "qp_tolerance_max"});
    SqpOptions& o = config.nmpc.sqp;
    if (n["max_iterations"]) o.max_iterations = yaml.IntegerIn(n["max_iterations"], 1, 100000, "max_iterations");
    if (n["tolerance"]) o.tolerance = yaml.Positive(n["tolerance"], "tolerance");
    if (n["qp_tolerance"]) o.qp.tolerance = yaml.Positive(n["qp_tolerance"], "qp_tolerance");
    if (n["qp_max_iterations"]) {
      o.qp.max_iterations = yaml.IntegerIn(n["qp_max_iterations"], 1, 100000, "qp_max_iterations");
    }
    if (n["qp_tolerance_ratio"]) o.qp_tolerance_ratio = NonNegative(yaml, n["qp_tolerance_ratio"], "qp_tolerance_ratio");
    if (n["qp_tolerance_max"]) o.qp_tolerance_max = yaml.Positive(n["qp_tolerance_max"], "qp_tolerance_max");
  }
  if (const YAML::Node n = root["potential_field"]) {
    yaml.CheckKeys(n, "potential_field",
                   {"k_position", "k_orientation", "damping", "k_home", "eta", "rho0_m", "k_damping", "max_secondary"});
    ReadTracker(yaml, n, config.potential_field.tracker);
    if (n["eta"]) config.potential_field.eta = NonNegative(yaml, n["eta"], "eta");
    if (n["rho0_m"]) config.potential_field.rho0_m = yaml.Positive(n["rho0_m"], "rho0_m");
    if (n["k_damping"]) config.potential_field.k_damping = NonNegative(yaml, n["k_damping"], "k_damping");
    if (n["max_secondary"]) config.potential_field.max_secondary = yaml.Positive(n["max_secondary"], "max_secondary");
  }
  if (const YAML::Node n = root["separation_monitoring"]) {
    yaml.CheckKeys(n, "separation_monitoring",
                   {"k_position", "k_orientation", "damping", "k_home", "human_speed_mps", "reaction_time_s",
                    "intrusion_m", "sensing_uncertainty_m", "robot_uncertainty_m"});
    SeparationMonitoringOptions& o = config.separation_monitoring;
    ReadTracker(yaml, n, o.tracker);
    if (n["human_speed_mps"]) o.human_speed_mps = NonNegative(yaml, n["human_speed_mps"], "human_speed_mps");
    if (n["reaction_time_s"]) o.reaction_time_s = NonNegative(yaml, n["reaction_time_s"], "reaction_time_s");
    if (n["intrusion_m"]) o.intrusion_m = NonNegative(yaml, n["intrusion_m"], "intrusion_m");
    if (n["sensing_uncertainty_m"]) {
      o.sensing_uncertainty_m = NonNegative(yaml, n["sensing_uncertainty_m"], "sensing_uncertainty_m");
    }
    if (n["robot_uncertainty_m"]) o.robot_uncertainty_m = NonNegative(yaml, n["robot_uncertainty_m"], "robot_uncertainty_m");
  }
  return config;
}

std::unique_ptr<Controller> MakeController(const robot::Model& model, const ControllerConfig& config) {
  if (config.type == "potential_field") {
    return std::make_unique<PotentialFieldController>(model, config.potential_field);
  }
  if (config.type == "separation_monitoring") {
    return std::make_unique<SeparationMonitoringController>(model, config.separation_monitoring);
  }
  VIGIL_DEMAND(config.type == "nmpc", "controller type nmpc, potential_field or separation_monitoring");
  return std::make_unique<NmpcController>(model, config.nmpc);
}

}  // namespace vigil::control
