#pragma once
/// @file
/// Collision meshes: resolving URDF resource paths and loading meshes with
/// assimp (STL, DAE, OBJ and every other format assimp reads).

#include <filesystem>
#include <map>
#include <string>

#include <Eigen/Geometry>

#include "robot/model.h"

namespace vigil::robot {

/// Maps a ROS package name to its folder, for `package://NAME/...` paths.
using PackagePaths = std::map<std::string, std::filesystem::path>;

/// Resolves a URDF resource path to an existing file:
///  - `package://NAME/rest`: `packages[NAME]/rest`; else `DIR/NAME/rest` for
///    each DIR of $ROS_PACKAGE_PATH; else the nearest ancestor folder of
///    `base_dir` that is named NAME.
///  - `file:///abs/path` and absolute paths: as they are.
///  - relative paths: against `base_dir` (the URDF's folder).
/// @throws InputError naming `where` when the package or file is not found.
std::filesystem::path ResolveResourcePath(const std::string& uri,
                                          const std::filesystem::path& base_dir,
                                          const PackagePaths& packages,
                                          const std::string& where);

/// Loads every triangle of a mesh file, scales it per axis and places it
/// with X_LG, so that the result is in the link frame L.
/// @throws InputError naming the file when assimp cannot read it or it has
/// no triangles.
CollisionMesh LoadCollisionMesh(const std::filesystem::path& file,
                                const Eigen::Vector3d& scale,
                                const Eigen::Isometry3d& X_LG);

}  // namespace vigil::robot
