#pragma once
/// @file
/// A simulated world for the simulated sensors: static meshes and shapes,
/// and animated people made of capsules who walk along waypoints and reach
/// out with an arm. Loaded from a world YAML (format in data/worlds/README.md);
/// WorldScene puts it into Embree at any time t.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raycast/scene.h"
#include "robot/model.h"

namespace vigil::perception {

/// A segment swept by a sphere (a sphere when p0 == p1), in the world frame.
struct Capsule {
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

/// A walking person. Between waypoints the pelvis moves linearly; before
/// the first and after the last waypoint they stand still. They face the
/// direction of travel and turn towards each new one at a bounded yaw rate
/// (HeadingAt), and their steps fade in and out: turning or stepping in one
/// instant would move a hand or a foot faster than any person can. During a reach the right hand moves
/// towards `target` (as far as the arm reaches), blending in and out over
/// `blend_s`.
struct HumanMotion {
  struct Waypoint {
    double t_s = 0.0;
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();  ///< Floor position [m], world.
  };
  struct Reach {
    double t_start_s = 0.0;
    double t_end_s = 0.0;
    Eigen::Vector3d target_W = Eigen::Vector3d::Zero();
  };
  double height_m = 1.75;
  std::vector<Waypoint> path;  ///< At least one; times increasing.
  std::vector<Reach> reaches;
  double blend_s = 0.5;

  /// The body's capsules at time t: torso, head, two legs, two arms
  /// (right arm last).
  std::vector<Capsule> CapsulesAt(double t_s) const;
  /// The direction the person faces at time t [rad], world yaw.
  double HeadingAt(double t_s) const;
};

struct WorldObject {
  enum class Kind { kPlane, kBox, kSphere, kCapsule, kMesh, kHuman };
  std::string name;
  Kind kind = Kind::kBox;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  ///< Pose (not planes, capsules, humans).
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          ///< Box extents; sphere radius in x.
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();       ///< Plane normal; the point is X_WO's origin.
  Capsule capsule;                                          ///< kCapsule.
  robot::CollisionMesh mesh;                                ///< kMesh (scale applied).
  HumanMotion human;                                        ///< kHuman.
  bool animated() const { return kind == Kind::kHuman; }
};

struct World {
  std::vector<WorldObject> objects;
  int Find(std::string_view name) const;
};

/// Loads a world YAML. Mesh paths are relative to the file.
/// @throws InputError "<file>:<line>: <field>: <problem>".
World LoadWorld(const std::filesystem::path& file);

/// The world in Embree at one time. Hits map back to objects.
class WorldScene {
 public:
  /// Keeps a reference to `world`, which must outlive the scene.
  WorldScene(const raycast::Device& device, const World& world);
  /// A temporary world would dangle (a test built one so, 2026-12-18:
  /// AddressSanitizer's stack-use-after-scope): refused at compile time.
  WorldScene(const raycast::Device& device, World&& world) = delete;
  /// Moves every animated object to time t and re-commits.
  void SetTime(double t_s);
  const raycast::Scene& scene() const { return scene_; }
  /// The object a geometry belongs to, or -1.
  int ObjectOfGeometry(std::uint32_t geom_id) const;
  const World& world() const { return world_; }

 private:
  const World& world_;
  raycast::Scene scene_;
  std::vector<int> geometry_object_;
  std::vector<std::vector<std::uint32_t>> human_geometries_;  // per object
};

}  // namespace vigil::perception
