// `vigil paper-table --out DIR`: runs the paper's Section V scenarios with
// the NMPC (and both baselines on the static case-4 and human scenarios)
// and prints a Markdown table beside the paper's numbers. The README's
// table is this command's output.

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
};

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
}  // namespace

void RegisterPaperCommand(CLI::App& app) {
  auto args = std::make_shared<PaperArgs>();
  CLI::App* cmd = app.add_subcommand(
      "paper-table", "Run the paper's Section V scenarios (NMPC and both baselines) and print the README's table");
  cmd->add_option("--out", args->out, "Folder for each run's metrics and summary");
  cmd->add_option("--steps", args->steps, "Stop every run after this many steps")->check(CLI::Range(1, 1000000));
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
    std::cout << "| scenario | controller | max position error | max orientation error | min distance | "
                 "collisions | fallbacks | step median / p99 / max | paper (Section V) |\n"
              << "|---|---|---|---|---|---|---|---|---|\n";
    for (const Row& row : rows) {
      const pipeline::Scenario scenario = pipeline::LoadScenario(DataPath("scenarios/" + row.scenario + ".yaml"));
      pipeline::SimOptions options;
      options.out = std::filesystem::path(args->out) / (row.scenario + "_" + row.controller);
      if (row.controller != "nmpc") options.controller_override = DataPath("controllers/" + row.controller + ".yaml");
      options.max_steps = args->steps;
      const pipeline::SimSummary s = pipeline::RunSimulation(scenario, options).front();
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
  });
}

}  // namespace vigil::apps
