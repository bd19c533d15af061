// `vigil inspect <recording>`: a JSON summary of a recording, like
// `rosbag info`: sensors, message and frame counts, time span, rates,
// skipped messages by reason, and valid-depth statistics per sensor.

#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "perception/recording.h"
#include "robot/loader.h"

namespace vigil::apps {

namespace {

using nlohmann::ordered_json;

struct InspectArgs {
  std::string recording;
  std::string robot;
  std::string sensors;
};

ordered_json StreamJson(const perception::StreamStats& s) {
  ordered_json out;
  out["messages"] = s.messages;
  out["frames"] = s.frames;
  out["skipped"] = ordered_json::object();
  for (const auto& [reason, count] : s.skipped) out["skipped"][reason] = count;
  if (s.frames > 0) {
    out["first_stamp_s"] = s.first_stamp_s;
    out["last_stamp_s"] = s.last_stamp_s;
    out["duration_s"] = s.last_stamp_s - s.first_stamp_s;
    if (s.frames > 1 && s.last_stamp_s > s.first_stamp_s) {
      out["rate_hz"] = (s.frames - 1) / (s.last_stamp_s - s.first_stamp_s);
    }
    out["median_period_s"] = s.median_period_s;
    out["max_gap_s"] = s.max_gap_s;
    out["clock_jumps"] = s.clock_jumps;
    if (s.clock_jumps > 0) out["largest_clock_jump_s"] = s.largest_clock_jump_s;
  }
  return out;
}

void RunInspect(const InspectArgs& args) {
  // The default robot unless another is named, as vigil monitor does: the
  // sensors mount on its links (the README's example manifest uses base_link).
  robot::RobotLoadOptions load;
  load.load_meshes = false;
  const auto model =
      std::make_unique<robot::Model>(robot::LoadRobot(args.robot.empty() ? DefaultRobotPath() : args.robot, load));
  perception::RecordingOptions options;
  options.sensor_config = args.sensors;
  const std::unique_ptr<perception::RecordingReader> reader =
      perception::OpenRecording(args.recording, model.get(), options);
  perception::RecordedMessage message;
  std::vector<std::string> joint_names;
  while (reader->Next(message)) {
    if (message.kind == perception::RecordedMessage::Kind::kJointState && joint_names.empty()) {
      joint_names = message.joints.names;
    }
  }
  const perception::RecordingStats& stats = reader->stats();
  const perception::SensorRig& rig = reader->rig();

  ordered_json out;
  out["recording"] = args.recording;
  out["format"] = reader->format();
  double first = 0, last = 0;
  bool any = false;
  const auto span = [&](const perception::StreamStats& s) {
    if (s.frames == 0) return;
    first = any ? std::min(first, s.first_stamp_s) : s.first_stamp_s;
    last = any ? std::max(last, s.last_stamp_s) : s.last_stamp_s;
    any = true;
  };
  out["sensors"] = ordered_json::array();
  for (size_t i = 0; i < rig.sensors.size(); ++i) {
    const perception::Sensor& sensor = rig.sensors[i];
    const perception::StreamStats& s = stats.sensors.at(i);
    span(s);
    ordered_json j;
    j["name"] = sensor.name;
    j["type"] = perception::ToString(sensor.type);
    if (!sensor.topic.empty()) j["topic"] = sensor.topic;
    j["mount"] = sensor.mount_link < 0 ? "world" : (model ? model->links[sensor.mount_link].name : "?");
    j["width"] = sensor.width();
    j["height"] = sensor.height();
    if (sensor.type == perception::SensorType::kDepthCamera) {
      j["intrinsics"] = {{"fx", sensor.camera.fx}, {"fy", sensor.camera.fy},
                         {"cx", sensor.camera.cx}, {"cy", sensor.camera.cy}};
    } else {
      j["angles_rad"] = {{"min", sensor.scan.angle_min}, {"max", sensor.scan.angle_max},
                         {"increment", sensor.scan.angle_increment}};
    }
    j["range_m"] = {{"min", sensor.min_range}, {"max", sensor.max_range}};
    j.update(StreamJson(s));
    ordered_json depth;
    depth["rays"] = s.rays;
    depth["valid"] = s.valid_rays;
    depth["valid_fraction"] = s.rays ? static_cast<double>(s.valid_rays) / s.rays : 0.0;
    depth["nan_or_inf"] = s.nan_or_inf;
    depth["zero"] = s.zero;
    depth["negative"] = s.negative;
    depth["out_of_range"] = s.out_of_range;
    depth["below_min_range"] = s.below_min_range;
    if (s.valid_rays > 0) {
      depth["min_m"] = s.min_value;
      depth["max_m"] = s.max_value;
      depth["mean_m"] = s.sum_value / s.valid_rays;
    }
    j["depth"] = depth;
    out["sensors"].push_back(j);
  }
  span(stats.joint_states);
  ordered_json joints = StreamJson(stats.joint_states);
  joints["names"] = joint_names;
  out["joint_states"] = joints;
  out["ignored_topics"] = ordered_json::object();
  for (const auto& [topic, count] : stats.ignored_topics) out["ignored_topics"][topic] = count;
  if (!stats.damage.empty()) out["recording_damage"] = stats.damage;
  if (any) {
    out["start_s"] = first;
    out["end_s"] = last;
    out["duration_s"] = last - first;
  }
  std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
}

}  // namespace

void RegisterInspectCommand(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* inspect = app.add_subcommand(
      "inspect", "Summarise a recording (.bag, .pcd, or a folder with manifest.yaml) as JSON");
  inspect->add_option("recording", args->recording, "The recording")->required();
  inspect->add_option("--robot", args->robot, "Robot YAML, to mount sensors on its links (default: the embedded robot)");
  inspect->add_option("--sensors", args->sensors,
                      "Sensor YAML for formats without one (bag topics, PCD intrinsics)");
  inspect->callback([args] { RunInspect(*args); });
}

}  // namespace vigil::apps
