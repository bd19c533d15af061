// `vigil monitor <recording> --robot <robot.yaml> --out DIR`: runs the
// workspace monitoring over a recording and writes the octree of the last
// frame set (or of every one) and summary.json with frame and obstacle cell
// counts and per-stage timings.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "bench/harness.h"
#include "fusion/monitor.h"
#include "fusion/octree_export.h"
#include "perception/recording.h"
#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::apps {

namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

struct MonitorArgs {
  std::string recording;
  std::string robot;
  std::string out;
  std::string sensors;
  double resolution_m = 0.1;
  double close_range_s = 1.0;
  bool every = false;
};

ordered_json Stats(std::vector<double> values) {
  const bench::Result r = bench::Summarise("", "", values);
  double sum = 0;
  for (double v : values) sum += v;
  return {{"median", r.median}, {"p99", r.p99}, {"max", r.max},
          {"mean", values.empty() ? 0.0 : sum / values.size()}};
}

void RunMonitor(const MonitorArgs& args) {
  const robot::Model model = robot::LoadRobot(args.robot.empty() ? DefaultRobotPath() : args.robot);
  perception::RecordingOptions options;
  options.sensor_config = args.sensors;
  const auto reader = perception::OpenRecording(args.recording, &model, options);
  const perception::SensorRig rig = reader->rig();
  std::error_code error;
  fs::create_directories(args.out, error);
  if (error || !fs::is_directory(args.out)) {
    throw InputError(args.out + ": cannot create the output folder");
  }
  if (!(args.resolution_m > 0.005)) throw InputError("--resolution: expected a cell size above 5 mm");

  const raycast::Device device;
  raycast::RobotScene robot(device, model);
  fusion::MonitorOptions monitor_options;
  monitor_options.resolution_m = args.resolution_m;
  monitor_options.fusion.close_range_s = args.close_range_s;
  fusion::Monitor monitor(model, rig, robot, monitor_options);

  std::vector<perception::DepthFrame> frames(rig.sensors.size());
  Eigen::VectorXd q = model.home;
  std::map<std::string, long> unknown_joints;
  fusion::MonitorResult result;
  perception::RecordedMessage message;
  long steps = 0;
  std::vector<double> obstacle_cells, free_cells, closest;
  std::map<std::string, std::vector<double>> timings;
  while (reader->Next(message)) {
    if (message.kind == perception::RecordedMessage::Kind::kJointState) {
      for (size_t i = 0; i < message.joints.names.size(); ++i) {
        const int d = model.FindDof(message.joints.names[i]);
        if (d < 0) {
          ++unknown_joints[message.joints.names[i]];
        } else {
          q[d] = message.joints.positions[i];
        }
      }
      continue;
    }
    const double now = message.frame.stamp_s;
    frames[message.frame.sensor] = std::move(message.frame);
    monitor.Step(frames, q, now, result);
    ++steps;
    obstacle_cells.push_back(static_cast<double>(result.map.Count(fusion::CellState::kObstacle)));
    free_cells.push_back(static_cast<double>(result.map.Count(fusion::CellState::kFree)));
    double nearest = std::numeric_limits<double>::infinity();
    for (const fusion::SpherePair& p : result.pairs) nearest = std::min(nearest, p.distance_m);
    if (std::isfinite(nearest)) closest.push_back(nearest);
    for (const auto& [stage, ms] : result.timings.Named()) timings[stage].push_back(ms);
    if (args.every) {
      std::ostringstream name;
      name << "frame_" << std::setw(6) << std::setfill('0') << steps << ".ot";
      fusion::WriteOctree(result.map, fs::path(args.out) / name.str());
    }
  }
  if (steps == 0) throw InputError(args.recording + ": no usable frames to monitor");
  fusion::WriteOctree(result.map, fs::path(args.out) / "last.ot");
  fusion::WriteOctree(result.map, fs::path(args.out) / "last.bt");

  ordered_json summary;
  summary["recording"] = args.recording;
  summary["format"] = reader->format();
  summary["resolution_m"] = args.resolution_m;
  summary["grid_dims"] = result.map.grid.dims;
  summary["steps"] = steps;
  summary["sensors"] = ordered_json::array();
  for (size_t s = 0; s < rig.sensors.size(); ++s) {
    const perception::StreamStats& st = reader->stats().sensors[s];
    ordered_json skipped = ordered_json::object();
    for (const auto& [reason, count] : st.skipped) skipped[reason] = count;
    summary["sensors"].push_back({{"name", rig.sensors[s].name}, {"frames", st.frames},
                                  {"messages", st.messages}, {"skipped", skipped}});
  }
  summary["joint_states"] = reader->stats().joint_states.frames;
  summary["unknown_joint_names"] = unknown_joints;
  summary["obstacle_cells"] = Stats(obstacle_cells);
  summary["obstacle_cells"]["last"] = obstacle_cells.back();
  summary["free_cells"] = Stats(free_cells);
  if (!closest.empty()) summary["min_sphere_distance_m"] = *std::min_element(closest.begin(), closest.end());
  summary["timings_ms"] = ordered_json::object();
  for (const auto& [stage, unused] : result.timings.Named()) summary["timings_ms"][stage] = Stats(timings[stage]);
  summary["octree"] = (fs::path(args.out) / "last.ot").string();
  std::ofstream(fs::path(args.out) / "summary.json") << summary.dump(2) << "\n";
  std::cout << "monitored " << steps << " frame sets; last: " << obstacle_cells.back()
            << " obstacle cells; wrote " << (fs::path(args.out) / "summary.json").string() << "\n";
}

}  // namespace

void RegisterMonitorCommand(CLI::App& app) {
  auto args = std::make_shared<MonitorArgs>();
  CLI::App* monitor = app.add_subcommand(
      "monitor", "Run the workspace monitoring over a recording; write octrees and summary.json");
  monitor->add_option("recording", args->recording, "A .bag, a .pcd, or a folder with manifest.yaml")->required();
  monitor->add_option("--robot", args->robot, "Robot YAML (default: the embedded robot)");
  monitor->add_option("--out", args->out, "Output folder")->required();
  monitor->add_option("--sensors", args->sensors, "Sensor YAML for formats without one");
  monitor->add_option("--resolution", args->resolution_m, "Cell size [m] (default 0.1)");
  monitor->add_option("--close-range", args->close_range_s, "Monitor cells the robot reaches within this time [s]");
  monitor->add_flag("--every", args->every, "Write an octree for every frame set, not only the last");
  monitor->callback([args] { RunMonitor(*args); });
}

}  // namespace vigil::apps
