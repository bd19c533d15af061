// `vigil audit <world.yaml>`: the monitoring on simulated frames of a world,
// with faults injected, checked against the world's exact geometry
// (pipeline/audit.h). Exit 0 when no cell is false-free or invisible, 3
// when some is (so that a rig check can gate a deployment), 1 or 2 for bad
// input.

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "perception/sensor_yaml.h"
#include "perception/world.h"
#include "pipeline/audit.h"
#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::apps {

namespace {

struct AuditArgs {
  std::string world;
  std::string robot = DefaultRobotPath();
  std::string rig = DefaultRigPath();
  int steps = 10;
  double resolution = 0.1;
  double t0 = 0.0;
  std::vector<std::string> blind, stale;
  double latency = 0.0;
  double dropout = 0.0;
  std::string spheres = "arrival";
  std::string base_velocity;
  bool json = false;
  std::string out;
};

// "NAME" or "NAME:VALUE" of option `arg`.
std::pair<std::string, double> NameAndValue(const std::string& text, const std::string& arg, bool need_value,
                                            double fallback) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos) {
    if (need_value) throw InputError(arg + " " + text + ": expected SENSOR:SECONDS");
    return {text, fallback};
  }
  const std::string name = text.substr(0, colon), value = text.substr(colon + 1);
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (name.empty() || value.empty() || *end != '\0' || !std::isfinite(v)) {
    throw InputError(arg + " " + text + ": expected SENSOR" + (need_value ? ":SECONDS" : "[:FRACTION]"));
  }
  return {name, v};
}

}  // namespace

void RegisterAuditCommand(CLI::App& app) {
  auto args = std::make_shared<AuditArgs>();
  CLI::App* cmd = app.add_subcommand(
      "audit", "Check the monitoring against a world's exact geometry, with faults injected: false-free and "
               "invisible obstacle cells, coverage, blinded sensors (exit 3 when any cell fails)");
  cmd->add_option("world", args->world, "World YAML (data/worlds/)")->required();
  cmd->add_option("--robot", args->robot, "Robot YAML (default: the default robot)");
  cmd->add_option("--rig", args->rig, "Sensor rig YAML (default: the default rig)");
  cmd->add_option("--steps", args->steps, "Control steps of 0.1 s")->check(CLI::Range(1, 100000));
  cmd->add_option("--resolution", args->resolution, "Grid resolution [m]")->check(CLI::Range(0.02, 1.0));
  cmd->add_option("--t0", args->t0, "The world's time at the first step [s]");
  cmd->add_option("--blind", args->blind, "SENSOR[:FRACTION]: cover that fraction of its rows (default all)");
  cmd->add_option("--stale", args->stale, "SENSOR:T: the sensor sends nothing from world time T on");
  cmd->add_option("--latency", args->latency, "Frames are this much older than the joint state [s]")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--dropout", args->dropout, "Extra probability that a ray has no return")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--spheres", args->spheres, "Obstacle spheres: arrival (default) or evidence")
      ->check(CLI::IsMember({"arrival", "evidence"}));
  cmd->add_option("--base-velocity", args->base_velocity, "vx,vy: the platform drives at this velocity [m/s]");
  cmd->add_flag("--json", args->json, "Print JSON");
  cmd->add_option("--out", args->out, "Write DIR/coverage.ot and DIR/map.ot (octovis)");
  cmd->callback([args] {
    const robot::Model model = robot::LoadRobot(args->robot);
    const perception::SensorRig rig = perception::LoadSensorRig(args->rig, model);
    const perception::World world = perception::LoadWorld(args->world);
    pipeline::AuditOptions options;
    options.steps = args->steps;
    options.t0_s = RequireInRange(args->t0, -1e6, 1e6, "--t0");
    options.monitor.resolution_m = args->resolution;
    options.monitor.floor_z_m = 0.1;  // as vigil sim: the grid starts 10 cm above the floor
    options.monitor.fusion.spheres =
        args->spheres == "evidence" ? fusion::ObstacleSpheres::kEvidence : fusion::ObstacleSpheres::kArrival;
    for (const std::string& b : args->blind) {
      const auto [name, fraction] = NameAndValue(b, "--blind", false, 1.0);
      options.blind[name] = fraction;
    }
    for (const std::string& s : args->stale) {
      const auto [name, t] = NameAndValue(s, "--stale", true, 0.0);
      options.stale_after_s[name] = t;
    }
    options.latency_s = args->latency;
    options.dropout = args->dropout;
    if (!args->base_velocity.empty()) {
      const Eigen::VectorXd v = ParseNumberList(args->base_velocity, "--base-velocity");
      if (v.size() != 2) throw InputError("--base-velocity: expected vx,vy");
      options.base_velocity_mps = v.head<2>();
      for (int a = 0; a < 2; ++a) RequireInRange(v[a], -10.0, 10.0, "--base-velocity");
    }
    options.out = args->out;
    const pipeline::AuditResult r = pipeline::RunAudit(model, rig, world, options);
    if (args->json) {
      nlohmann::ordered_json j;
      j["false_free_cells"] = r.false_free_cells;
      j["invisible_obstacle_cells"] = r.invisible_obstacle_cells;
      j["true_obstacle_cells"] = r.true_obstacle_cells;
      j["reported_obstacle_cells"] = r.reported_obstacle_cells;
      j["coverage"] = {{"monitored_cells", r.monitored_cells}, {"seen_by_1", r.covered_once},
                       {"seen_by_2", r.covered_twice}};
      j["blinded_sensors"] = r.blinded_sensors;
      j["steps"] = r.steps;
      std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    } else {
      std::cout << "audit of " << args->world << " over " << r.steps << " steps at " << args->resolution
                << " m (worst step):\n"
                << "  false free cells          " << r.false_free_cells << "\n"
                << "  invisible obstacle cells  " << r.invisible_obstacle_cells << "\n"
                << "  true obstacle cells       " << r.true_obstacle_cells << "\n"
                << "  reported obstacle cells   " << r.reported_obstacle_cells << "\n"
                << "  monitored cells           " << r.monitored_cells << " (seen by >= 1 sensor: "
                << r.covered_once << ", by >= 2: " << r.covered_twice << ")\n"
                << "  blinded sensors           " << (r.blinded_sensors.empty() ? "none" : "") ;
      for (size_t i = 0; i < r.blinded_sensors.size(); ++i) std::cout << (i ? ", " : "") << r.blinded_sensors[i];
      std::cout << "\n";
      for (size_t i = 0; i < std::min<size_t>(5, r.failures_W.size()); ++i) {
        std::cout << "  failing cell at " << r.failures_W[i].transpose() << "\n";
      }
    }
    std::cout.flush();
    if (r.false_free_cells > 0 || r.invisible_obstacle_cells > 0) std::exit(3);
  });
}

}  // namespace vigil::apps
