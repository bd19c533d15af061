// `vigil monitor <recording> --robot <robot.yaml> --out DIR`: runs the
// workspace monitoring over a recording and writes the octree of the last
// frame set (or of every one) and summary.json with frame and obstacle cell
// counts and per-stage timings.

#include <algorithm>
#include <deque>
#include <optional>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/recording_summary.h"
#include "perception/frame_sync.h"
#include "fusion/monitor.h"
#include "fusion/octree_export.h"
#include "control/controller_config.h"
#include "perception/label_io.h"
#include "pipeline/recording_report.h"
#include "pipeline/sim.h"
#include "perception/recording.h"
#include "robot/checks.h"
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
  double max_joint_gap_s = 0.5;
  int edge_margin_px = -1;  // <0: the self-filter's default
  bool every = false;
  // vigil replay: a report, and with a reference the controller in shadow mode.
  bool replay = false;
  std::string reference;
  std::string controller;
};



void RunMonitor(const MonitorArgs& args) {
  RequireInRange(args.resolution_m, 0.005, 1.0, "--resolution");
  RequireInRange(args.close_range_s, 0.01, 60.0, "--close-range");
  RequireInRange(args.max_joint_gap_s, 0.0, 60.0, "--max-joint-gap");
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

  const raycast::Device device;
  raycast::RobotScene robot(device, model);
  fusion::MonitorOptions monitor_options;
  monitor_options.resolution_m = args.resolution_m;
  monitor_options.fusion.close_range_s = args.close_range_s;
  if (args.edge_margin_px >= 0) {
    monitor_options.self_filter.edge_margin_px =
        static_cast<int>(RequireInRange(args.edge_margin_px, 0, 50, "--edge-margin"));
  }
  fusion::Monitor monitor(model, rig, robot, monitor_options);

  std::vector<perception::DepthFrame> frames(rig.sensors.size());
  fusion::MonitorResult result;
  perception::RecordedMessage message;
  long steps = 0;
  std::vector<double> obstacle_cells, free_cells, closest, cells_in_spheres;
  std::map<std::string, std::vector<double>> timings;
  // Shadow mode: the controller sees every step but commands nothing.
  std::unique_ptr<control::Controller> controller;
  pipeline::Scenario reference;
  if (args.replay && !args.reference.empty()) {
    reference = pipeline::LoadReference(args.reference);
    controller = control::MakeController(
        model, control::LoadControllerConfig(args.controller.empty() ? DataPath("controllers/nmpc.yaml") : args.controller));
  }
  Eigen::Matrix<double, 7, 1> y0 = Eigen::Matrix<double, 7, 1>::Zero();
  bool have_y0 = false;
  double t0 = 0.0;
  Eigen::VectorXd shadow_v = Eigen::VectorXd::Zero(model.num_dofs());
  long fallbacks = 0;
  std::vector<double> control_ms;
  // report.html of replay: the recording's run, no controller plots (with
  // --reference, the shadow controller's step time joins the stage times).
  pipeline::RecordingReport report;
  report.title = "Vigil replay: " + args.recording;
  robot::Data data(model);
  std::vector<Eigen::VectorXd> frame_q(rig.sensors.size());
  const auto process = [&](perception::DepthFrame frame, const Eigen::VectorXd& q) {
    const double now = frame.stamp_s;
    const int sensor = frame.sensor;
    frames[sensor] = std::move(frame);
    frame_q[sensor] = q;
    monitor.Step(frames, q, now, result, &frame_q);
    ++steps;
    obstacle_cells.push_back(static_cast<double>(result.map.Count(fusion::CellState::kObstacle)));
    free_cells.push_back(static_cast<double>(result.map.Count(fusion::CellState::kFree)));
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    cells_in_spheres.push_back(static_cast<double>(fusion::ObstacleCellsInRobotSpheres(result.map, model, data).size()));
    double nearest = std::numeric_limits<double>::infinity();
    for (const fusion::SpherePair& p : result.pairs) nearest = std::min(nearest, p.distance_m);
    if (std::isfinite(nearest)) closest.push_back(nearest);
    for (const auto& [stage, ms] : result.timings.Named()) timings[stage].push_back(ms);
    if (args.replay) {
      if (!have_y0) {
        y0 = robot::EndEffectorPoseVector(model, data);
        t0 = now;
        have_y0 = true;
      }
      report.t_s.push_back(now);
      report.AddView(rig.sensors[sensor].name, steps - 1, now, [&] {
        return perception::LabelOverlayPng(rig.sensors[sensor], frames[sensor], result.labelled[sensor]);
      });
      if (controller) {
        control::ControllerInput input;
        input.time_s = now;
        input.q = q;
        input.v = shadow_v;
        for (int k = 1; k <= controller->horizon(); ++k) {
          input.y_ref.push_back(reference.Reference(y0, now - t0 + k * controller->Ts()));
        }
        input.obstacles = result.nearest.get();
        const control::ControlCommand command = controller->Step(input);
        shadow_v = command.v;  // what the robot would have been told
        fallbacks += command.is_fallback();
        control_ms.push_back(command.step_ms);
      }
    }
    if (args.every) {
      std::ostringstream name;
      name << "frame_" << std::setw(6) << std::setfill('0') << steps << ".ot";
      fusion::WriteOctree(result.map, fs::path(args.out) / name.str());
    }
  };
  // Each frame with the joint state at its stamp (perception/frame_sync.h).
  perception::FrameSync sync(model, reader->has_joint_states(), args.max_joint_gap_s, process);
  while (reader->Next(message)) sync.Add(message);
  sync.Finish();
  if (steps == 0) {
    throw InputError(args.recording + ": no usable frames to monitor" +
                     (sync.unplaced_frames().empty() ? "" : " (none has a joint state within --max-joint-gap of its stamp)"));
  }
  fusion::WriteOctree(result.map, fs::path(args.out) / "last.ot");
  fusion::WriteOctree(result.map, fs::path(args.out) / "last.bt");

  ordered_json summary;
  summary["recording"] = args.recording;
  summary["format"] = reader->format();
  summary["resolution_m"] = args.resolution_m;
  summary["grid_dims"] = result.map.grid.dims;
  summary["steps"] = steps;
  // Per stream, what it delivered and how its time behaved; every fault
  // found is also one line of `faults` and a warning on stderr.
  std::vector<std::string> faults;
  SummariseRecording(*reader, model, sync, args.max_joint_gap_s, summary, faults);
  summary["obstacle_cells"] = SeriesStats(obstacle_cells);
  summary["obstacle_cells"]["last"] = obstacle_cells.back();
  summary["free_cells"] = SeriesStats(free_cells);
  summary["obstacle_cells_in_robot_spheres"] = SeriesStats(cells_in_spheres);
  if (!closest.empty()) summary["min_sphere_distance_m"] = *std::min_element(closest.begin(), closest.end());
  summary["timings_ms"] = ordered_json::object();
  for (const auto& [stage, unused] : result.timings.Named()) summary["timings_ms"][stage] = SeriesStats(timings[stage]);
  summary["octree"] = (fs::path(args.out) / "last.ot").string();
  if (controller) {
    summary["shadow_controller"] = {{"controller", std::string(controller->name())},
                                    {"steps", control_ms.size()},
                                    {"fallbacks", fallbacks},
                                    {"step_ms", SeriesStats(control_ms)}};
  }
  summary["faults"] = faults;
  if (args.replay) {
    for (const auto& [stage, unused] : result.timings.Named()) report.stage_ms.emplace_back(stage, timings[stage]);
    if (controller) report.stage_ms.emplace_back("shadow controller", control_ms);
    report.counts.emplace_back("obstacle cells", obstacle_cells);
    report.counts.emplace_back("free cells", free_cells);
    report.counts.emplace_back("obstacle cells in the robot's spheres", cells_in_spheres);
    AddSensorRows(*reader, report);
    pipeline::WriteRecordingReport(fs::path(args.out) / "report.html", report);
  }
  for (const std::string& fault : faults) std::cerr << "vigil: warning: " << fault << "\n";
  std::ofstream(fs::path(args.out) / "summary.json") << summary.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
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
  monitor->add_option("--max-joint-gap", args->max_joint_gap_s,
                      "Frames with no joint state within this time of their stamp are not used [s] (default 0.5)");
  monitor->add_flag("--every", args->every, "Write an octree for every frame set, not only the last");
  monitor->add_option("--edge-margin", args->edge_margin_px,
                      "Self-filter edge test reach in depth-camera pixels; 0 turns it off (default 6)");
  monitor->callback([args] { RunMonitor(*args); });

  auto replay_args = std::make_shared<MonitorArgs>();
  replay_args->replay = true;
  CLI::App* replay = app.add_subcommand(
      "replay", "Run perception over a recording (and, with --reference, the controller in shadow mode); write "
                "the final octree, summary.json and report.html");
  replay->add_option("recording", replay_args->recording, "A .bag, a .pcd, or a folder with manifest.yaml")->required();
  replay->add_option("--robot", replay_args->robot, "Robot YAML (default: the embedded robot)");
  replay->add_option("--out", replay_args->out, "Output folder")->required();
  replay->add_option("--sensors", replay_args->sensors, "Sensor YAML for formats without one");
  replay->add_option("--resolution", replay_args->resolution_m, "Cell size [m] (default 0.1)");
  replay->add_option("--max-joint-gap", replay_args->max_joint_gap_s,
                     "Frames with no joint state within this time of their stamp are not used [s] (default 0.5)");
  replay->add_option("--reference", replay_args->reference,
                     "Reference YAML (waypoints of end-effector offsets from the start pose): runs the controller "
                     "in shadow mode");
  replay->add_option("--controller", replay_args->controller, "Controller YAML (default: data/controllers/nmpc.yaml)");
  replay->callback([replay_args] { RunMonitor(*replay_args); });
}

}  // namespace vigil::apps
