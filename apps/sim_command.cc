// `vigil sim <scenario.yaml> --out DIR`: the closed loop in simulation
// (pipeline/sim.h) — simulated sensors, the whole pipeline, the robot
// integrated kinematically — with per-step metrics and a summary.

#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "bench/harness.h"
#include "pipeline/sim.h"
#include "robot/errors.h"

namespace vigil::apps {

namespace {
struct SimArgs {
  std::string scenario;
  std::string out;
  std::string controller;
  int runs = 1;
  int first_run = 0;
  int steps = -1;
  bool overlap = false;
};
}  // namespace

void RegisterSimCommand(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* sim = app.add_subcommand(
      "sim", "Run a scenario in closed loop: simulated sensors, perception and the controller; writes "
             "DIR/metrics.csv and DIR/summary.json");
  sim->add_option("scenario", args->scenario, "Scenario YAML (data/scenarios/)")->required();
  sim->add_option("--out", args->out, "Output folder")->required();
  sim->add_option("--controller", args->controller, "Controller YAML instead of the scenario's");
  sim->add_option("--runs", args->runs, "Seeded runs of a random scenario")->check(CLI::Range(1, 100000));
  sim->add_option("--first-run", args->first_run,
                  "Start a random set at this run (reproduces one run of a set: --first-run 8 --runs 1)")
      ->check(CLI::Range(0, 100000));
  sim->add_option("--steps", args->steps, "Stop after this many steps")->check(CLI::Range(1, 10000000));
  sim->add_flag("--overlap", args->overlap,
                "Run the controller on the previous step's map, aged, while this step's frames are processed");
  sim->callback([args] {
    const pipeline::Scenario scenario = pipeline::LoadScenario(args->scenario);
    if (args->first_run > 0 && !scenario.random.enabled) {
      throw InputError(args->scenario + ": --first-run: the scenario has no random: block, so it has one run");
    }
    pipeline::SimOptions options;
    options.out = args->out;
    options.controller_override = args->controller;
    options.runs = args->runs;
    options.first_run = args->first_run;
    options.max_steps = args->steps;
    options.overlap = args->overlap;
    options.progress = isatty(STDERR_FILENO);
    const std::vector<pipeline::SimSummary> summaries = pipeline::RunSimulation(scenario, options);
    int collisions = 0;
    double max_error = 0, min_distance = 1e9;
    for (const auto& s : summaries) {
      collisions += s.collisions;
      max_error = std::max(max_error, s.max_position_error_m);
      min_distance = std::min(min_distance, s.min_distance_m);
    }
    std::cout << scenario.name << ": " << summaries.size() << " run(s), max position error "
              << 100 * max_error << " cm, min distance " << min_distance << " m, " << collisions
              << " colliding steps; wrote " << args->out << "/metrics.csv, summary.json and report.html\n";
  });
}

void RegisterBenchPipelineCommand(CLI::App& bench) {
  struct Args {
    std::string scenario = DataPath("scenarios/paper_human.yaml");
    int steps = 200;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = bench.add_subcommand(
      "pipeline", "The throughput of every pipeline stage over a simulated closed-loop sequence (default: paper_human)");
  cmd->add_option("--scenario", args->scenario, "Scenario YAML");
  cmd->add_option("--steps", args->steps, "Control steps")->check(CLI::Range(1, 1000000));
  cmd->add_flag("--json", args->json, "Print JSON");
  cmd->callback([args] {
    const pipeline::Scenario scenario = pipeline::LoadScenario(args->scenario);
    pipeline::SimOptions options;
    options.out = std::filesystem::temp_directory_path() / ("vigil_bench_pipeline_" + std::to_string(getpid()));
    options.max_steps = args->steps;
    options.progress = isatty(STDERR_FILENO);
    options.report = false;
    // In sequence, then with the controller overlapping the monitoring
    // (PipelineOptions::overlap), on the same scenario in this process.
    const pipeline::SimSummary s = pipeline::RunSimulation(scenario, options).front();
    options.overlap = true;
    const pipeline::SimSummary o = pipeline::RunSimulation(scenario, options).front();
    std::filesystem::remove_all(options.out);
    bench::Report report;
    report.benchmark = "pipeline";
    for (const auto& [name, st] : s.stages) report.results.push_back({name, "ms", st[0], st[1], st[2], s.steps});
    for (const auto& [name, st] : o.stages) {
      if (name == "control" || name == "total") report.results.push_back({"overlap_" + name, "ms", st[0], st[1], st[2], o.steps});
    }
    report.AddRatio("overlap_total", "total");
    for (const auto& [prefix, run] : {std::pair{std::string(), &s}, std::pair{std::string("overlap_"), &o}}) {
      report.metrics.push_back({prefix + "steps", double(run->steps)});
      report.metrics.push_back(
          {prefix + "steps_per_s_at_median", run->stages.empty() ? 0.0 : 1000.0 / run->stages.back().second[0]});
      report.metrics.push_back({prefix + "max_position_error_m", run->max_position_error_m});
      report.metrics.push_back({prefix + "min_distance_m", run->min_distance_m});
      report.metrics.push_back({prefix + "collisions", double(run->collisions)});
      report.metrics.push_back({prefix + "fallbacks", double(run->fallbacks)});
    }
    if (args->json) {
      std::cout << report.ToJson().dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    } else {
      std::cout << report.ToTable();
    }
  });
}

}  // namespace vigil::apps
