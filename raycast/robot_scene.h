#pragma once
/// @file
/// The robot as an Embree scene: one committed sub-scene per link holding its
/// collision meshes and primitives, instanced in a dynamic top-level scene.
/// A new joint configuration moves the instances and re-commits only the top
/// level.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "raycast/scene.h"
#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::raycast {

struct RobotSceneOptions {
  /// Scale of every link's geometry about its link origin (the self-filter's
  /// model inflation); per-link entries override it.
  double scale = 1.0;
  std::map<std::string, double> link_scale;
  /// Cell size of the culling spheres [m] (see RobotScene::cull_spheres).
  double cull_cell_m = 0.08;
};

/// A bounding sphere of one link's (scaled) geometry, in the link frame.
struct LinkBound {
  Eigen::Vector3d centre_L = Eigen::Vector3d::Zero();
  double radius = 0.0;  ///< 0: the link has no geometry.
};

class RobotScene {
 public:
  /// @throws InputError for a link_scale entry naming no link or a scale
  /// that is not positive.
  RobotScene(const Device& device, const robot::Model& model,
             const RobotSceneOptions& options = {});

  /// Places every link at its pose in `data` (after ForwardKinematics) and
  /// re-commits the top level.
  void Update(const robot::Data& data);

  /// The scene to query; its hits carry the link instance in Hit::inst_id.
  const Scene& scene() const { return top_; }
  /// The link an instance id belongs to, or -1.
  int LinkOfInstance(std::uint32_t inst_id) const;
  /// Per link (Model::links order): one sphere around all its geometry.
  const std::vector<LinkBound>& link_bounds() const { return bounds_; }
  /// Per link: small spheres that together contain all of its geometry, for
  /// culling rays that cannot meet the robot. Triangles are split until no
  /// edge exceeds cull_cell_m, grouped by the grid cell of their centroid,
  /// and each group gets the sphere around its triangles' vertices; since a
  /// sphere is convex, it holds every triangle of its group whole.
  const std::vector<std::vector<LinkBound>>& cull_spheres() const { return cull_spheres_; }
  /// Per link: its scale factor.
  double link_scale(int link) const { return scales_[link]; }
  int num_triangles() const { return num_triangles_; }

 private:
  const robot::Model& model_;
  std::vector<std::unique_ptr<Scene>> link_scenes_;  // null for links without geometry
  Scene top_;
  std::vector<int> link_instance_;    // per link: its instance id, or -1
  std::vector<int> instance_link_;    // per instance id: its link
  std::vector<double> scales_;
  std::vector<LinkBound> bounds_;
  std::vector<std::vector<LinkBound>> cull_spheres_;
  int num_triangles_ = 0;
};

}  // namespace vigil::raycast
