#pragma once
/// @file
/// Reading Vigil's YAML files (robot, sensors, worlds, manifests) with
/// errors of the form "<file>:<line>: <field>: <problem>". Used by the
/// loaders' .cc files; it exposes yaml-cpp, so keep it out of public headers.

#include <filesystem>
#include <set>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

namespace vigil {

class YamlReader {
 public:
  explicit YamlReader(std::filesystem::path file) : file_(std::move(file)) {}

  /// Throws InputError "<file>:<line of node>: <field>: <problem>".
  [[noreturn]] void Fail(const YAML::Node& node, const std::string& field,
                         const std::string& problem) const;

  /// Loads the file, which must hold a map.
  /// @throws InputError for a missing file or malformed YAML (with line and column).
  YAML::Node Load() const;

  const YAML::Node Required(const YAML::Node& map, const std::string& key) const;
  std::string String(const YAML::Node& node, const std::string& field) const;
  /// A finite number.
  double Number(const YAML::Node& node, const std::string& field) const;
  double Positive(const YAML::Node& node, const std::string& field) const;
  int Integer(const YAML::Node& node, const std::string& field) const;
  /// A number in [lo, hi] (with the line in the message otherwise).
  double NumberIn(const YAML::Node& node, double lo, double hi, const std::string& field) const;
  /// An integer in [lo, hi].
  int IntegerIn(const YAML::Node& node, int lo, int hi, const std::string& field) const;
  bool Bool(const YAML::Node& node, const std::string& field) const;
  Eigen::Vector3d Vector3(const YAML::Node& node, const std::string& field) const;
  /// Optional `xyz: [x, y, z]` and `rpy: [roll, pitch, yaw]` (URDF
  /// convention, radians) of a map, as a pose; identity where absent.
  Eigen::Isometry3d Pose(const YAML::Node& map, const std::string& field) const;
  /// Fails on any key of `map` outside `allowed`.
  void CheckKeys(const YAML::Node& map, const std::string& field,
                 const std::set<std::string>& allowed) const;
  /// A path relative to the file's folder (absolute paths stay).
  std::filesystem::path Path(const std::string& path) const;

  const std::filesystem::path& file() const { return file_; }

 private:
  std::filesystem::path file_;
};

}  // namespace vigil
