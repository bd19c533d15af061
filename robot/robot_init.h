#pragma once
/// @file
/// `vigil robot init`: a robot YAML to start from, made from a bare URDF.
///
/// What a URDF gives is taken from it (position and velocity limits); what
/// it lacks is assumed and every assumption is written as a comment in the
/// YAML with its rule: acceleration limits (a_max = acceleration_per_velocity
/// · v_max), velocity limits it does not have, the base joints' limits.
/// Home is zero clamped into the limits. The sphere model is fitted to each
/// link's collision geometry (robot/sphere_fit.h), or its visual geometry
/// where it has none. Self-collision exclusions: links on one rigid body or
/// joined by one joint are never paired (FinalizeModel); further, link pairs
/// whose spheres touch at home, and pairs whose spheres touch in at least
/// `always_touching_fraction` of `configuration_samples` random
/// configurations within the limits (MoveIt's "always in collision" rule:
/// such a pair is a modelling overlap, not a collision to avoid).
/// A pair that touches only sometimes stays checked.

#include <filesystem>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "robot/loader.h"
#include "robot/model.h"
#include "robot/sphere_fit.h"

namespace vigil::robot {

struct RobotInitOptions {
  std::filesystem::path urdf;
  std::string end_effector;
  BaseType base = BaseType::kFixed;
  PackagePaths packages;
  SphereFitOptions fit;
  double tolerance_m = 0.005;  ///< Coverage: the fraction within this of a sphere.
  int coverage_samples = 20000;     ///< Surface points per link for the coverage.
  int configuration_samples = 1000;
  double always_touching_fraction = 0.95;
  double acceleration_per_velocity = 2.0;  ///< a_max = this · v_max [1/s].
  double assumed_velocity = 0.5;           ///< Where the URDF has none [rad/s, m/s].
  std::uint32_t seed = 1;
};

/// What was fitted and measured for one link with geometry.
struct LinkSphereReport {
  int link = -1;
  bool from_visual = false;
  long triangles = 0;
  int num_spheres = 0;
  SphereCoverage coverage;
};

struct RobotInit {
  Model model;  ///< With the fitted spheres, limits and exclusions.
  std::vector<LinkSphereReport> links;
  std::vector<std::pair<std::string, std::string>> excluded_at_home;
  std::vector<std::pair<std::string, std::string>> excluded_always_touching;
  std::vector<std::string> assumptions;  ///< One line per assumed limit.
  std::vector<bool> acceleration_assumed;  ///< Per dof.
  std::vector<bool> velocity_assumed;      ///< Per dof.
};

/// Loads the URDF and fits everything. @throws InputError as LoadUrdfRobot.
RobotInit InitRobot(const RobotInitOptions& options);

/// Writes the robot YAML (data/robots/README.md's format), the URDF path
/// relative to `yaml_dir`, with the assumptions and the coverage as comments.
void WriteRobotYaml(const RobotInit& init, const RobotInitOptions& options,
                    const std::filesystem::path& yaml_dir, std::ostream& out);

/// Per link with geometry: the coverage of the model's spheres of that link
/// over its surface. For `vigil robot check`.
std::vector<LinkSphereReport> MeasureModelCoverage(const Model& model, double tolerance_m = 0.005,
                                                   int samples = 20000);

}  // namespace vigil::robot
