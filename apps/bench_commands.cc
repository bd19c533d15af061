// `vigil bench <what>`: every benchmark prints a table, or with --json the
// common JSON form of bench/harness.h.

#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "bench/control_bench.h"
#include "bench/kinematics_bench.h"
#include "bench/monitoring_bench.h"
#include "bench/selffilter_bench.h"
#include "robot/loader.h"

namespace vigil::apps {

namespace {

struct KinematicsArgs {
  std::string robot = DefaultRobotPath();
  bool json = false;
  int iterations = 20000;
};

void Print(const bench::Report& report, bool json) {
  if (json) {
    std::cout << report.ToJson().dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  } else {
    std::cout << report.ToTable();
  }
}

// The options of every benchmark that runs on a simulated frame set.
void AddFrameSetOptions(CLI::App& command, bench::FrameSetSource& source, bool& json) {
  source.robot = DefaultRobotPath();
  source.rig = DefaultRigPath();
  source.world = DataPath("worlds/cell.yaml");
  command.add_option("--robot", source.robot, "Robot YAML");
  command.add_option("--rig", source.rig, "Sensor rig YAML");
  command.add_option("--world", source.world, "World YAML the frames are simulated in");
  command.add_option("--time", source.time_s, "World time [s]");
  command.add_option("--threads", source.threads, "TBB threads")->check(CLI::Range(1, 256));
  command.add_flag("--json", json, "Print JSON");
}

}  // namespace

void RegisterBenchCommands(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "Measure the speed of a stage");
  bench->require_subcommand(1);

  auto args = std::make_shared<KinematicsArgs>();
  CLI::App* kinematics = bench->add_subcommand(
      "kinematics",
      "FK of all links + all sphere centres + their Jacobians, per configuration, one thread");
  kinematics->add_option("robot", args->robot, "Robot YAML (default: the embedded robot)");
  kinematics->add_flag("--json", args->json, "Print JSON");
  kinematics->add_option("--iterations", args->iterations, "Timed calls per result")
      ->check(CLI::Range(100, 10000000));
  kinematics->callback([args] {
    robot::RobotLoadOptions options;
    options.load_meshes = false;
    const robot::Model model = robot::LoadRobot(args->robot, options);
    bench::KinematicsBenchOptions bench_options;
    bench_options.iterations = args->iterations;
    Print(bench::RunKinematicsBench(model, bench_options), args->json);
  });

  auto sf = std::make_shared<bench::SelfFilterBenchOptions>();
  auto sf_json = std::make_shared<bool>(false);
  CLI::App* selffilter = bench->add_subcommand(
      "selffilter",
      "The robot self-filter on one frame set (2 depth cameras + 2 laser scanners) vs a raw "
      "Embree packet loop");
  AddFrameSetOptions(*selffilter, sf->source, *sf_json);
  selffilter->add_option("--iterations", sf->iterations, "Timed frame sets")->check(CLI::Range(10, 100000));
  selffilter->callback([sf, sf_json] { Print(bench::RunSelfFilterBench(*sf), *sf_json); });

  auto mon = std::make_shared<bench::MonitoringBenchOptions>();
  auto mon_json = std::make_shared<bool>(false);
  CLI::App* monitoring = bench->add_subcommand(
      "monitoring",
      "The whole monitoring of one frame set at 10 and 5 cm, by stage, vs an OctoMap ray-casting "
      "reference");
  AddFrameSetOptions(*monitoring, mon->source, *mon_json);
  monitoring->add_option("--iterations", mon->iterations, "Timed frame sets")->check(CLI::Range(5, 100000));
  monitoring->add_option("--reference-iterations", mon->reference_iterations, "Timed reference runs")
      ->check(CLI::Range(1, 1000));
  monitoring->callback([mon, mon_json] { Print(bench::RunMonitoringBench(*mon), *mon_json); });

  auto ctl = std::make_shared<bench::ControlBenchOptions>();
  auto ctl_json = std::make_shared<bool>(false);
  ctl->robot = DefaultRobotPath();
  ctl->controller = DataPath("controllers/nmpc.yaml");
  CLI::App* control = bench->add_subcommand(
      "control",
      "Closed-loop NMPC runs past static obstacles (cases 1-4) and an approaching obstacle, Ipopt "
      "option variants, and the two baselines; one thread");
  control->add_option("--robot", ctl->robot, "Robot YAML");
  control->add_option("--controller", ctl->controller, "Controller YAML (NMPC and baseline settings)");
  control->add_option("--variant-steps", ctl->variant_steps, "Steps each Ipopt variant runs")
      ->check(CLI::Range(1, 100000));
  control->add_option("--variant-rounds", ctl->variant_rounds, "Round-robin repeats of the variants")
      ->check(CLI::Range(1, 100));
  control->add_option("--steps", ctl->max_steps, "Steps of every run at most (default: whole scenarios)")
      ->check(CLI::Range(1, 100000));
  control->add_flag("!--no-variants", ctl->variants, "Skip the Ipopt option variants");
  control->add_flag("!--no-baselines", ctl->baselines, "Skip the baselines");
  control->add_option("--backends", ctl->backends, "NMPC backends to run: both (with their ratios), ipopt or sqp")
      ->check(CLI::IsMember({"both", "ipopt", "sqp"}));
  control->add_option("--runs", ctl->runs, "Closed-loop runs to time (default: all)")
      ->check(CLI::IsMember({"static_case1", "static_case2", "static_case3", "static_case4", "approach_case4"}));
  control->add_flag("--json", *ctl_json, "Print JSON");
  control->callback([ctl, ctl_json] { Print(bench::RunControlBench(*ctl), *ctl_json); });

  RegisterBenchPipelineCommand(*bench);
}

}  // namespace vigil::apps
