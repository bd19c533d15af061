#include "perception/sensor_yaml.h"

#include <cmath>

namespace vigil::perception {

namespace {

Sensor ReadSensor(const YamlReader& yaml, const YAML::Node& node, const robot::Model* model,
                  const std::string& field) {
  Sensor sensor;
  sensor.name = yaml.String(yaml.Required(node, "name"), field + ".name");
  const std::string where = field + " '" + sensor.name + "'";
  const std::string type = yaml.String(yaml.Required(node, "type"), where + ".type");
  if (type == "depth_camera") {
    sensor.type = SensorType::kDepthCamera;
    yaml.CheckKeys(node, where,
                   {"name", "type", "mount", "xyz", "rpy", "optical_frame", "width", "height",
                    "fx", "fy", "cx", "cy", "depth_scale", "min_range", "max_range", "noise", "no_return",
                    "topic"});
  } else if (type == "laser_scanner") {
    sensor.type = SensorType::kLaserScanner;
    yaml.CheckKeys(node, where,
                   {"name", "type", "mount", "xyz", "rpy", "angle_min", "angle_max",
                    "angle_increment", "min_range", "max_range", "noise", "topic", "no_return",
                    "beam_divergence"});
  } else {
    yaml.Fail(node["type"], where + ".type",
              "expected depth_camera or laser_scanner, found '" + type + "'");
  }

  if (node["topic"]) sensor.topic = yaml.String(node["topic"], where + ".topic");
  const std::string mount = yaml.String(yaml.Required(node, "mount"), where + ".mount");
  if (mount != "world") {
    sensor.mount_link = model ? model->FindLink(mount) : -1;
    if (sensor.mount_link < 0 || model->links[sensor.mount_link].is_virtual) {
      yaml.Fail(node["mount"], where + ".mount",
                "unknown link '" + mount + "' (a robot link, or 'world')");
    }
  }
  sensor.X_MS = yaml.Pose(node, where);
  sensor.min_range = yaml.Number(yaml.Required(node, "min_range"), where + ".min_range");
  sensor.max_range = yaml.Positive(yaml.Required(node, "max_range"), where + ".max_range");
  if (sensor.min_range < 0) {
    yaml.Fail(node["min_range"], where + ".min_range", "a range cannot be negative");
  }
  if (sensor.min_range >= sensor.max_range) {
    yaml.Fail(node["max_range"], where + ".max_range", "must exceed min_range");
  }

  if (sensor.type == SensorType::kDepthCamera) {
    // The pose is of the camera body (x forward, y left, z up) unless
    // optical_frame: true says it is the optical frame itself.
    const bool optical = node["optical_frame"] && yaml.Bool(node["optical_frame"], where + ".optical_frame");
    if (!optical) sensor.X_MS.linear() = sensor.X_MS.linear() * BodyToOptical();
    PinholeIntrinsics& c = sensor.camera;
    c.width = yaml.Integer(yaml.Required(node, "width"), where + ".width");
    c.height = yaml.Integer(yaml.Required(node, "height"), where + ".height");
    if (c.width <= 0 || c.height <= 0) yaml.Fail(node["width"], where, "width and height must be positive");
    c.fx = yaml.Positive(yaml.Required(node, "fx"), where + ".fx");
    c.fy = yaml.Positive(yaml.Required(node, "fy"), where + ".fy");
    c.cx = yaml.Number(yaml.Required(node, "cx"), where + ".cx");
    c.cy = yaml.Number(yaml.Required(node, "cy"), where + ".cy");
    if (node["depth_scale"]) c.depth_scale = yaml.Positive(node["depth_scale"], where + ".depth_scale");
    // A Kinect's axial noise by default.
    sensor.noise = {0.0012, 0.0019, 0.4, 0.0};
  } else {
    ScanGeometry& s = sensor.scan;
    s.angle_min = yaml.Number(yaml.Required(node, "angle_min"), where + ".angle_min");
    s.angle_max = yaml.Number(yaml.Required(node, "angle_max"), where + ".angle_max");
    s.angle_increment = yaml.Positive(yaml.Required(node, "angle_increment"), where + ".angle_increment");
    if (!(s.angle_max > s.angle_min)) {
      yaml.Fail(node["angle_max"], where + ".angle_max", "must exceed angle_min");
    }
    if (s.angle_max - s.angle_min > 2 * M_PI + 1e-9) {
      yaml.Fail(node["angle_max"], where + ".angle_max", "the scan spans more than a full turn");
    }
    sensor.noise = {0.01, 0.0, 0.0, 0.0};
  }
  if (const YAML::Node noise = node["noise"]) {
    yaml.CheckKeys(noise, where + ".noise", {"sigma_base", "sigma_quadratic", "sigma_offset", "dropout"});
    if (noise["sigma_base"]) sensor.noise.sigma_base = yaml.Number(noise["sigma_base"], where + ".noise.sigma_base");
    if (noise["sigma_quadratic"]) sensor.noise.sigma_quadratic = yaml.Number(noise["sigma_quadratic"], where + ".noise.sigma_quadratic");
    if (noise["sigma_offset"]) sensor.noise.sigma_offset = yaml.Number(noise["sigma_offset"], where + ".noise.sigma_offset");
    if (noise["dropout"]) sensor.noise.dropout = yaml.Number(noise["dropout"], where + ".noise.dropout");
    if (sensor.noise.sigma_base < 0 || sensor.noise.sigma_quadratic < 0) {
      yaml.Fail(noise, where + ".noise", "noise sigmas cannot be negative");
    }
    if (sensor.noise.dropout < 0 || sensor.noise.dropout > 1) {
      yaml.Fail(noise["dropout"], where + ".noise.dropout", "a probability is in [0, 1]");
    }
  }
  if (node["no_return"]) {
    const std::string no_return = yaml.String(node["no_return"], where + ".no_return");
    if (no_return == "unknown") {
      sensor.no_return = NoReturn::kUnknown;
    } else if (no_return == "free_to_max_range") {
      // Only a safety-rated scanner's silence means "nothing in range"; a
      // camera's no-return pixel may be a black, shiny or too-near surface.
      if (sensor.type != SensorType::kLaserScanner) {
        yaml.Fail(node["no_return"], where + ".no_return",
                  "free_to_max_range is for (safety-rated) laser scanners only; a camera's missing pixel proves "
                  "nothing");
      }
      sensor.no_return = NoReturn::kFreeToMaxRange;
    } else {
      yaml.Fail(node["no_return"], where + ".no_return",
                "expected unknown or free_to_max_range, found '" + no_return + "'");
    }
  }
  if (node["beam_divergence"]) {
    sensor.beam_divergence_rad = yaml.Number(node["beam_divergence"], where + ".beam_divergence");
    if (!(sensor.beam_divergence_rad >= 0 && sensor.beam_divergence_rad < 3.0)) {
      yaml.Fail(node["beam_divergence"], where + ".beam_divergence", "expected an angle in [0, 3) rad");
    }
  }
  ValidateSensor(sensor, yaml.file().string() + ": " + where);  // what the field checks above leave
  return sensor;
}

}  // namespace

SensorRig ReadSensorRig(const YamlReader& yaml, const YAML::Node& list,
                        const robot::Model* model) {
  if (!list.IsSequence()) yaml.Fail(list, "sensors", "expected a list of sensors");
  SensorRig rig;
  for (size_t i = 0; i < list.size(); ++i) {
    Sensor sensor = ReadSensor(yaml, list[i], model, "sensors[" + std::to_string(i) + "]");
    if (rig.Find(sensor.name) >= 0) {
      yaml.Fail(list[i]["name"], "sensors", "sensor name '" + sensor.name + "' is used twice");
    }
    rig.sensors.push_back(std::move(sensor));
  }
  return rig;
}

SensorRig LoadSensorRig(const std::filesystem::path& file, const robot::Model& model) {
  const YamlReader yaml(file);
  const YAML::Node root = yaml.Load();
  SensorRig rig = ReadSensorRig(yaml, yaml.Required(root, "sensors"), &model);
  if (root.IsMap()) yaml.CheckKeys(root, "the rig", {"sensors", "floor"});
  if (const YAML::Node floor = root["floor"]) {
    yaml.CheckKeys(floor, "floor", {"z"});
    rig.floor_z_m = yaml.Number(yaml.Required(floor, "z"), "floor.z");
  }
  return rig;
}

}  // namespace vigil::perception
