// Vigil's robot YAML: LoadRobot().

#include <cmath>
#include <set>
#include <sstream>

#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/loader.h"
#include "robot/yaml_reader.h"

namespace vigil::robot {

namespace fs = std::filesystem;

namespace {

int LinkOrFail(const YamlReader& yaml, const Model& model, const YAML::Node& node,
               const std::string& field) {
  const std::string name = yaml.String(node, field);
  const int link = model.FindLink(name);
  if (link < 0 || model.links[link].is_virtual) {
    yaml.Fail(node, field, "unknown link '" + name + "'");
  }
  return link;
}

int DofOrFail(const YamlReader& yaml, const Model& model, const YAML::Node& node,
              const std::string& field) {
  const std::string name = yaml.String(node, field);
  const int dof = model.FindDof(name);
  if (dof < 0) yaml.Fail(node, field, "unknown joint '" + name + "'");
  return dof;
}

}  // namespace

Model LoadRobot(const fs::path& robot_yaml, const RobotLoadOptions& options) {
  const YamlReader yaml(robot_yaml);
  const YAML::Node root = yaml.Load();
  yaml.CheckKeys(root, "",
                 {"name", "urdf", "end_effector", "base", "packages", "extra_dofs", "home",
                  "limits", "spheres", "self_collision"});

  UrdfRobotOptions urdf_options;
  urdf_options.load_meshes = options.load_meshes;
  urdf_options.end_effector =
      yaml.String(yaml.Required(root, "end_effector"), "end_effector");
  const YAML::Node base = yaml.Required(root, "base");
  const std::string base_name = yaml.String(base, "base");
  if (base_name == "fixed") {
    urdf_options.base = BaseType::kFixed;
  } else if (base_name == "omni") {
    urdf_options.base = BaseType::kOmni;
  } else if (base_name == "differential") {
    urdf_options.base = BaseType::kDifferential;
  } else {
    yaml.Fail(base, "base", "expected 'fixed', 'omni' or 'differential', found '" + base_name + "'");
  }
  if (const YAML::Node packages = root["packages"]) {
    if (!packages.IsMap()) yaml.Fail(packages, "packages", "expected a map of name: folder");
    for (const auto& entry : packages) {
      urdf_options.packages[entry.first.Scalar()] =
          yaml.Path(yaml.String(entry.second, "packages." + entry.first.Scalar()));
    }
  }
  if (const YAML::Node extra = root["extra_dofs"]) {
    if (!extra.IsSequence()) yaml.Fail(extra, "extra_dofs", "expected a list of joint names");
    for (const auto& name : extra) urdf_options.extra_dofs.push_back(yaml.String(name, "extra_dofs"));
  }
  // Home values of joints that turn out to be held set where they are held;
  // those of dofs are checked against the limits below.
  const YAML::Node home = yaml.Required(root, "home");
  if (!home.IsMap()) yaml.Fail(home, "home", "expected a map of joint: value");
  for (const auto& entry : home) {
    const std::string name = yaml.String(entry.first, "home");
    urdf_options.held_values[name] = yaml.NumberIn(entry.second, -1e4, 1e4, "home." + name);
  }
  urdf_options.held_values_checked_by_caller = true;  // below, with line numbers
  const fs::path urdf_file =
      yaml.Path(yaml.String(yaml.Required(root, "urdf"), "urdf"));
  Model model = LoadUrdfRobot(urdf_file, urdf_options);
  if (const YAML::Node name = root["name"]) model.name = yaml.String(name, "name");

  // Limits: velocity overrides the URDF's; acceleration is required.
  std::vector<bool> has_acceleration(model.num_dofs(), false);
  if (const YAML::Node limits = root["limits"]) {
    if (!limits.IsMap()) yaml.Fail(limits, "limits", "expected a map of joint: {velocity, acceleration}");
    for (const auto& entry : limits) {
      const int d = DofOrFail(yaml, model, entry.first, "limits");
      const std::string field = "limits." + model.dofs[d].name;
      const YAML::Node& limit = entry.second;
      yaml.CheckKeys(limit, field, {"velocity", "acceleration", "position"});
      Dof& dof = model.dofs[d];
      // Bounds far beyond any robot: past them the rollouts and the float
      // geometry lose all precision (a home of 1e308 crashed the ray caster).
      if (limit["velocity"]) dof.v_max = yaml.NumberIn(limit["velocity"], 1e-6, 1e3, field + ".velocity");
      if (limit["acceleration"]) {
        dof.a_max = yaml.NumberIn(limit["acceleration"], 1e-6, 1e4, field + ".acceleration");
        has_acceleration[d] = true;
      }
      if (const YAML::Node position = limit["position"]) {
        if (!position.IsSequence() || position.size() != 2) {
          yaml.Fail(position, field + ".position", "expected [lower, upper]");
        }
        dof.q_min = yaml.NumberIn(position[0], -1e4, 1e4, field + ".position");
        dof.q_max = yaml.NumberIn(position[1], -1e4, 1e4, field + ".position");
        if (!(dof.q_min < dof.q_max)) {
          yaml.Fail(position, field + ".position", "lower must be below upper");
        }
      }
    }
  }
  for (int d = 0; d < model.num_dofs(); ++d) {
    if (!std::isfinite(model.dofs[d].v_max)) {
      yaml.Fail(root["limits"] ? root["limits"] : root, "limits",
                "joint '" + model.dofs[d].name +
                    "' has no velocity limit (neither in the URDF nor here)");
    }
    if (!has_acceleration[d]) {
      yaml.Fail(root["limits"] ? root["limits"] : root, "limits",
                "joint '" + model.dofs[d].name + "' has no acceleration limit");
    }
  }

  // Home: every dof, by name, within its limits; held joints optionally.
  std::vector<bool> has_home(model.num_dofs(), false);
  for (const auto& entry : home) {
    const std::string name = yaml.String(entry.first, "home");
    if (const int h = model.FindHeldJoint(name); h >= 0 && model.FindDof(name) < 0) {
      if (!model.held_joints[h].mimic_of.empty()) {
        yaml.Fail(entry.first, "home", "joint '" + name + "' is a mimic joint of '" +
                                           model.held_joints[h].mimic_of + "'; give that joint's value instead");
      }
      continue;  // held at this value by LoadUrdfRobot
    }
    const int d = DofOrFail(yaml, model, entry.first, "home");
    const Dof& dof = model.dofs[d];
    const double value = yaml.NumberIn(entry.second, -1e4, 1e4, "home." + dof.name);
    if (value < dof.q_min || value > dof.q_max) {
      yaml.Fail(entry.second, "home." + dof.name,
                std::to_string(value) + " is outside the joint limits [" +
                    std::to_string(dof.q_min) + ", " + std::to_string(dof.q_max) + "]");
    }
    model.home[d] = value;
    has_home[d] = true;
  }
  for (int d = 0; d < model.num_dofs(); ++d) {
    if (!has_home[d]) {
      yaml.Fail(home, "home", "joint '" + model.dofs[d].name + "' is missing");
    }
  }

  // Sphere model: replaces any spheres the URDF itself had.
  model.spheres.clear();
  const YAML::Node spheres = yaml.Required(root, "spheres");
  if (!spheres.IsMap()) yaml.Fail(spheres, "spheres", "expected a map of link: [spheres]");
  for (const auto& entry : spheres) {
    const int link = LinkOrFail(yaml, model, entry.first, "spheres");
    const std::string field = "spheres." + model.links[link].name;
    if (!entry.second.IsSequence()) {
      yaml.Fail(entry.second, field, "expected a list of {centre: [x, y, z], radius: r}");
    }
    for (const auto& item : entry.second) {
      yaml.CheckKeys(item, field, {"centre", "radius"});
      if (static_cast<std::int64_t>(model.spheres.size()) >= Limits().spheres) {
        yaml.Fail(item, field, "more spheres than the limit of " + std::to_string(Limits().spheres) +
                                   " (vigil --limit spheres=N <command> raises it)");
      }
      model.spheres.push_back({link, yaml.Vector3(yaml.Required(item, "centre"), field + ".centre"),
                               yaml.NumberIn(yaml.Required(item, "radius"), 1e-6, 100.0, field + ".radius")});
    }
  }

  model.self_collision_exclude.clear();
  if (const YAML::Node self = root["self_collision"]) {
    yaml.CheckKeys(self, "self_collision", {"exclude"});
    if (const YAML::Node exclude = self["exclude"]) {
      if (!exclude.IsSequence()) {
        yaml.Fail(exclude, "self_collision.exclude", "expected a list of [link_a, link_b]");
      }
      for (const auto& pair : exclude) {
        if (!pair.IsSequence() || pair.size() != 2) {
          yaml.Fail(pair, "self_collision.exclude", "expected a pair [link_a, link_b]");
        }
        const int a = LinkOrFail(yaml, model, pair[0], "self_collision.exclude");
        const int b = LinkOrFail(yaml, model, pair[1], "self_collision.exclude");
        model.self_collision_exclude.emplace_back(model.links[a].name, model.links[b].name);
      }
    }
  }
  FinalizeModel(model);
  return model;
}

}  // namespace vigil::robot
