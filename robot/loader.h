#pragma once
/// @file
/// Building a robot::Model from a URDF (urdfdom) alone, or from Vigil's robot
/// YAML, which names a URDF and adds what a URDF lacks: the base type, the
/// end-effector, the home configuration, velocity and acceleration limits,
/// the sphere model and the self-collision exclusions.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "robot/mesh_loader.h"
#include "robot/model.h"

namespace vigil::robot {

/// How to turn a bare URDF into a Model.
struct UrdfRobotOptions {
  std::string end_effector;  ///< Required: the end-effector link's name.
  BaseType base = BaseType::kFixed;
  bool load_meshes = true;  ///< Load the collision meshes with assimp.
  PackagePaths packages;    ///< For `package://` mesh paths.
  /// Movable joints off the root–end-effector path to control as dofs too.
  std::vector<std::string> extra_dofs;
  /// Values for held joints (see HeldJoint), by name; a held joint not named
  /// here is held at zero clamped into its limits. Names of dofs are ignored.
  std::map<std::string, double> held_values;
  /// A held_values name that is not a joint, or a mimic joint's, is an
  /// error unless the caller checks its names itself (LoadRobot does, with
  /// its YAML's line numbers).
  bool held_values_checked_by_caller = false;
  /// A link without collision elements gets its visual geometry instead.
  bool visual_when_no_collision = false;
};

/// Loads a URDF on its own. Limits come from the URDF (a_max = +inf, and
/// v_max = +inf where the URDF has none, as for the omni base joints); home
/// is zero clamped into the limits; the URDF's <sphere> collision elements
/// become the sphere model. Collision meshes, boxes, spheres and cylinders
/// are attached to their links.
///
/// Dofs: the revolute, continuous and prismatic joints on the path from the
/// root to the end-effector, in depth-first order, plus `extra_dofs`. Every
/// other movable joint, and every mimic joint, is held (Model::held_joints):
/// at `held_values`, at zero clamped into its limits, or, for a mimic joint,
/// at multiplier · master + offset. A mimic joint whose master is a dof is
/// refused: Vigil holds mimic joints, it does not move them. Off the path,
/// floating and planar joints are held at their origin. The end-effector
/// must be reached from the root through revolute, continuous, prismatic and
/// fixed joints.
/// @throws InputError naming the file and the problem: missing or malformed
/// file, unknown end-effector, unsupported joint, unloadable mesh.
Model LoadUrdfRobot(const std::filesystem::path& urdf_file,
                    const UrdfRobotOptions& options);

/// Options for LoadRobot.
struct RobotLoadOptions {
  bool load_meshes = true;
};

/// Loads Vigil's robot YAML (format in data/robots/README.md):
///
///     urdf: omni_iiwa14.urdf          # relative to the YAML file
///     end_effector: iiwa_link_ee
///     base: omni                      # or fixed
///     packages: {name: folder}        # optional, for package:// paths
///     extra_dofs: [joint, ...]        # optional: off-path joints to control
///     home: {joint: value, ...}       # every dof; held joints optionally
///     limits: {joint: {velocity: v, acceleration: a, position: [lo, hi]}}
///     spheres: {link: [{centre: [x, y, z], radius: r}, ...]}
///     self_collision: {exclude: [[link_a, link_b], ...]}
///
/// Every joint needs a positive velocity limit (from the URDF or `limits`)
/// and an acceleration limit (from `limits`).
/// @throws InputError as "<file>:<line>: <problem>" for missing or malformed
/// files, unknown keys, links or joints, bad numbers, and a home
/// configuration outside the limits; plus every LoadUrdfRobot error.
Model LoadRobot(const std::filesystem::path& robot_yaml,
                const RobotLoadOptions& options = {});

}  // namespace vigil::robot
