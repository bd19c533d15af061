// `vigil bench <what>`: every benchmark prints a table, or with --json the
// common JSON form of bench/harness.h.

#include <iostream>
#include <memory>

#include "apps/commands.h"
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
    std::cout << report.ToJson().dump(2) << "\n";
  } else {
    std::cout << report.ToTable();
  }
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
  sf->robot = DefaultRobotPath();
  sf->rig = DefaultRigPath();
  sf->world = DataPath("worlds/cell.yaml");
  CLI::App* selffilter = bench->add_subcommand(
      "selffilter",
      "The robot self-filter on one frame set (2 depth cameras + 2 laser scanners) vs a raw "
      "Embree packet loop");
  selffilter->add_option("--robot", sf->robot, "Robot YAML");
  selffilter->add_option("--rig", sf->rig, "Sensor rig YAML");
  selffilter->add_option("--world", sf->world, "World YAML the frames are simulated in");
  selffilter->add_option("--time", sf->time_s, "World time [s]");
  selffilter->add_option("--iterations", sf->iterations, "Timed frame sets")->check(CLI::Range(10, 100000));
  selffilter->add_option("--threads", sf->threads, "TBB threads")->check(CLI::Range(1, 256));
  selffilter->add_flag("--json", *sf_json, "Print JSON");
  selffilter->callback([sf, sf_json] { Print(bench::RunSelfFilterBench(*sf), *sf_json); });

  auto mon = std::make_shared<bench::MonitoringBenchOptions>();
  auto mon_json = std::make_shared<bool>(false);
  mon->robot = DefaultRobotPath();
  mon->rig = DefaultRigPath();
  mon->world = DataPath("worlds/cell.yaml");
  CLI::App* monitoring = bench->add_subcommand(
      "monitoring",
      "The whole monitoring of one frame set at 10 and 5 cm, by stage, vs an OctoMap ray-casting "
      "reference");
  monitoring->add_option("--robot", mon->robot, "Robot YAML");
  monitoring->add_option("--rig", mon->rig, "Sensor rig YAML");
  monitoring->add_option("--world", mon->world, "World YAML the frames are simulated in");
  monitoring->add_option("--time", mon->time_s, "World time [s]");
  monitoring->add_option("--iterations", mon->iterations, "Timed frame sets")->check(CLI::Range(5, 100000));
  monitoring->add_option("--reference-iterations", mon->reference_iterations, "Timed reference runs")
      ->check(CLI::Range(1, 1000));
  monitoring->add_option("--threads", mon->threads, "TBB threads")->check(CLI::Range(1, 256));
  monitoring->add_flag("--json", *mon_json, "Print JSON");
  monitoring->callback([mon, mon_json] { Print(bench::RunMonitoringBench(*mon), *mon_json); });
}

}  // namespace vigil::apps
