#include "robot/yaml_reader.h"

#include <cmath>
#include <sstream>

#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil {

namespace fs = std::filesystem;

void YamlReader::Fail(const YAML::Node& node, const std::string& field,
                      const std::string& problem) const {
  std::ostringstream msg;
  msg << file_.string();
  if (node.IsDefined() && node.Mark().line >= 0) msg << ":" << node.Mark().line + 1;
  msg << ": " << field << ": " << problem;
  throw InputError(msg.str());
}

YAML::Node YamlReader::Load() const {
  RequireFileToReadWhole(file_);
  try {
    YAML::Node root = YAML::LoadFile(file_.string());
    if (!root.IsMap()) throw InputError(file_.string() + ": expected a YAML map at the top level");
    return root;
  } catch (const YAML::ParserException& e) {
    throw InputError(file_.string() + ":" + std::to_string(e.mark.line + 1) + ":" +
                     std::to_string(e.mark.column + 1) + ": malformed YAML: " + e.msg);
  } catch (const YAML::BadFile&) {
    throw InputError(file_.string() + ": cannot open file");
  }
}

const YAML::Node YamlReader::Required(const YAML::Node& map, const std::string& key) const {
  // (yaml-cpp throws its own exception for a key looked up in a scalar.)
  if (!map.IsMap()) Fail(map, key, "expected a map with key '" + key + "'");
  const YAML::Node node = map[key];
  if (!node) Fail(map, key, "required key is missing");
  return node;
}

std::string YamlReader::String(const YAML::Node& node, const std::string& field) const {
  if (!node.IsScalar()) Fail(node, field, "expected a string");
  return node.Scalar();
}

double YamlReader::Number(const YAML::Node& node, const std::string& field) const {
  double value = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, value)) {
    Fail(node, field,
         "expected a number, found '" + (node.IsScalar() ? node.Scalar() : "a collection") + "'");
  }
  if (!std::isfinite(value)) Fail(node, field, "expected a finite number");
  return value;
}

double YamlReader::Positive(const YAML::Node& node, const std::string& field) const {
  const double value = Number(node, field);
  if (!(value > 0)) Fail(node, field, "expected a positive number");
  return value;
}

int YamlReader::Integer(const YAML::Node& node, const std::string& field) const {
  int value = 0;
  if (!node.IsScalar() || !YAML::convert<int>::decode(node, value)) {
    Fail(node, field, "expected an integer, found '" +
                          (node.IsScalar() ? node.Scalar() : "a collection") + "'");
  }
  return value;
}

double YamlReader::NumberIn(const YAML::Node& node, double lo, double hi, const std::string& field) const {
  const double value = Number(node, field);
  if (!(value >= lo && value <= hi)) {
    Fail(node, field, "expected a number in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "], found " +
                          FormatNumber(value));
  }
  return value;
}

int YamlReader::IntegerIn(const YAML::Node& node, int lo, int hi, const std::string& field) const {
  const int value = Integer(node, field);
  if (value < lo || value > hi) {
    Fail(node, field, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], found " +
                          std::to_string(value));
  }
  return value;
}

bool YamlReader::Bool(const YAML::Node& node, const std::string& field) const {
  bool value = false;
  if (!node.IsScalar() || !YAML::convert<bool>::decode(node, value)) {
    Fail(node, field, "expected true or false");
  }
  return value;
}

Eigen::Vector3d YamlReader::Vector3(const YAML::Node& node, const std::string& field) const {
  if (!node.IsSequence() || node.size() != 3) {
    Fail(node, field, "expected a list of 3 numbers [x, y, z]");
  }
  // Positions, sizes, directions and angles: every one within 10⁴ (10 km,
  // 10⁴ rad); beyond, norms overflow and float geometry loses metres.
  return {NumberIn(node[0], -1e4, 1e4, field), NumberIn(node[1], -1e4, 1e4, field),
          NumberIn(node[2], -1e4, 1e4, field)};
}

Eigen::Isometry3d YamlReader::Pose(const YAML::Node& map, const std::string& field) const {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  if (const YAML::Node xyz = map["xyz"]) X.translation() = Vector3(xyz, field + ".xyz");
  if (const YAML::Node rpy = map["rpy"]) {
    const Eigen::Vector3d a = Vector3(rpy, field + ".rpy");
    // URDF: R = Rz(yaw) · Ry(pitch) · Rx(roll).
    X.linear() = (Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
  }
  return X;
}

void YamlReader::CheckKeys(const YAML::Node& map, const std::string& field,
                           const std::set<std::string>& allowed) const {
  if (!map.IsMap()) Fail(map, field, "expected a map");
  std::set<std::string> seen;
  for (const auto& entry : map) {
    const std::string key = entry.first.Scalar();
    // yaml-cpp keeps both entries of a repeated key and looks up one of
    // them: a silent choice.
    if (!seen.insert(key).second) Fail(entry.first, field.empty() ? key : field + "." + key, "the key appears twice");
    if (allowed.count(key)) continue;
    std::string expected;
    for (const auto& name : allowed) expected += (expected.empty() ? "" : ", ") + name;
    Fail(entry.first, field.empty() ? key : field + "." + key,
         "unknown key (expected one of: " + expected + ")");
  }
}

fs::path YamlReader::Path(const std::string& path) const {
  const fs::path p(path);
  return p.is_absolute() ? p : (file_.parent_path() / p).lexically_normal();
}

}  // namespace vigil
