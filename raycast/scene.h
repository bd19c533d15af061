#pragma once
/// @file
/// Vigil's one RAII layer over Embree 3: a device whose errors become
/// exceptions, scenes of triangle meshes and analytic shapes, instances, and
/// single-ray and 16-wide packet queries. No Embree header leaks out of
/// raycast/: the packet types mirror Embree's layout (checked at compile
/// time in scene.cc).
///
/// After Commit(), every query is const and thread-safe; changing a scene
/// (new geometry, a moved instance) needs another Commit() before queries.

#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vigil::raycast {

/// An error Embree reported (RTCError code and Embree's message).
class EmbreeError : public std::runtime_error {
 public:
  EmbreeError(int code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

/// Geometry and instance ids of a miss.
inline constexpr std::uint32_t kNoHit = std::numeric_limits<std::uint32_t>::max();

/// An Embree device. Embree reports errors through a callback; Vigil records
/// the first one and every raycast call that reached Embree throws it as an
/// EmbreeError before returning.
class Device {
 public:
  /// @param config Embree's device configuration string ("" = defaults).
  /// @throws EmbreeError when Embree cannot create the device.
  explicit Device(const std::string& config = "");
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  /// Throws the first error recorded since the last call, naming `call`.
  void ThrowIfError(const char* call) const;

  struct Impl;
  Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// 16 rays, structure of arrays, laid out exactly as Embree's RTCRayHit16.
/// Start from Scene::ResetPacket (every lane off), then fill org, dir, tnear
/// and tfar of the lanes to trace: a lane is traced when tfar > tnear. After
/// Intersect16: tfar is the hit distance (in units of |dir|) and
/// geom_id/inst_id the hit, kNoHit on a miss (tfar unchanged).
struct alignas(64) RayHitPacket16 {
  float org_x[16], org_y[16], org_z[16], tnear[16];
  float dir_x[16], dir_y[16], dir_z[16], time[16];
  float tfar[16];
  std::uint32_t mask[16], id[16], flags[16];
  float ng_x[16], ng_y[16], ng_z[16], u[16], v[16];
  std::uint32_t prim_id[16], geom_id[16], inst_id[16];
};

/// One ray's result.
struct Hit {
  float t = std::numeric_limits<float>::infinity();  ///< In units of |dir|.
  std::uint32_t geom_id = kNoHit;  ///< Geometry in the scene (or in the instanced scene).
  std::uint32_t inst_id = kNoHit;  ///< Instance in the top scene, or kNoHit.
  std::uint32_t prim_id = kNoHit;
  bool hit() const { return geom_id != kNoHit; }
};

/// A scene: triangle meshes, analytic shapes and instances of other scenes.
/// Geometry ids count up from 0 in the order things are added.
class Scene {
 public:
  /// @param dynamic Build for frequent re-commits (a top-level scene of
  /// moving instances) rather than for the fastest queries.
  explicit Scene(const Device& device, bool dynamic = false);
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  /// A triangle mesh, vertices placed with X (vertices in the mesh frame M,
  /// X = X_SM, S this scene's frame). @returns its geometry id.
  std::uint32_t AddMesh(const Eigen::Matrix3Xf& vertices_M,
                        const Eigen::Matrix<std::uint32_t, 3, Eigen::Dynamic>& triangles,
                        const Eigen::Isometry3d& X_SM = Eigen::Isometry3d::Identity());
  /// An analytic sphere.
  std::uint32_t AddSphere(const Eigen::Vector3d& centre, double radius);
  /// An analytic capsule: the segment p0–p1 swept by a sphere of `radius`.
  std::uint32_t AddCapsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           double radius);
  /// A box of full extents `size`, centred at X_SB (12 triangles).
  std::uint32_t AddBox(const Eigen::Isometry3d& X_SB, const Eigen::Vector3d& size);
  /// A square of side 2·half_extent through `point` with unit `normal`: a
  /// plane for every practical purpose (2 triangles).
  std::uint32_t AddPlane(const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                         double half_extent = 1000.0);
  /// An instance of a committed scene placed with X_SC. The child must
  /// outlive this scene.
  /// X_SC may scale (a padded robot link).
  std::uint32_t AddInstance(const Scene& child, const Eigen::Affine3d& X_SC);
  /// Moves an instance; takes effect at the next Commit().
  void SetInstanceTransform(std::uint32_t instance_id, const Eigen::Affine3d& X_SC);
  /// Moves a capsule's end points and radius; takes effect at the next Commit().
  void UpdateCapsule(std::uint32_t geom_id, const Eigen::Vector3d& p0,
                     const Eigen::Vector3d& p1, double radius);
  /// Moves a sphere; takes effect at the next Commit().
  void UpdateSphere(std::uint32_t geom_id, const Eigen::Vector3d& centre, double radius);

  /// Builds the acceleration structure. @throws EmbreeError.
  void Commit();

  /// The nearest hit along origin + t·dir for t in [t_near, t_far].
  Hit Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir,
                float t_near = 0.0f, float t_far = std::numeric_limits<float>::infinity()) const;

  /// Traces the valid lanes of a packet in place (rtcIntersect16).
  /// @param coherent The rays share an origin and nearly a direction (an
  /// image tile): lets Embree traverse them together.
  void Intersect16(RayHitPacket16& packet, bool coherent = true) const;

  /// Sets up a packet with every lane off (tfar = tnear = 0) and no hit.
  static void ResetPacket(RayHitPacket16& packet);

  struct Impl;
  Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace vigil::raycast
