// `vigil bench <what>`: every benchmark prints a table, or with --json the
// common JSON form of bench/harness.h.

#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "bench/kinematics_bench.h"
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
}

}  // namespace vigil::apps
