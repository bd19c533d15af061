// End-to-end tests of the `vigil` command: output formats, and one clear
// stderr line plus a non-zero exit for every kind of bad input.

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "robot/kinematics.h"
#include "robot/loader.h"
#include "tests/robot/toy_robot.h"
#include "tests/default_robot.h"
#include "tests/test_utils.h"

namespace vigil {
namespace {

using nlohmann::json;
using testing::TempDir;

struct Output {
  int exit_code = -1;
  std::string out;
  std::string err;
};

class CliTest : public ::testing::Test {
 protected:
  Output Run(const std::string& args) {
    const std::string command = std::string(VIGIL_BINARY) + " " + args + " >" +
                                (dir_ / "stdout").string() + " 2>" + (dir_ / "stderr").string() +
                                " </dev/null";
    const int status = std::system(command.c_str());
    Output output;
    output.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    output.out = testing::ReadFile(dir_ / "stdout");
    output.err = testing::ReadFile(dir_ / "stderr");
    return output;
  }

  // Bad input: a non-zero exit and exactly one stderr line with every part.
  void ExpectOneLineError(const std::string& args, const std::vector<std::string>& parts) {
    SCOPED_TRACE("vigil " + args);
    const Output output = Run(args);
    EXPECT_NE(output.exit_code, 0);
    EXPECT_NE(output.exit_code, -1) << "crashed";
    EXPECT_EQ(std::count(output.err.begin(), output.err.end(), '\n'), 1) << output.err;
    EXPECT_EQ(output.err.rfind("vigil: error: ", 0), 0u) << output.err;
    for (const std::string& part : parts) {
      EXPECT_NE(output.err.find(part), std::string::npos) << output.err << "missing: " << part;
    }
  }

  // A report opens offline in Debian's headless Chromium: no console
  // errors, the page's script writes `status` into #status, and a
  // screenshot is not blank (over `min_png_bytes`).
  void ExpectDrawnInChromium(const std::filesystem::path& html, const std::string& status, size_t min_png_bytes) {
    SCOPED_TRACE(html.string());
    ASSERT_TRUE(std::filesystem::exists(html));
    const std::string browser = "chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=" +
                                (dir_.path() / "chromium").string() + " --window-size=1200,1600 ";
    const std::string page = "file://" + std::filesystem::absolute(html).string();
    const std::string dom_log = (dir_.path() / "dom.log").string();
    ASSERT_EQ(std::system((browser + "--enable-logging=stderr --v=0 --dump-dom " + page + " >" +
                           (dir_.path() / "dom.html").string() + " 2>" + dom_log).c_str()), 0);
    const std::string dom = testing::ReadFile(dir_.path() / "dom.html");
    EXPECT_NE(dom.find(status), std::string::npos) << dom.substr(0, 400);
    const std::string log = testing::ReadFile(dom_log);
    EXPECT_EQ(log.find("Uncaught"), std::string::npos) << log;
    EXPECT_EQ(log.find(":CONSOLE"), std::string::npos) << log;  // nothing written to the console
    const std::filesystem::path png = dir_.path() / "shot.png";
    std::filesystem::remove(png);
    ASSERT_EQ(std::system((browser + "--screenshot=" + png.string() + " " + page + " >/dev/null 2>&1").c_str()), 0);
    ASSERT_TRUE(std::filesystem::exists(png));
    EXPECT_GT(std::filesystem::file_size(png), min_png_bytes);
  }

  TempDir dir_;
};

TEST_F(CliTest, RobotCheckPrintsCountsOfTheDefaultRobot) {
  const Output output = Run("robot check");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  EXPECT_EQ(output.err, "");
  for (const char* part : {"dof            10", "base_yaw", "iiwa_joint_7", "links          11",
                           "spheres        58", "self-collision 1044 sphere pairs"}) {
    EXPECT_NE(output.out.find(part), std::string::npos) << output.out << "missing: " << part;
  }
}

TEST_F(CliTest, RobotCheckJson) {
  const Output output = Run(std::string("robot check ") + VIGIL_DEFAULT_ROBOT + " --json");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);
  EXPECT_EQ(j["dof"], 10);
  EXPECT_EQ(j["joints"].size(), 10u);
  EXPECT_EQ(j["joints"][0]["lower"], nullptr);  // the omni base is unbounded
  EXPECT_EQ(j["joints"][3]["acceleration"], 8.57);
  EXPECT_EQ(j["spheres"], 58);
  EXPECT_EQ(j["self_collision_pairs"], 1044);
  EXPECT_EQ(j["home_self_collision"]["violations"], 0);
}

TEST_F(CliTest, RobotFkJsonMatchesTheLibrary) {
  const std::string q = "0.5,-0.25,1.0,0.1,0.6,-0.2,-1.4,0.3,0.8,-0.5";
  const Output output = Run("robot fk --q=" + q + " --json");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);

  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  Eigen::VectorXd qv(10);
  qv << 0.5, -0.25, 1.0, 0.1, 0.6, -0.2, -1.4, 0.3, 0.8, -0.5;
  robot::ForwardKinematics(model, data, qv);
  const robot::Pose ee = robot::EndEffectorPose(model, data);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(j["ee"]["p"][i].get<double>(), ee.p[i], 1e-12);
  EXPECT_NEAR(j["ee"]["quat_wxyz"][0].get<double>(), ee.quat.w(), 1e-12);
  EXPECT_NEAR(j["ee"]["quat_wxyz"][3].get<double>(), ee.quat.z(), 1e-12);
  EXPECT_EQ(j["links"].size(), 11u);
  EXPECT_EQ(j["links"]["iiwa_link_ee"], j["ee"]);
  EXPECT_EQ(j["links"]["base_footprint"]["p"], json::array({0.5, -0.25, 0.0}));
}

TEST_F(CliTest, RobotFkOnABareUrdfWithOmniBase) {
  const auto urdf = dir_.Write("toy.urdf", testing::ToyUrdf());
  // Hand-computed in tests/robot/kinematics_test.cc: ee at (0, 2.2, 0.25).
  const Output output = Run("robot fk --urdf " + urdf.string() +
                            " --ee ee --base omni --json --q "
                            "1,2,1.5707963267948966,1.5707963267948966,1.5707963267948966,0.25");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);
  EXPECT_NEAR(j["ee"]["p"][0].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(j["ee"]["p"][1].get<double>(), 2.2, 1e-12);
  EXPECT_NEAR(j["ee"]["p"][2].get<double>(), 0.25, 1e-12);
  EXPECT_EQ(j["links"].size(), 6u);  // the URDF's links, not the base's virtual frames

  const Output text = Run("robot fk --urdf " + urdf.string() + " --ee ee --q=-1,0,0.5");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("end effector (ee)"), std::string::npos) << text.out;
}

TEST_F(CliTest, BenchKinematicsJsonHasTheCommonForm) {
  const Output output = Run("bench kinematics --json --iterations 200");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);
  EXPECT_EQ(j["benchmark"], "kinematics");
  ASSERT_GE(j["results"].size(), 4u);
  for (const json& r : j["results"]) {
    for (const char* key : {"name", "unit", "median", "p99", "max", "n"}) {
      EXPECT_TRUE(r.contains(key)) << key;
    }
    EXPECT_LE(r["median"].get<double>(), r["p99"].get<double>());
    EXPECT_LE(r["p99"].get<double>(), r["max"].get<double>());
  }
  ASSERT_EQ(j["ratios"].size(), 1u);
  EXPECT_EQ(j["ratios"][0]["baseline"], "reference_fk_spheres_jacobians");
}

TEST_F(CliTest, BenchControlJsonReportsEveryCase) {
  const Output output = Run("bench control --json --steps 3 --variant-steps 2 --no-baselines");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);
  EXPECT_EQ(j["benchmark"], "control");
  std::set<std::string> names;
  for (const json& r : j["results"]) names.insert(r["name"].get<std::string>());
  // Both backends, each name prefixed by its backend (issue: sqp_ and ipopt_).
  for (const std::string backend : {"ipopt_", "sqp_"}) {
    for (const char* name : {"static_case1_step", "static_case2_step", "static_case3_step", "static_case4_step",
                             "static_case4_step_with_shield", "approach_case4_step"}) {
      EXPECT_TRUE(names.count(backend + name)) << backend + name;
    }
  }
  for (const char* name : {"variant_configured_step", "variant_hessian_limited_memory_step"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
  std::set<std::string> metrics;
  for (const auto& [name, value] : j["metrics"].items()) metrics.insert(name);
  for (const std::string backend : {"ipopt_", "sqp_"}) {
    for (const char* metric : {"static_case4_fallbacks", "static_case4_max_position_error_m",
                               "static_case4_min_clearance_m", "static_case4_constraint_violations",
                               "static_case4_iterations_mean", "approach_case4_steps_over_budget"}) {
      EXPECT_TRUE(metrics.count(backend + metric)) << backend + metric;
    }
  }
  EXPECT_TRUE(metrics.count("sqp_static_case4_qp_iterations_mean"));
  std::set<std::string> ratios;
  for (const json& r : j["ratios"]) ratios.insert(r["name"].get<std::string>() + "/" + r["baseline"].get<std::string>());
  EXPECT_TRUE(ratios.count("sqp_static_case4_step_with_shield/ipopt_static_case4_step_with_shield"));
  EXPECT_GE(j["ratios"].size(), 5u);
}

TEST_F(CliTest, SimWritesMetricsAndASummary) {
  const std::filesystem::path out = dir_.path() / "sim";
  const Output output =
      Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/paper_static_case4.yaml --steps 4 --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const std::string csv = testing::ReadFile(out / "metrics.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 4 steps
  for (const char* column : {"position_error_m", "orientation_error_deg", "min_distance_m", "source",
                             "self_filter_ms", "classification_ms", "control_ms", "total_ms"}) {
    EXPECT_NE(csv.find(column), std::string::npos) << column;
  }
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["scenario"], "paper_static_case4");
  EXPECT_EQ(j["steps"], 4);
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_EQ(j["fallbacks"], 0);  // the controller solves from the first step on
  EXPECT_GT(j["min_distance_m"].get<double>(), 0.3);
  EXPECT_LT(j["max_position_error_m"].get<double>(), 0.01);
  EXPECT_TRUE(j["stages_ms"].contains("nearest_pairs"));
  EXPECT_TRUE(j["stages_ms"].contains("control"));
}

// With the controller on the previous map (aged: every sphere grown by
// 1.6 m/s × Ts), the person who reaches into the path is still kept at
// the safety distance.
TEST_F(CliTest, SimWithOverlapKeepsThePersonAtTheSafetyDistance) {
  const std::filesystem::path out = dir_.path() / "overlap";
  const Output output =
      Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/paper_human.yaml --overlap --steps 120 --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["steps"], 120);
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_GE(j["min_distance_m"].get<double>(), 0.05);  // d_s
}

// --seeds: one row per controller with median and range over the seeds,
// each seed's run in its own folder; --scenario keeps only its rows.
TEST_F(CliTest, PaperTableOverSeedsPrintsMedianAndRange) {
  const Output output =
      Run("paper-table --seeds 2 --steps 2 --scenario paper_human --out " + (dir_.path() / "seeds").string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  for (const char* row : {"`paper_human` | nmpc |", "`paper_human` | potential_field |",
                          "`paper_human` | separation_monitoring |", "2 seeds per row"}) {
    EXPECT_NE(output.out.find(row), std::string::npos) << row << "\n" << output.out;
  }
  EXPECT_EQ(output.out.find("paper_static"), std::string::npos) << output.out;
  EXPECT_TRUE(std::filesystem::exists(dir_.path() / "seeds" / "paper_human_nmpc" / "seed_1" / "summary.json"));
}

TEST_F(CliTest, PaperTablePrintsARowPerRun) {
  const Output output = Run("paper-table --steps 1 --out " + (dir_.path() / "paper").string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  for (const char* row : {"`paper_static_case1` | nmpc", "`paper_static_case4` | potential_field",
                          "`paper_human` | nmpc", "`paper_human` | separation_monitoring"}) {
    EXPECT_NE(output.out.find(row), std::string::npos) << row << "\n" << output.out;
  }
  EXPECT_TRUE(std::filesystem::exists(dir_.path() / "paper" / "paper_human_nmpc" / "summary.json"));
  // The clearance trade-off: both shipped settings are among the swept
  // ones, and every potential-field row gets a verdict.
  for (const char* row : {"| nmpc | c_obstacle 0.006, range 0.4 m (shipped) |",
                          "| potential_field | eta 0.01, rho0 0.4 m (shipped) |"}) {
    EXPECT_NE(output.out.find(row), std::string::npos) << row << "\n" << output.out;
  }
  size_t verdicts = 0;
  for (size_t at = output.out.find("| potential_field | eta"); at != std::string::npos;
       at = output.out.find("| potential_field | eta", at + 1)) {
    const std::string line = output.out.substr(at, output.out.find('\n', at) - at);
    verdicts += line.find("closer |") != std::string::npos || line.find("none reaches it |") != std::string::npos;
  }
  EXPECT_EQ(verdicts, 7u) << output.out;
}

// report.html opens offline in Debian's headless Chromium: no console
// errors, the page's script reports every plot and the 3D view drawn, and
// a screenshot is not blank.
// The adversarial set's person who stops in the path, the whole run: the
// robot must not touch them (true geometry), its held failsafe never
// touching either, and it drives around them. Until the shield grew a
// turning base's capsule by the path's curvature (safety/shield.cc) it
// refused the base's detour and the robot waited in front of the person
// (29.7 cm, 35 stuck and 25 blocked steps); now it drives around them
// (35.6 cm largest error, 0.168 m, 0 stuck steps). Catches: a robot that
// drives into a person standing in its path, and a shield that refuses
// the detour again (stuck steps). A robot with no way around, stopped
// and reported blocked: SimADeadEndStopsTheRobotAndSaysItIsBlocked.
TEST_F(CliTest, SimAPersonWhoStopsInThePathIsDrivenAround) {
  const std::filesystem::path out = dir_.path() / "stops";
  const Output output =
      Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/adversarial_stops_in_path.yaml --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_EQ(j["failsafe_true_collisions"], 0);
  EXPECT_GT(j["min_true_distance_m"].get<double>(), 0.0);
  EXPECT_GT(j["max_position_error_m"].get<double>(), 0.1);  // the reference runs through the person
  EXPECT_LT(j["max_position_error_m"].get<double>(), 0.5);
  EXPECT_EQ(j["stuck_steps"], 0);
  EXPECT_EQ(j["unreported_stuck_steps"], 0);
}

// A wall across the path (data/scenarios/dead_end.yaml), the whole run,
// through the pipeline and the simulator's counting: the robot stops short
// of it without touching, and every stuck step is reported blocked (the
// first as the robot has been still for a second). Measured: 0.217 m
// closest, 34 stuck and 24 blocked steps, 0 unreported. Catches: the
// pipeline not passing the progress monitor's verdict on
// (out_.progress), the simulator not counting it (blocked_steps), and a
// robot that stops without saying so (unreported_stuck_steps would equal
// stuck_steps, as in the landed pipeline).
TEST_F(CliTest, SimADeadEndStopsTheRobotAndSaysItIsBlocked) {
  const std::filesystem::path out = dir_.path() / "dead_end";
  const Output output = Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/dead_end.yaml --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_EQ(j["failsafe_true_collisions"], 0);
  EXPECT_GT(j["min_true_distance_m"].get<double>(), 0.0);
  EXPECT_GT(j["stuck_steps"].get<int>(), 10);  // the wall does block it
  EXPECT_GT(j["blocked_steps"].get<int>(), 0);
  EXPECT_EQ(j["unreported_stuck_steps"], 0);
}

TEST_F(CliTest, SimReportDrawsInHeadlessChromium) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium is not installed (scripts/install-deps installs it)";
  }
  const std::filesystem::path out = dir_.path() / "report";
  const Output sim = Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/paper_human.yaml --steps 12 --out " + out.string());
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  ExpectDrawnInChromium(out / "report.html", "drawn: 5 plots, 12 steps, 3 3D frames", 20000);
}

// The recording reports of filter and replay (pipeline/recording_report.h):
// stage times, counts, sensors and a frame viewer, drawn in headless
// Chromium, and no controller plots without a reference. Fails if replay
// wrote the sim report again (its five controller plots, empty here), if
// the viewer got no frame, or if the page's script threw.
TEST_F(CliTest, RecordingReportsDrawInHeadlessChromium) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium is not installed (scripts/install-deps installs it)";
  }
  const Output filter = Run("filter " + std::string(VIGIL_DATA_DIR) + "/real/lbr_med7_zed2i/recording --robot " +
                            VIGIL_DATA_DIR "/robots/lbr_med7/lbr_med7.yaml --out " + (dir_ / "f").string());
  ASSERT_EQ(filter.exit_code, 0) << filter.err;
  ExpectDrawnInChromium(dir_ / "f/report.html", "drawn: 2 plots, 5 frames, 1 sensors, 5 views, 1 shown", 50000);
  const Output replay = Run(std::string("replay ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag --out " +
                            (dir_ / "r").string());
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  const std::string html = testing::ReadFile(dir_ / "r/report.html");
  EXPECT_EQ(html.find("Orientation error"), std::string::npos);  // no controller plots
  EXPECT_EQ(html.find("shadow controller"), std::string::npos);
  ExpectDrawnInChromium(dir_ / "r/report.html", "drawn: 2 plots, 360 frames, 1 sensors", 20000);
}

TEST_F(CliTest, BenchPipelineReportsEveryStage) {
  const Output output = Run("bench pipeline --json --steps 3");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);
  EXPECT_EQ(j["benchmark"], "pipeline");
  std::set<std::string> names;
  for (const json& r : j["results"]) {
    names.insert(r["name"].get<std::string>());
    EXPECT_EQ(r["n"], 3);
  }
  for (const char* stage : {"self_filter", "classification", "reachability", "fusion", "spheres", "nearest_pairs",
                            "monitoring", "control", "total", "overlap_control", "overlap_total"}) {
    EXPECT_TRUE(names.count(stage)) << stage;
  }
  EXPECT_FALSE(j["ratios"].empty());  // sequential total / overlapped total
}

TEST_F(CliTest, ReplayOfTheRealLaserBagWritesAReport) {
  const std::filesystem::path out = dir_.path() / "replay";
  const Output output =
      Run(std::string("replay ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  for (const char* file : {"last.ot", "last.bt", "summary.json", "report.html"}) {
    EXPECT_TRUE(std::filesystem::exists(out / file)) << file;
  }
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["steps"], 360);
  EXPECT_TRUE(j["timings_ms"].contains("total"));
  const std::string html = testing::ReadFile(out / "report.html");
  EXPECT_NE(html.find("\"views\":[{"), std::string::npos);
  // A broken reference file is one line naming it.
  const std::filesystem::path bad = dir_.Write("ref.yaml", "waypoints:\n  - {t: 1.0, offset: [0, 0]}\n");
  ExpectOneLineError(std::string("replay ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag --out " + out.string() +
                         " --reference " + bad.string(),
                     {"ref.yaml:2", "offset"});
}

// A second robot end to end: the fixed-base Med7 on a table with its
// fitted sphere model, the real camera pose, a person's hand in the
// end-effector's path. Fails if a 7-dof fixed-base robot did not run
// through the whole pipeline, or if it drove into the hand.
TEST_F(CliTest, Med7OnATableRunsWithoutCollisions) {
  const std::filesystem::path out = dir_.path() / "med7";
  const Output output = Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/med7_table.yaml --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["steps"], 200);
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_GT(j["min_distance_m"].get<double>(), 0.0);
  EXPECT_GT(j["fallbacks"].get<int>(), 0);  // it waits for the hand
}

// The Monte Carlo set's CI subset: two seeded random layouts, no collision.
// (The full set: vigil sim data/scenarios/random.yaml --runs 200.)
TEST_F(CliTest, RandomScenariosRunWithoutCollisions) {
  const std::filesystem::path out = dir_.path() / "random";
  const Output output =
      Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/random.yaml --runs 2 --steps 40 --out " + out.string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(testing::ReadFile(out / "summary.json"));
  EXPECT_EQ(j["runs"], 2);
  EXPECT_EQ(j["collisions"], 0);
  ASSERT_EQ(j["per_run"].size(), 2u);
  EXPECT_NE(j["per_run"][0]["min_distance_m"], j["per_run"][1]["min_distance_m"]);  // two layouts
}

// Random runs 8 and 149, where boxes stand 0.29 m beside the platform on
// both sides: the platform follows its reference (0.3 m in 3 s) and is
// never stuck. Before the camera footprint bounded the cell's own
// projection, both walls' faces were taken for the cells between them and
// the base, the base stood inside d_s of map obstacles on both sides and
// never moved (110 of 120 steps blocked, every solve out of time).
// `--first-run` reproduces one run of the set alone: same world, same noise.
TEST_F(CliTest, RandomRunsWithBoxesBesideThePlatformMove) {
  for (const int run : {8, 149}) {
    SCOPED_TRACE(run);
    const std::filesystem::path out = dir_.path() / ("random" + std::to_string(run));
    const Output output = Run(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/random.yaml --first-run " +
                              std::to_string(run) + " --runs 1 --steps 30 --out " + out.string());
    ASSERT_EQ(output.exit_code, 0) << output.err;
    const json j = json::parse(testing::ReadFile(out / "summary.json"));
    EXPECT_EQ(j["run"], run);
    EXPECT_EQ(j["collisions"], 0);
    EXPECT_EQ(j["stuck_steps"], 0);
    EXPECT_EQ(j["blocked_steps"], 0);
    EXPECT_LT(j["max_position_error_m"].get<double>(), 0.05);
    // The platform's x after the last step (metrics.csv's base_x).
    std::istringstream csv(testing::ReadFile(out / "metrics.csv"));
    std::string line, last;
    const auto fields = [](const std::string& row) {
      std::vector<std::string> out;
      std::istringstream in(row);
      for (std::string field; std::getline(in, field, ',');) out.push_back(field);
      return out;
    };
    std::getline(csv, line);
    const auto header = fields(line);
    const auto column = std::find(header.begin(), header.end(), "base_x") - header.begin();
    ASSERT_LT(column, static_cast<long>(header.size()));
    while (std::getline(csv, line)) last = line;
    EXPECT_GT(std::stod(fields(last).at(column)), 0.2);
  }
}

TEST_F(CliTest, SimBadScenariosGiveOneLine) {
  ExpectOneLineError("sim /nonexistent/s.yaml --out " + (dir_.path() / "x").string(), {"/nonexistent/s.yaml"});
  const std::filesystem::path bad = dir_.Write("bad.yaml", "name: x\nrobot: r.yaml\nrig: s.yaml\ncontroller: c.yaml\nspeed: 3\n");
  ExpectOneLineError("sim " + bad.string() + " --out " + (dir_.path() / "x").string(), {"bad.yaml:5", "speed"});
  // A run index of a scenario that has one run.
  ExpectOneLineError(std::string("sim ") + VIGIL_DATA_DIR "/scenarios/paper_human.yaml --first-run 3 --out " +
                         (dir_.path() / "x").string(),
                     {"paper_human.yaml", "--first-run"});
}

TEST_F(CliTest, InspectSummarisesTheRealLaserBag) {
  const Output output = Run(std::string("inspect ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag");
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json j = json::parse(output.out);
  EXPECT_EQ(j["format"], "rosbag");
  ASSERT_EQ(j["sensors"].size(), 1u);
  EXPECT_EQ(j["sensors"][0]["topic"], "/scan");
  EXPECT_EQ(j["sensors"][0]["frames"], 360);
  EXPECT_EQ(j["sensors"][0]["width"], 681);
  EXPECT_NEAR(j["duration_s"].get<double>(), 35.8, 0.1);
  EXPECT_NEAR(j["sensors"][0]["rate_hz"].get<double>(), 10.0, 0.1);
  EXPECT_GT(j["sensors"][0]["depth"]["valid_fraction"].get<double>(), 0.9);
}

TEST_F(CliTest, InspectBadRecordingsGiveOneLine) {
  ExpectOneLineError("inspect /nonexistent/run.bag", {"/nonexistent/run.bag", "recording not found"});
  const auto junk = dir_.Write("junk.bag", "this is not a bag");
  ExpectOneLineError("inspect " + junk.string(), {"junk.bag", "not a ROS 1 bag of format 2.0"});
  const auto pcd = dir_.Write("junk.pcd", "nope");
  ExpectOneLineError("inspect " + pcd.string(), {"junk.pcd", "cannot read the PCD file"});
}

TEST_F(CliTest, MonitorWritesOctreesAndASummary) {
  const std::string out = (dir_ / "monitor").string();
  const Output output = Run(std::string("monitor ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag --out " + out);
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const json summary = json::parse(testing::ReadFile(dir_ / "monitor/summary.json"));
  EXPECT_EQ(summary["steps"], 360);
  EXPECT_EQ(summary["sensors"][0]["frames"], 360);
  EXPECT_EQ(summary["grid_dims"], json::array({60, 60, 25}));
  EXPECT_GT(summary["obstacle_cells"]["last"].get<double>(), 100);
  for (const char* stage : {"self_filter", "classification", "reachability", "fusion", "spheres", "nearest_pairs", "total"}) {
    EXPECT_TRUE(summary["timings_ms"].contains(stage)) << stage;
  }
  EXPECT_TRUE(std::filesystem::is_regular_file(dir_ / "monitor/last.ot"));
  EXPECT_TRUE(std::filesystem::is_regular_file(dir_ / "monitor/last.bt"));
  ExpectOneLineError("monitor /nonexistent.bag --out " + out, {"/nonexistent.bag", "recording not found"});
  ExpectOneLineError(std::string("monitor ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag --out /proc/nope",
                     {"/proc/nope", "cannot create the output folder"});
  ExpectOneLineError(std::string("monitor ") + VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag", {"--out"});
}

TEST_F(CliTest, BadFilesGiveOneLine) {
  ExpectOneLineError("robot check /nonexistent/robot.yaml",
                     {"/nonexistent/robot.yaml", "file not found"});
  const auto yaml = dir_.Write("bad.yaml", "urdf: x.urdf\nbase: [omni\n");
  ExpectOneLineError("robot check " + yaml.string(), {"bad.yaml:", "malformed YAML"});
  const auto xml = dir_.Write("bad.urdf", "<robot name=\"r\"><link name=\"a\"></robot>");
  ExpectOneLineError("robot fk --urdf " + xml.string() + " --ee a", {"bad.urdf:", "malformed XML"});
  const auto toy = dir_.Write("toy.urdf", testing::ToyUrdf());
  ExpectOneLineError("robot fk --urdf " + toy.string() + " --ee tcp",
                     {"toy.urdf", "end-effector link 'tcp' not found"});
}

TEST_F(CliTest, BadRobotYamlGivesOneLine) {
  dir_.Write("toy.urdf", testing::ToyUrdf());
  const std::string head =
      "urdf: toy.urdf\nend_effector: ee\nbase: fixed\nhome: {j1: 0, j2: 0, j3: 0}\n"
      "limits: {j1: {acceleration: 1}, j2: {acceleration: 1}, j3: {acceleration: 1}}\n";
  const auto sphere = dir_.Write("sphere.yaml",
                                 head + "spheres: {wrist: [{centre: [0, 0, 0], radius: 1}]}\n");
  ExpectOneLineError("robot check " + sphere.string(),
                     {"sphere.yaml:6:", "unknown link 'wrist'"});
  dir_.Write("junk.stl", "not a mesh");
  dir_.Write("mesh.urdf", testing::ToyUrdf(
                              "<collision><geometry><mesh filename=\"junk.stl\"/></geometry>"
                              "</collision>"));
  std::string mesh_yaml = head + "spheres: {l1: [{centre: [0, 0, 0], radius: 1}]}\n";
  mesh_yaml.replace(0, std::string("urdf: toy.urdf").size(), "urdf: mesh.urdf");
  const auto mesh = dir_.Write("mesh.yaml", mesh_yaml);
  ExpectOneLineError("robot check " + mesh.string(), {"junk.stl", "cannot load mesh"});
}

TEST_F(CliTest, NotASerialChainGivesOneLine) {
  const auto urdf = dir_.Write(
      "float.urdf",
      "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>"
      "<joint name=\"free\" type=\"floating\"><parent link=\"a\"/><child link=\"b\"/></joint>"
      "</robot>");
  ExpectOneLineError("robot fk --urdf " + urdf.string() + " --ee b",
                     {"float.urdf", "not reachable from root 'a' by a serial chain"});
}

TEST_F(CliTest, BadJointValuesGiveOneLine) {
  ExpectOneLineError("robot fk --q 0,0,0", {"--q", "expected 10 joint values", "got 3"});
  ExpectOneLineError("robot fk --q 0,nan,0,0,0,0,0,0,0,0", {"--q", "value 2 (base_y) is nan"});
  ExpectOneLineError("robot fk --q 0,0,zero,0,0,0,0,0,0,0", {"--q", "'zero'", "not a number"});
  ExpectOneLineError("robot fk --q 0,0,", {"--q", "ends with a comma"});
}

// vigil audit: the JSON fields, the coverage octree, and the exit code 3
// when a cell fails (a map of obstacle evidence only hides the person the
// arm shadows; pipeline/audit_test.cc checks the counts themselves).
TEST_F(CliTest, AuditReportsItsCountsAndFailsOnInvisibleCells) {
  const std::filesystem::path out = dir_.path() / "audit";
  const Output ok = Run(std::string("audit ") + VIGIL_DATA_DIR "/worlds/cell.yaml --t0 6 --steps 2 --json --out " +
                        out.string());
  ASSERT_EQ(ok.exit_code, 0) << ok.err << ok.out;
  const json j = json::parse(ok.out);
  for (const char* field : {"false_free_cells", "invisible_obstacle_cells", "true_obstacle_cells",
                            "reported_obstacle_cells", "coverage", "blinded_sensors", "steps"}) {
    EXPECT_TRUE(j.contains(field)) << field;
  }
  EXPECT_EQ(j["false_free_cells"], 0);
  EXPECT_EQ(j["invisible_obstacle_cells"], 0);
  EXPECT_GT(j["true_obstacle_cells"].get<int>(), 1000);
  EXPECT_GT(j["coverage"]["seen_by_1"].get<int>(), j["coverage"]["seen_by_2"].get<int>());
  EXPECT_EQ(j["steps"], 2);
  EXPECT_TRUE(std::filesystem::exists(out / "coverage.ot"));
  EXPECT_TRUE(std::filesystem::exists(out / "map.ot"));
  const std::string shadow = dir_.Write("shadow.yaml", "objects:\n  - {name: floor, plane: {normal: [0, 0, 1]}}\n"
                                                       "  - {name: p, human: {path: [{t: 0, xy: [1.05, 0.0]}]}}\n");
  const Output failing = Run("audit " + shadow + " --steps 1 --spheres evidence");
  EXPECT_EQ(failing.exit_code, 3) << failing.err;
  EXPECT_NE(failing.out.find("invisible obstacle cells"), std::string::npos);
}

TEST_F(CliTest, BadArgumentsGiveOneLine) {
  ExpectOneLineError("", {"vigil: a command is required", "robot", "bench"});
  ExpectOneLineError("robot teleport", {"vigil robot: unknown command 'teleport'", "check, init, fk"});
  ExpectOneLineError(std::string("audit ") + VIGIL_DATA_DIR "/worlds/cell.yaml --blind nosuch", {"--blind", "nosuch"});
  ExpectOneLineError(std::string("audit ") + VIGIL_DATA_DIR "/worlds/cell.yaml --stale kinect_left",
                     {"--stale", "SENSOR:SECONDS"});
  ExpectOneLineError("robot fk --base tracked --urdf x.urdf --ee a", {"--base", "tracked"});
  ExpectOneLineError("robot fk --ee iiwa_link_7", {"--ee", "only with --urdf"});
  ExpectOneLineError("robot fk --base omni", {"--base", "only with --urdf"});
  ExpectOneLineError("robot fk --urdf x.urdf", {"--ee", "required with --urdf"});
}

// ---------------------------------------------------------------------------
// vigil filter on real frames: a KUKA LBR Med 7 seen by a ZED2i stereo
// camera, scored against SAM2 robot masks (data/real/lbr_med7_zed2i; its
// check.py computes the same numbers, independently, in numpy).

const std::string kMed7 = VIGIL_DATA_DIR "/real/lbr_med7_zed2i";
const std::string kMed7Robot = VIGIL_DATA_DIR "/robots/lbr_med7/lbr_med7.yaml";

struct MaskScore {
  long mask = 0, hit = 0, other = 0, false_robot = 0;
  double recall() const { return static_cast<double>(hit) / mask; }
  double false_robot_rate() const { return static_cast<double>(false_robot) / other; }
};

// check.py's rule: over pixels with valid depth (0.3 to 6 m), robot and
// robot-shadow labels against the mask.
MaskScore ScoreMed7(const std::filesystem::path& out) {
  MaskScore score;
  for (int i = 0; i < 5; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    const cv::Mat depth = cv::imread(kMed7 + "/recording/camera/" + name, cv::IMREAD_UNCHANGED);
    const cv::Mat mask = cv::imread(kMed7 + "/truth/mask_" + std::to_string(i) + ".png", cv::IMREAD_GRAYSCALE);
    const cv::Mat labels = cv::imread((out / "labels/camera" / name).string(), cv::IMREAD_UNCHANGED);
    EXPECT_FALSE(depth.empty() || mask.empty() || labels.empty()) << name;
    if (depth.empty() || mask.empty() || labels.empty()) return score;
    EXPECT_EQ(labels.type(), CV_8UC1);
    for (int v = 0; v < depth.rows; ++v) {
      for (int u = 0; u < depth.cols; ++u) {
        const double d = 0.001 * depth.at<std::uint16_t>(v, u);
        if (d < 0.3 || d > 6.0) continue;
        const int label = labels.at<std::uint8_t>(v, u);
        const bool robot = label == 2 || label == 3;
        if (mask.at<std::uint8_t>(v, u) > 0) {
          ++score.mask;
          score.hit += robot;
        } else {
          ++score.other;
          score.false_robot += robot;
        }
      }
    }
  }
  return score;
}

// The bar with the default settings: robot + robot-shadow recall
// >= 0.95 of the SAM2 masks at a false-robot rate <= 0.5%, and no obstacle
// return left inside the robot's own spheres. Measured: recall 0.995 at
// 0.23%. Fails if the frames took the wrong joint state (interpolated
// across the recording's one-reading-per-frame jumps, recall 0.88; or the
// previous frame's, 0.35 in the issue), or without the edge test (474
// returns a frame inside the spheres).
TEST_F(CliTest, FilterOnRealMed7FramesMeetsTheMaskBar) {
  const Output output = Run("filter " + kMed7 + "/recording --robot " + kMed7Robot + " --out " +
                            (dir_ / "f").string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const MaskScore score = ScoreMed7(dir_ / "f");
  EXPECT_GT(score.mask, 100000);
  EXPECT_GE(score.recall(), 0.95) << score.hit << " of " << score.mask;
  EXPECT_LE(score.false_robot_rate(), 0.005) << score.false_robot << " of " << score.other;
  const json summary = json::parse(testing::ReadFile(dir_ / "f/summary.json"));
  ASSERT_EQ(summary["frames"].size(), 5u);
  for (const json& frame : summary["frames"]) {
    EXPECT_EQ(frame["obstacle_returns_in_robot_spheres"], 0) << frame.dump();
    const long rays = frame["labels"]["no_return"].get<long>() + frame["labels"]["obstacle"].get<long>() +
                      frame["labels"]["robot"].get<long>() + frame["labels"]["robot_shadow"].get<long>() +
                      frame["labels"]["blocked"].get<long>();
    EXPECT_EQ(rays, 960 * 540);
  }
  // The one-reading-per-frame joint states jump further than the arm moves
  // in 0.1 s: reported, and each frame took its nearer reading.
  EXPECT_EQ(summary["frames_across_joint_jumps"], 4);
  // Filtered depth: robot and shadow pixels cleared, obstacle pixels kept
  // to the millimetre.
  const cv::Mat raw = cv::imread(kMed7 + "/recording/camera/000000.png", cv::IMREAD_UNCHANGED);
  const cv::Mat filtered = cv::imread((dir_ / "f/depth/camera/000000.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat labels = cv::imread((dir_ / "f/labels/camera/000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(filtered.type(), CV_16UC1);
  long cleared = 0, kept = 0;
  for (int v = 0; v < raw.rows; ++v) {
    for (int u = 0; u < raw.cols; ++u) {
      const int label = labels.at<std::uint8_t>(v, u);
      const int f = filtered.at<std::uint16_t>(v, u), r = raw.at<std::uint16_t>(v, u);
      if (label == 2 || label == 3) {
        cleared += f == 0;
        EXPECT_EQ(f, 0);
      } else if (label == 1) {
        kept += f == r;
      }
    }
  }
  EXPECT_GT(cleared, 10000);
  EXPECT_EQ(kept, summary["frames"][0]["labels"]["obstacle"].get<long>());
  EXPECT_TRUE(std::filesystem::exists(dir_ / "f/obstacles/camera/000004.pcd"));
}

// The same frames with joint states stamped exactly at the frames' stamps
// (joints.csv rewritten): each frame is filtered at its own stamp's joint
// state. Fails if a frame were placed with the joint states read before it
// on a tie (the previous frame's pose: the recall of 0.35).
TEST_F(CliTest, FilterWithJointStatesAtTheFramesStamps) {
  const std::filesystem::path rec = dir_ / "rec";
  std::filesystem::copy(kMed7 + "/recording", rec, std::filesystem::copy_options::recursive);
  std::filesystem::permissions(rec, std::filesystem::perms::owner_all, std::filesystem::perm_options::add);
  std::string joints = testing::ReadFile(kMed7 + "/recording/joints.csv");
  for (const auto& [from, to] : {std::pair{"\n0.09,", "\n0.10,"}, {"\n0.19,", "\n0.20,"}, {"\n0.29,", "\n0.30,"},
                                 {"\n0.39,", "\n0.40,"}, {"\n0.49,", "\n0.50,"}}) {
    const size_t at = joints.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    joints.replace(at, std::string(from).size(), to);
  }
  std::filesystem::remove(rec / "joints.csv");
  dir_.Write("rec/joints.csv", joints);
  const Output output = Run("filter " + rec.string() + " --robot " + kMed7Robot + " --out " + (dir_ / "f").string());
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const MaskScore score = ScoreMed7(dir_ / "f");
  EXPECT_GE(score.recall(), 0.95) << score.hit << " of " << score.mask;
  EXPECT_LE(score.false_robot_rate(), 0.005);
  const json summary = json::parse(testing::ReadFile(dir_ / "f/summary.json"));
  EXPECT_EQ(summary["frames_across_joint_jumps"], 0);  // every frame on its own stamp
  EXPECT_EQ(summary["frames_with_held_joint_state"], 0);
}

}  // namespace
}  // namespace vigil
