// `vigil filter <recording> --out DIR`: the robot self-filter alone, as
// robot_body_filter and realtime_urdf_filter are used. Per frame it writes
// the label image, the filtered depth and an organised PCD of the obstacle
// points (formats: perception/label_io.h); summary.json holds per-frame
// label counts and per-stage timings, and report.html shows them with a
// frame viewer (pipeline/recording_report.h).

#include <chrono>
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
#include "perception/label_io.h"
#include "perception/recording.h"
#include "perception/self_filter.h"
#include "pipeline/recording_report.h"
#include "raycast/robot_scene.h"
#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/kinematics.h"
#include "robot/loader.h"

namespace vigil::apps {

namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

struct FilterArgs {
  std::string recording;
  std::string robot;
  std::string sensors;
  std::string out;
  double max_joint_gap_s = 0.5;
  double padding_m = -1;      // <0: the self-filter's default
  double padding_sigmas = -1;
  int edge_margin_px = -1;
  bool no_clouds = false;
};


constexpr const char* kLabelNames[] = {"no_return", "obstacle", "robot", "robot_shadow", "blocked"};

void RunFilter(const FilterArgs& args) {
  RequireInRange(args.max_joint_gap_s, 0.0, 60.0, "--max-joint-gap");
  const robot::Model model = robot::LoadRobot(args.robot.empty() ? DefaultRobotPath() : args.robot);
  perception::RecordingOptions recording_options;
  recording_options.sensor_config = args.sensors;
  const auto reader = perception::OpenRecording(args.recording, &model, recording_options);
  const perception::SensorRig& rig = reader->rig();
  const fs::path out(args.out);
  for (const perception::Sensor& sensor : rig.sensors) {
    for (const char* what : {"labels", "depth", "obstacles"}) {
      std::error_code error;
      fs::create_directories(out / what / sensor.name, error);
      if (error) throw InputError((out / what / sensor.name).string() + ": cannot create the folder");
    }
  }

  perception::SelfFilterOptions options;
  if (args.padding_m >= 0) options.padding_m = RequireInRange(args.padding_m, 0.0, 1.0, "--padding");
  if (args.edge_margin_px >= 0) {
    options.edge_margin_px = static_cast<int>(RequireInRange(args.edge_margin_px, 0, 50, "--edge-margin"));
  }
  if (args.padding_sigmas >= 0) {
    options.padding_sigmas = RequireInRange(args.padding_sigmas, 0.0, 10.0, "--padding-sigmas");
  }
  const raycast::Device device;
  raycast::RobotScene scene(device, model);
  const perception::SelfFilter filter(model, rig, options);
  robot::Data data(model);
  perception::LabelledFrame labelled;

  std::vector<long> index(rig.sensors.size(), 0);
  std::map<std::string, std::vector<double>> timings;
  ordered_json frames = ordered_json::array();
  std::vector<long> totals(5, 0);
  std::vector<double> in_robot_spheres;
  pipeline::RecordingReport report;
  report.title = "Vigil filter: " + args.recording;
  std::map<std::string, std::vector<double>> label_series;
  const auto process = [&](perception::DepthFrame frame, const Eigen::VectorXd& q) {
    const perception::Sensor& sensor = rig.sensors[frame.sensor];
    auto t = Clock::now();
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    const double kinematics_ms = MsSince(t);
    t = Clock::now();
    scene.Update(data);
    const double scene_ms = MsSince(t);
    t = Clock::now();
    const Eigen::Isometry3d X_WS = perception::SensorPose(sensor, data);
    filter.Apply(frame, X_WS, scene, data, labelled);
    const double filter_ms = MsSince(t);
    t = Clock::now();
    std::ostringstream name;
    name << std::setw(6) << std::setfill('0') << index[frame.sensor];
    perception::WriteLabelImage(out / "labels" / sensor.name / (name.str() + ".png"), labelled);
    perception::WriteFilteredDepth(out / "depth" / sensor.name / (name.str() + ".png"), frame, labelled);
    if (!args.no_clouds) {
      perception::WriteObstacleCloud(out / "obstacles" / sensor.name / (name.str() + ".pcd"), sensor, frame, labelled);
    }
    const double write_ms = MsSince(t);

    // Obstacle returns inside the robot's own spheres: what the self-filter
    // left of the robot (mixed pixels at its edges, returns just in front).
    long in_spheres = 0;
    for (const Eigen::Vector3f& p : labelled.obstacle_points_W) {
      for (int s = 0; s < model.num_spheres(); ++s) {
        if ((p.cast<double>() - data.p_WS.col(s)).norm() < model.spheres[s].radius) {
          ++in_spheres;
          break;
        }
      }
    }
    in_robot_spheres.push_back(static_cast<double>(in_spheres));
    ordered_json counts = ordered_json::object();
    for (int l = 0; l < 5; ++l) {
      const long c = labelled.Count(static_cast<perception::PixelLabel>(l));
      counts[kLabelNames[l]] = c;
      totals[l] += c;
    }
    frames.push_back({{"sensor", sensor.name},
                      {"index", index[frame.sensor]},
                      {"stamp_s", frame.stamp_s},
                      {"labels", counts},
                      {"robot_rays_cast", labelled.num_robot_rays_cast},
                      {"edge_rays", labelled.num_edge_rays},
                      {"obstacle_returns_in_robot_spheres", in_spheres},
                      {"timings_ms",
                       {{"kinematics", kinematics_ms},
                        {"scene_update", scene_ms},
                        {"self_filter", filter_ms},
                        {"write", write_ms}}}});
    timings["kinematics"].push_back(kinematics_ms);
    timings["scene_update"].push_back(scene_ms);
    timings["self_filter"].push_back(filter_ms);
    timings["write"].push_back(write_ms);
    timings["total"].push_back(kinematics_ms + scene_ms + filter_ms);
    report.t_s.push_back(frame.stamp_s);
    for (int l = 1; l < 4; ++l) label_series[kLabelNames[l]].push_back(counts[kLabelNames[l]].get<double>());
    report.AddView(sensor.name, index[frame.sensor], frame.stamp_s,
                   [&] { return perception::LabelOverlayPng(sensor, frame, labelled); });
    ++index[frame.sensor];
  };

  perception::FrameSync sync(model, reader->has_joint_states(), args.max_joint_gap_s, process);
  perception::RecordedMessage message;
  while (reader->Next(message)) sync.Add(message);
  sync.Finish();
  if (frames.empty()) {
    throw InputError(args.recording + ": no usable frames to filter" +
                     (sync.unplaced_frames().empty() ? "" : " (none has a joint state within --max-joint-gap of its stamp)"));
  }

  ordered_json summary;
  summary["recording"] = args.recording;
  summary["format"] = reader->format();
  summary["robot"] = model.name;
  summary["label_values"] = {{"0", "no return"}, {"1", "obstacle"}, {"2", "robot"}, {"3", "robot shadow"},
                             {"4", "blocked (nearer than min_range, not the robot)"}};
  summary["self_filter"] = {{"padding_m", options.padding_m},
                            {"padding_sigmas", options.padding_sigmas},
                            {"edge_margin_px", options.edge_margin_px},
                            {"edge_front_m", options.edge_front_m}};
  summary["frames_written"] = frames.size();
  ordered_json total = ordered_json::object();
  for (int l = 0; l < 5; ++l) total[kLabelNames[l]] = totals[l];
  summary["labels_total"] = total;
  summary["obstacle_returns_in_robot_spheres"] = SeriesStats(in_robot_spheres);
  summary["timings_ms"] = ordered_json::object();
  for (const auto& [stage, values] : timings) summary["timings_ms"][stage] = SeriesStats(values);
  std::vector<std::string> faults;
  SummariseRecording(*reader, model, sync, args.max_joint_gap_s, summary, faults);
  summary["faults"] = faults;
  summary["frames"] = frames;
  for (const char* stage : {"kinematics", "scene_update", "self_filter", "write", "total"}) {
    report.stage_ms.emplace_back(stage, timings[stage]);
  }
  for (int l = 1; l < 4; ++l) report.counts.emplace_back(std::string(kLabelNames[l]) + " rays", label_series[kLabelNames[l]]);
  AddSensorRows(*reader, report);
  pipeline::WriteRecordingReport(out / "report.html", report);
  for (const std::string& fault : faults) std::cerr << "vigil: warning: " << fault << "\n";
  std::ofstream(out / "summary.json") << summary.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  std::cout << "filtered " << frames.size() << " frames: " << totals[2] << " robot, " << totals[3]
            << " robot-shadow, " << totals[1] << " obstacle rays; wrote " << (out / "summary.json").string() << "\n";
}

}  // namespace

void RegisterFilterCommand(CLI::App& app) {
  auto args = std::make_shared<FilterArgs>();
  CLI::App* cmd = app.add_subcommand(
      "filter", "Run the robot self-filter alone over a recording; write per-frame label images, filtered "
                "depth, obstacle point clouds, summary.json and report.html");
  cmd->add_option("recording", args->recording, "A .bag, a .pcd, or a folder with manifest.yaml")->required();
  cmd->add_option("--robot", args->robot, "Robot YAML (default: the embedded robot)");
  cmd->add_option("--sensors", args->sensors, "Sensor YAML for formats without one");
  cmd->add_option("--out", args->out, "Output folder")->required();
  cmd->add_option("--max-joint-gap", args->max_joint_gap_s,
                  "Frames with no joint state within this time of their stamp are not used [s] (default 0.5)");
  cmd->add_option("--padding", args->padding_m, "Robot padding along each ray [m] (default 0.02)");
  cmd->add_option("--padding-sigmas", args->padding_sigmas, "Plus this many noise σ (default 3)");
  cmd->add_option("--edge-margin", args->edge_margin_px,
                  "Depth cameras: returns this many pixels from the robot, inside its sphere model and not "
                  "clearly in front of it, are robot (mixed edge pixels); 0 turns it off (default 6)");
  cmd->add_flag("--no-clouds", args->no_clouds, "Do not write the obstacle point clouds");
  cmd->callback([args] { RunFilter(*args); });
}

}  // namespace vigil::apps
