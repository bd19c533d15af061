// `vigil paper-table --out DIR`: runs the paper's Section V scenarios with
// the NMPC (and both baselines on the static case-4 and human scenarios)
// and prints a Markdown table beside the paper's numbers; then the
// clearance trade-off of paper_human: each controller swept over the two
// settings that trade tracking error for clearance, so that the NMPC and
// the potential field can be compared at equal or larger clearance. The
// README's tables are this command's output.

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "apps/commands.h"
#include "pipeline/sim.h"

namespace vigil::apps {

namespace {
struct PaperArgs {
  std::string out = "out/paper";
  int steps = -1;
  bool tradeoff = true;
  int seeds = 1;
  std::string only;  // run only the rows of this scenario
};

// Seed k of a --seeds set: the sensor noise's seed (the scenario's + k) and
// the person's timing, the world's clock shifted within ±1 s (a
// low-discrepancy sequence; seed 0 keeps the scenario's own timing).
double WorldOffset(int k) {
  if (k == 0) return 0.0;
  const double golden = 0.6180339887498949;
  const double u = k * golden - std::floor(k * golden);
  return 2.0 * u - 1.0;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string Cm(double m) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << 100 * m << " cm";
  return s.str();
}
std::string Num(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}
// One point of the clearance trade-off: a controller with two of its
// settings changed from its shipped YAML (the NMPC: c_i of eq. (21) and how
// far beyond d_min its cost reaches; the potential field: the repulsion
// gain η and its influence distance ρ0).
struct TradeoffPoint {
  std::string controller;  ///< nmpc | potential_field
  double first = 0, second = 0;
  double min_distance_m = 0, max_error_m = 0;

  std::string Setting() const {
    return controller == "nmpc" ? "c_obstacle " + Num(first, 3) + ", range " + Num(second, 1) + " m"
                                : "eta " + Num(first, 2) + ", rho0 " + Num(second, 1) + " m";
  }
  void Apply(control::ControllerConfig& config) const {
    if (controller == "nmpc") {
      config.nmpc.nmpc.c_obstacle = first;
      config.nmpc.nmpc.obstacle_cost_range_m = second;
    } else {
      config.potential_field.eta = first;
      config.potential_field.rho0_m = second;
    }
  }
  bool IsShipped(const control::ControllerConfig& shipped) const {
    return controller == "nmpc" ? first == shipped.nmpc.nmpc.c_obstacle &&
                                      second == shipped.nmpc.nmpc.obstacle_cost_range_m
                                : first == shipped.potential_field.eta && second == shipped.potential_field.rho0_m;
  }
};

std::vector<TradeoffPoint> TradeoffPoints() {
  std::vector<TradeoffPoint> points;
  for (const auto& [c, range] : std::vector<std::pair<double, double>>{{0.1, 0.1},
                                                                        {0.001, 0.4},
                                                                        {0.003, 0.3},
                                                                        {0.003, 0.4},
                                                                        {0.003, 0.7},
                                                                        {0.006, 0.4},
                                                                        {0.01, 0.3},
                                                                        {0.01, 0.4},
                                                                        {0.01, 0.5},
                                                                        {0.02, 0.4}}) {
    points.push_back({"nmpc", c, range});
  }
  for (const auto& [eta, rho0] : std::vector<std::pair<double, double>>{
           {0.0, 0.4}, {0.01, 0.4}, {0.02, 0.4}, {0.04, 0.4}, {0.02, 0.5}, {0.02, 0.6}, {0.08, 0.5}}) {
    points.push_back({"potential_field", eta, rho0});
  }
  return points;
}

void PrintTradeoff(const PaperArgs& args) {
  const pipeline::Scenario scenario = pipeline::LoadScenario(DataPath("scenarios/paper_human.yaml"));
  std::vector<TradeoffPoint> points = TradeoffPoints();
  for (size_t i = 0; i < points.size(); ++i) {
    pipeline::SimOptions options;
    options.out = std::filesystem::path(args.out) / "tradeoff" / (points[i].controller + "_" + std::to_string(i));
    options.controller_override = DataPath("controllers/" + points[i].controller + ".yaml");
    options.adjust_controller = [&point = points[i]](control::ControllerConfig& config) { point.Apply(config); };
    options.max_steps = args.steps;
    options.report = false;
    options.compare_without_people = false;
    const pipeline::SimSummary s = pipeline::RunSimulation(scenario, options).front();
    points[i].min_distance_m = s.min_distance_m;
    points[i].max_error_m = s.max_position_error_m;
  }
  std::cout << "\n| `paper_human` | setting | min distance | max position error | the NMPC's smallest error at "
               "≥ this distance |\n|---|---|---|---|---|\n";
  const control::ControllerConfig shipped_nmpc = control::LoadControllerConfig(DataPath("controllers/nmpc.yaml"));
  const control::ControllerConfig shipped_field =
      control::LoadControllerConfig(DataPath("controllers/potential_field.yaml"));
  for (const TradeoffPoint& point : points) {
    const control::ControllerConfig& shipped = point.controller == "nmpc" ? shipped_nmpc : shipped_field;
    std::string versus;
    if (point.controller != "nmpc") {
      const TradeoffPoint* best = nullptr;
      for (const TradeoffPoint& other : points) {
        if (other.controller == "nmpc" && other.min_distance_m >= point.min_distance_m &&
            (!best || other.max_error_m < best->max_error_m)) {
          best = &other;
        }
      }
      versus = !best ? "none reaches it"
                     : Cm(best->max_error_m) + " (" + best->Setting() + "): " +
                           (best->max_error_m < point.max_error_m ? "closer" : "not closer");
    }
    std::cout << "| " << point.controller << " | " << point.Setting() << (point.IsShipped(shipped) ? " (shipped)" : "")
              << " | " << Num(point.min_distance_m, 4) << " m | " << Cm(point.max_error_m) << " | " << versus << " |\n"
              << std::flush;
  }
}

}  // namespace

void RegisterPaperCommand(CLI::App& app) {
  auto args = std::make_shared<PaperArgs>();
  CLI::App* cmd = app.add_subcommand(
      "paper-table", "Run the paper's Section V scenarios (NMPC and both baselines) and print the README's table");
  cmd->add_option("--out", args->out, "Folder for each run's metrics and summary");
  cmd->add_option("--steps", args->steps, "Stop every run after this many steps")->check(CLI::Range(1, 1000000));
  cmd->add_flag("!--no-tradeoff", args->tradeoff, "Skip paper_human's clearance trade-off (17 more runs)");
  cmd->add_option("--seeds", args->seeds,
                  "Run every row over this many seeds (sensor noise and the person's timing, ±1 s) and print "
                  "median and worst")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--scenario", args->only, "Only the rows of this scenario (e.g. paper_human)");
  cmd->callback([args] {
    struct Row {
      std::string scenario, controller, paper;
    };
    const std::vector<Row> rows = {
        {"paper_static_case1", "nmpc", "1.6 cm"},
        {"paper_static_case2", "nmpc", "1.6 cm"},
        {"paper_static_case3", "nmpc", "1.1 cm"},
        {"paper_static_case4", "nmpc", "1.1 cm"},
        {"paper_static_case4", "potential_field", "–"},
        {"paper_static_case4", "separation_monitoring", "–"},
        {"paper_human", "nmpc", "3.2 cm, 3.1°, ≥ 27 cm"},
        {"paper_human", "potential_field", "–"},
        {"paper_human", "separation_monitoring", "–"},
    };
    std::vector<Row> selected;
    for (const Row& row : rows) {
      if (args->only.empty() || row.scenario == args->only) selected.push_back(row);
    }
    // A row's run: its folder, its controller, the step cap.
    const auto row_options = [&args](const Row& row) {
      pipeline::SimOptions options;
      options.out = std::filesystem::path(args->out) / (row.scenario + "_" + row.controller);
      if (row.controller != "nmpc") options.controller_override = DataPath("controllers/" + row.controller + ".yaml");
      options.max_steps = args->steps;
      return options;
    };
    if (args->seeds > 1) {
      std::cout << "| scenario | controller | max position error: median (best … worst) | min distance: median "
                   "(worst … best) | colliding steps | failsafe steps | stuck steps |\n"
                << "|---|---|---|---|---|---|---|\n";
      for (const Row& row : selected) {
        pipeline::Scenario scenario = pipeline::LoadScenario(DataPath("scenarios/" + row.scenario + ".yaml"));
        const std::uint64_t seed = scenario.seed;
        std::vector<double> error, distance;
        int collisions = 0, failsafe = 0, stuck = 0;
        for (int k = 0; k < args->seeds; ++k) {
          scenario.seed = seed + static_cast<std::uint64_t>(k);
          pipeline::SimOptions options = row_options(row);
          options.out /= "seed_" + std::to_string(k);
          options.report = false;
          options.compare_without_people = false;
          options.world_time_offset_s = WorldOffset(k);
          const pipeline::SimSummary s = pipeline::RunSimulation(scenario, options).front();
          error.push_back(s.max_position_error_m);
          distance.push_back(s.min_distance_m);
          collisions += s.collisions;
          failsafe += s.failsafe_steps;
          stuck += s.stuck_steps;
        }
        const auto [e_lo, e_hi] = std::minmax_element(error.begin(), error.end());
        const auto [d_lo, d_hi] = std::minmax_element(distance.begin(), distance.end());
        std::cout << "| `" << row.scenario << "` | " << row.controller << " | " << Cm(Median(error)) << " ("
                  << Cm(*e_lo) << " … " << Cm(*e_hi) << ") | " << Num(Median(distance), 3) << " m ("
                  << Num(*d_lo, 3) << " … " << Num(*d_hi, 3) << " m) | " << collisions << " | " << failsafe << " | "
                  << stuck << " |\n"
                  << std::flush;
      }
      std::cout << "\n" << args->seeds << " seeds per row: sensor noise and the person's timing (±1 s).\n";
      return;
    }
    std::cout << "| scenario | controller | max position error | max orientation error | min distance | "
                 "collisions | fallbacks | step median / p99 / max | paper (Section V) |\n"
              << "|---|---|---|---|---|---|---|---|---|\n";
    for (const Row& row : selected) {
      const pipeline::Scenario scenario = pipeline::LoadScenario(DataPath("scenarios/" + row.scenario + ".yaml"));
      const pipeline::SimSummary s = pipeline::RunSimulation(scenario, row_options(row)).front();
      std::array<double, 3> total{0, 0, 0};
      for (const auto& [name, st] : s.stages) {
        if (name == "total") total = st;
      }
      std::cout << "| `" << row.scenario << "` | " << row.controller << " | " << Cm(s.max_position_error_m) << " | "
                << Num(s.max_orientation_error_deg, 2) << "° | " << Num(s.min_distance_m, 3) << " m | "
                << s.collisions << " | " << s.fallbacks << " | " << Num(total[0], 1) << " / " << Num(total[1], 1)
                << " / " << Num(total[2], 1) << " ms | " << row.paper << " |\n"
                << std::flush;
    }
    std::cout << "\nPaper: < 60 ms per control step (2.8 GHz i7). Vigil's step: the whole pipeline "
                 "(self-filter to controller), one process, 2 threads, this machine.\n";
    if (args->tradeoff) PrintTradeoff(*args);
  });
}

}  // namespace vigil::apps
