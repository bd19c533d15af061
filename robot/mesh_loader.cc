#include "robot/mesh_loader.h"

#include <cstdlib>
#include <sstream>
#include <string_view>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::robot {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kPackageScheme = "package://";
constexpr std::string_view kFileScheme = "file://";

fs::path FindPackage(const std::string& name, const fs::path& base_dir,
                     const PackagePaths& packages) {
  if (auto it = packages.find(name); it != packages.end()) return it->second;
  if (const char* ros_path = std::getenv("ROS_PACKAGE_PATH")) {
    std::istringstream dirs(ros_path);
    for (std::string dir; std::getline(dirs, dir, ':');) {
      if (dir.empty()) continue;
      if (fs::is_directory(fs::path(dir) / name)) return fs::path(dir) / name;
    }
  }
  for (fs::path dir = fs::absolute(base_dir); !dir.empty();
       dir = dir.parent_path()) {
    if (dir.filename() == name) return dir;
    if (dir == dir.parent_path()) break;
  }
  return {};
}

}  // namespace

fs::path ResolveResourcePath(const std::string& uri, const fs::path& base_dir,
                             const PackagePaths& packages,
                             const std::string& where) {
  fs::path path;
  if (uri.rfind(kPackageScheme, 0) == 0) {
    const std::string rest = uri.substr(kPackageScheme.size());
    const size_t slash = rest.find('/');
    const std::string name = rest.substr(0, slash);
    const fs::path package_dir = FindPackage(name, base_dir, packages);
    if (package_dir.empty()) {
      throw InputError(where + ": cannot resolve '" + uri + "': package '" +
                       name +
                       "' not found (map it under 'packages:' in the robot "
                       "YAML, or set ROS_PACKAGE_PATH)");
    }
    path = slash == std::string::npos ? package_dir
                                      : package_dir / rest.substr(slash + 1);
  } else if (uri.rfind(kFileScheme, 0) == 0) {
    path = uri.substr(kFileScheme.size());
  } else {
    path = fs::path(uri).is_absolute() ? fs::path(uri) : base_dir / uri;
  }
  if (!fs::is_regular_file(path)) {
    throw InputError(where + ": mesh file '" + path.string() +
                     "' (from '" + uri + "') does not exist");
  }
  return path.lexically_normal();
}

CollisionMesh LoadCollisionMesh(const fs::path& file,
                                const Eigen::Vector3d& scale,
                                const Eigen::Isometry3d& X_LG) {
  Assimp::Importer importer;
  // Drop normals, colours and the like: only positions and faces matter.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // URDF tools (rviz, MoveIt's geometric_shapes) take a Collada file's
  // coordinates as link coordinates; assimp would otherwise rotate Z_UP
  // files into its own Y-up convention.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene = importer.ReadFile(
      file.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices |
                         aiProcess_SortByPType);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    std::string reason = importer.GetErrorString();
    if (reason.empty()) reason = "unknown assimp error";
    throw InputError(file.string() + ": cannot load mesh: " + reason);
  }
  size_t num_vertices = 0;
  size_t num_triangles = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    num_vertices += scene->mMeshes[m]->mNumVertices;
    for (unsigned f = 0; f < scene->mMeshes[m]->mNumFaces; ++f) {
      num_triangles += scene->mMeshes[m]->mFaces[f].mNumIndices == 3;
    }
  }
  if (num_triangles == 0) {
    throw InputError(file.string() + ": cannot load mesh: it has no triangles");
  }

  CollisionMesh mesh;
  mesh.source = file.string();
  mesh.vertices_L.resize(3, static_cast<Eigen::Index>(num_vertices));
  mesh.triangles.resize(3, static_cast<Eigen::Index>(num_triangles));
  Eigen::Index v_out = 0;
  Eigen::Index t_out = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& in = *scene->mMeshes[m];
    const auto offset = static_cast<std::uint32_t>(v_out);
    for (unsigned v = 0; v < in.mNumVertices; ++v) {
      const Eigen::Vector3d p_G(in.mVertices[v].x, in.mVertices[v].y,
                                in.mVertices[v].z);
      if (!p_G.allFinite()) {
        throw InputError(file.string() + ": vertex " + std::to_string(v) + " of mesh " + std::to_string(m) +
                         " is not finite");
      }
      mesh.vertices_L.col(v_out++) = (X_LG * scale.cwiseProduct(p_G)).cast<float>();
    }
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
      const aiFace& face = in.mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh.triangles.col(t_out++) << offset + face.mIndices[0],
          offset + face.mIndices[1], offset + face.mIndices[2];
    }
  }
  return mesh;
}

}  // namespace vigil::robot
