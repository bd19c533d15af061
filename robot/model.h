#pragma once
/// @file
/// The immutable robot model shared by the self-filter, the reachability grid
/// and the NMPC (paper, Section III-A). Build it once with LoadRobot() or
/// LoadUrdfRobot() (robot/loader.h) and keep it const; per-thread scratch
/// lives in robot::Data (robot/kinematics.h), Pinocchio style.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vigil::robot {

/// How the URDF root is attached to the world.
enum class BaseType {
  kFixed,  ///< The URDF root is the world frame.
  kOmni,   ///< Prismatic x, prismatic y, revolute yaw (about world z) ahead of
           ///< the URDF root, expressed in the world frame (paper, III-A).
  kDifferential,  ///< The same three joints, but the platform cannot move
                  ///< sideways: the controller adds the non-holonomic
                  ///< constraint −sin(q3)·v1 + cos(q3)·v2 = 0 (paper, III-A).
};

/// True for the bases that add the planar x, y, yaw joints.
inline bool HasPlanarBase(BaseType base) { return base != BaseType::kFixed; }

std::string_view ToString(BaseType base);

enum class DofType { kRevolute, kPrismatic };

/// One actuated degree of freedom (a column of every Jacobian).
struct Dof {
  std::string name;
  DofType type = DofType::kRevolute;
  int link = -1;  ///< The child link this joint moves.
  /// Position limits [rad] or [m]; -inf/+inf for continuous or unbounded
  /// joints (the omni base's x, y and yaw by default).
  double q_min = 0.0;
  double q_max = 0.0;
  double v_max = 0.0;  ///< Absolute velocity limit [rad/s] or [m/s], > 0.
  /// Absolute acceleration limit [rad/s²] or [m/s²], > 0; +inf when the
  /// robot came from a bare URDF, which has none.
  double a_max = 0.0;
};

/// A triangle mesh in its link's frame L (URDF collision origin and scale
/// already applied). float vertices and uint32 indices, as Embree takes them.
struct CollisionMesh {
  std::string source;  ///< The resolved file it was loaded from.
  Eigen::Matrix3Xf vertices_L;
  Eigen::Matrix<std::uint32_t, 3, Eigen::Dynamic> triangles;
};

/// A URDF collision primitive in its link's frame L.
struct CollisionPrimitive {
  enum class Kind { kBox, kSphere, kCylinder };
  Kind kind = Kind::kBox;
  Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
  /// Box: full extents (x, y, z) [m]. Sphere: (radius, 0, 0).
  /// Cylinder: (radius, length, 0), axis along the geometry's z.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
};

/// A link frame of the kinematic tree. Links are stored in topological
/// order: parent < child.
struct Link {
  std::string name;
  int parent = -1;  ///< Parent link index; -1 for the first link (world).
  int dof = -1;     ///< The dof of the joint from parent to this link; -1 if fixed.
  /// True for the omni base's intermediate frames, which are not URDF links.
  bool is_virtual = false;
  /// Links welded together by fixed joints share one rigid body index.
  int body = -1;
  /// Joint frame J in the parent frame P (the URDF joint origin).
  Eigen::Vector3d p_PJ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond quat_PJ = Eigen::Quaterniond::Identity();
  /// Unit joint axis, expressed in J (= in this link's frame).
  Eigen::Vector3d axis_J = Eigen::Vector3d::UnitZ();
  /// The dofs on the path from the world to this link, in increasing order.
  std::vector<int> support;
  std::vector<CollisionMesh> meshes;
  std::vector<CollisionPrimitive> primitives;
  /// The meshes and primitives are the URDF's visual ones: the link has no
  /// collision element (UrdfRobotOptions::visual_when_no_collision).
  bool geometry_from_visual = false;
};

/// One sphere of the robot's sphere model (paper, Section IV-A, Fig. 3).
struct Sphere {
  int link = -1;
  Eigen::Vector3d p_LC = Eigen::Vector3d::Zero();  ///< Centre, in link frame L.
  double radius = 0.0;                              ///< [m], > 0.
};

/// A URDF joint that is not a dof: a joint off the path from the root to the
/// end-effector (gripper fingers, a camera mount) that the YAML did not ask to
/// control, or a mimic joint. It is held at `value` [rad or m]: its motion at
/// that value is folded into its link's p_PJ and quat_PJ, so kinematics sees
/// a fixed joint. A mimic joint's value is multiplier · value(master) +
/// offset, as URDF's <mimic> defines it.
struct HeldJoint {
  std::string name;
  int link = -1;        ///< The child link it would move.
  double value = 0.0;   ///< The value it is held at.
  std::string mimic_of; ///< The master joint, or empty.
};

/// A pair of robot spheres that must not touch: eqs. (14)–(16).
struct SelfCollisionPair {
  int a = -1;  ///< Sphere index, a < b.
  int b = -1;
  double min_distance = 0.0;  ///< d_R,a,b,min = r_a + r_b, eq. (16).
};

/// The robot: kinematic tree, limits, sphere model, collision geometry.
/// Plain data, built once by the loaders and then used const.
struct Model {
  std::string name;
  BaseType base = BaseType::kFixed;
  std::vector<Link> links;  ///< Topological order; link 0 is the first frame.
  std::vector<Dof> dofs;    ///< Order of q, v and every Jacobian column.
  /// Movable URDF joints that are not dofs (see HeldJoint).
  std::vector<HeldJoint> held_joints;
  std::vector<Sphere> spheres;
  std::vector<SelfCollisionPair> self_collision_pairs;
  /// Link name pairs excluded from self-collision by configuration.
  std::vector<std::pair<std::string, std::string>> self_collision_exclude;
  int ee_link = -1;  ///< The end-effector link.
  Eigen::VectorXd home;

  int num_dofs() const { return static_cast<int>(dofs.size()); }
  int num_links() const { return static_cast<int>(links.size()); }
  int num_spheres() const { return static_cast<int>(spheres.size()); }
  /// Links that are in the URDF (not the omni base's virtual frames).
  int num_urdf_links() const;

  /// The index of the named link, or -1.
  int FindLink(std::string_view name) const;
  /// The index of the named dof, or -1.
  int FindDof(std::string_view name) const;
  /// The index of the named held joint, or -1.
  int FindHeldJoint(std::string_view name) const;

  Eigen::VectorXd q_min() const;
  Eigen::VectorXd q_max() const;
  Eigen::VectorXd v_max() const;
  Eigen::VectorXd a_max() const;
};

/// Fills every link's `support` and `body` and the model's
/// `self_collision_pairs` from the tree, the spheres and
/// `self_collision_exclude`. Two spheres form a pair unless they are on the
/// same rigid body or on bodies joined by one movable joint (adjacent), or
/// their links are excluded. Links welded by fixed joints count as one body,
/// since a fixed joint cannot separate them (paper, Section IV-A: pairs of
/// one link or of subsequent links are left to the joint limits).
/// @pre links are in topological order and the exclude names exist.
void FinalizeModel(Model& model);

}  // namespace vigil::robot
