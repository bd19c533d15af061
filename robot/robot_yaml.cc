// Vigil's robot YAML: LoadRobot().

#include <cmath>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::robot {

namespace fs = std::filesystem;

namespace {

// Turns YAML problems into "<file>:<line>: <field>: <problem>".
class YamlReader {
 public:
  explicit YamlReader(fs::path file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& field,
                         const std::string& problem) const {
    std::ostringstream msg;
    msg << file_.string();
    if (node.IsDefined() && node.Mark().line >= 0) {
      msg << ":" << node.Mark().line + 1;
    }
    msg << ": " << field << ": " << problem;
    throw InputError(msg.str());
  }

  YAML::Node Load() const {
    if (!fs::exists(file_)) throw InputError(file_.string() + ": file not found");
    try {
      YAML::Node root = YAML::LoadFile(file_.string());
      if (!root.IsMap()) {
        throw InputError(file_.string() + ": expected a YAML map of robot settings");
      }
      return root;
    } catch (const YAML::ParserException& e) {
      throw InputError(file_.string() + ":" + std::to_string(e.mark.line + 1) +
                       ":" + std::to_string(e.mark.column + 1) +
                       ": malformed YAML: " + e.msg);
    } catch (const YAML::BadFile&) {
      throw InputError(file_.string() + ": cannot open file");
    }
  }

  const YAML::Node Required(const YAML::Node& map, const std::string& key) const {
    const YAML::Node node = map[key];
    if (!node) Fail(map, key, "required key is missing");
    return node;
  }

  std::string String(const YAML::Node& node, const std::string& field) const {
    if (!node.IsScalar()) Fail(node, field, "expected a string");
    return node.Scalar();
  }

  double Number(const YAML::Node& node, const std::string& field) const {
    double value = 0.0;
    if (!node.IsScalar() || !YAML::convert<double>::decode(node, value)) {
      Fail(node, field, "expected a number, found '" +
                            (node.IsScalar() ? node.Scalar() : "a collection") + "'");
    }
    if (!std::isfinite(value)) Fail(node, field, "expected a finite number");
    return value;
  }

  double Positive(const YAML::Node& node, const std::string& field) const {
    const double value = Number(node, field);
    if (!(value > 0)) Fail(node, field, "expected a positive number");
    return value;
  }

  Eigen::Vector3d Vector3(const YAML::Node& node, const std::string& field) const {
    if (!node.IsSequence() || node.size() != 3) {
      Fail(node, field, "expected a list of 3 numbers [x, y, z]");
    }
    return {Number(node[0], field), Number(node[1], field), Number(node[2], field)};
  }

  void CheckKeys(const YAML::Node& map, const std::string& field,
                 const std::set<std::string>& allowed) const {
    if (!map.IsMap()) Fail(map, field, "expected a map");
    for (const auto& entry : map) {
      const std::string key = entry.first.Scalar();
      if (!allowed.count(key)) {
        std::string expected;
        for (const auto& name : allowed) expected += (expected.empty() ? "" : ", ") + name;
        Fail(entry.first, field.empty() ? key : field + "." + key,
             "unknown key (expected one of: " + expected + ")");
      }
    }
  }

  const fs::path& file() const { return file_; }

 private:
  fs::path file_;
};

fs::path RelativeTo(const fs::path& yaml_file, const std::string& path) {
  const fs::path p(path);
  return p.is_absolute() ? p : (yaml_file.parent_path() / p).lexically_normal();
}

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
                 {"name", "urdf", "end_effector", "base", "packages", "home",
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
  } else {
    yaml.Fail(base, "base", "expected 'fixed' or 'omni', found '" + base_name + "'");
  }
  if (const YAML::Node packages = root["packages"]) {
    if (!packages.IsMap()) yaml.Fail(packages, "packages", "expected a map of name: folder");
    for (const auto& entry : packages) {
      urdf_options.packages[entry.first.Scalar()] =
          RelativeTo(robot_yaml, yaml.String(entry.second, "packages." + entry.first.Scalar()));
    }
  }
  const fs::path urdf_file =
      RelativeTo(robot_yaml, yaml.String(yaml.Required(root, "urdf"), "urdf"));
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
      if (limit["velocity"]) dof.v_max = yaml.Positive(limit["velocity"], field + ".velocity");
      if (limit["acceleration"]) {
        dof.a_max = yaml.Positive(limit["acceleration"], field + ".acceleration");
        has_acceleration[d] = true;
      }
      if (const YAML::Node position = limit["position"]) {
        if (!position.IsSequence() || position.size() != 2) {
          yaml.Fail(position, field + ".position", "expected [lower, upper]");
        }
        dof.q_min = yaml.Number(position[0], field + ".position");
        dof.q_max = yaml.Number(position[1], field + ".position");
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

  // Home: every joint, by name, within its limits.
  const YAML::Node home = yaml.Required(root, "home");
  if (!home.IsMap()) yaml.Fail(home, "home", "expected a map of joint: value");
  std::vector<bool> has_home(model.num_dofs(), false);
  for (const auto& entry : home) {
    const int d = DofOrFail(yaml, model, entry.first, "home");
    const Dof& dof = model.dofs[d];
    const double value = yaml.Number(entry.second, "home." + dof.name);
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
      model.spheres.push_back({link, yaml.Vector3(yaml.Required(item, "centre"), field + ".centre"),
                               yaml.Positive(yaml.Required(item, "radius"), field + ".radius")});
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
