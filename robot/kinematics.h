#pragma once
/// @file
/// Forward kinematics, Jacobians and second derivatives of the robot model.
///
/// Pinocchio style: `const Model&` plus one mutable `Data` per thread; none
/// of these functions allocates, so the NMPC can call them thousands of times
/// per control step.
///
/// Frames: W is the world, L a link, S a sphere centre, E the end-effector
/// link. q is ordered as Model::dofs (for an omni base: x, y, yaw first).
///
/// End-effector pose y = f(q) of eq. (2) with m = 7: position p_WE, then the
/// unit quaternion (w, x, y, z) of R_WE. The quaternion is built by chaining
/// joint quaternions, not converted from a rotation matrix, so it is a smooth
/// (continuous) function of q — a matrix-to-quaternion conversion would flip
/// sign somewhere. The NMPC must still treat ±quat as the same orientation.
///
/// Second derivatives. The NMPC's exact Lagrangian Hessian needs, for each
/// point p(q) (sphere centre, end-effector) and each weight vector w (a
/// multiplier times a residual), the contraction Σ_c w_c ∇²p_c(q). Vigil
/// computes exactly that n×n matrix (AddPointHessian,
/// AddEndEffectorHessian) rather than the n×n×3 tensor: the same exactness,
/// O(n²) per point, nothing stored. For joints a upstream of (or equal to) b
/// on the point's path, with world axes z and Jacobian column J_b:
///   ∂²p/∂q_a∂q_b = z_a × J_b            (a revolute; 0 if a is prismatic)
///   ∂²Q/∂q_a∂q_b = ¼ [0,z_a]⊗[0,z_b]⊗Q   (a, b revolute; 0 otherwise)
/// The choice is measured in `vigil bench kinematics`.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "robot/model.h"

namespace vigil::robot {

/// End-effector pose as position plus unit quaternion.
struct Pose {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond quat = Eigen::Quaterniond::Identity();
};

/// Per-thread kinematic results and scratch for one Model.
struct Data {
  explicit Data(const Model& model);

  // Filled by ForwardKinematics:
  std::vector<Eigen::Matrix3d> R_WL;        ///< Per link: rotation of L in W.
  std::vector<Eigen::Vector3d> p_WL;        ///< Per link: origin of L in W.
  std::vector<Eigen::Quaterniond> quat_WL;  ///< Per link, chained (smooth in q).
  Eigen::Matrix3Xd axis_W;    ///< Per dof: unit joint axis in W.
  Eigen::Matrix3Xd origin_W;  ///< Per dof: a point on the joint axis, in W.

  // Filled by ComputeSphereCentres:
  Eigen::Matrix3Xd p_WS;  ///< Per sphere: centre in W.

  // Filled by ComputeSphereJacobians: 3 × (num_spheres · num_dofs);
  // sphere s occupies columns [s·n, (s+1)·n). Use SphereJacobian().
  Eigen::Matrix3Xd J_WS;

  // Filled by ComputeEndEffectorJacobian: 7 × n, rows (p_x, p_y, p_z,
  // quat_w, quat_x, quat_y, quat_z), the derivative of EndEffectorPose().
  Eigen::Matrix<double, 7, Eigen::Dynamic> J_ee;
};

/// Computes every link pose and every dof axis for configuration q.
/// @pre q.size() == model.num_dofs() and q is finite (CheckConfiguration).
void ForwardKinematics(const Model& model, Data& data,
                       const Eigen::Ref<const Eigen::VectorXd>& q);

/// Sphere centres p_WS. @pre ForwardKinematics.
void ComputeSphereCentres(const Model& model, Data& data);

/// Jacobians ∂p_WS/∂q of every sphere centre. Columns of dofs that do not
/// move the sphere's link stay zero. @pre ComputeSphereCentres.
void ComputeSphereJacobians(const Model& model, Data& data);
/// The same for sphere s alone (its block of data.J_WS).
void ComputeSphereJacobian(const Model& model, Data& data, int s);

/// The 7×n Jacobian of the end-effector pose (position, quaternion wxyz).
/// @pre ForwardKinematics.
void ComputeEndEffectorJacobian(const Model& model, Data& data);

/// ForwardKinematics, sphere centres, their Jacobians and the end-effector
/// Jacobian: everything one NMPC node needs.
void ComputeAllKinematics(const Model& model, Data& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q);

/// The 3×n block of sphere s in data.J_WS.
inline auto SphereJacobian(const Model& model, const Data& data, int s) {
  return data.J_WS.middleCols(s * model.num_dofs(), model.num_dofs());
}

/// The end-effector pose. @pre ForwardKinematics.
Pose EndEffectorPose(const Model& model, const Data& data);

/// y = f(q) of eq. (2): (p_x, p_y, p_z, quat_w, quat_x, quat_y, quat_z).
Eigen::Matrix<double, 7, 1> EndEffectorPoseVector(const Model& model,
                                                  const Data& data);

/// H += Σ_c w_W[c] ∂²p_c/∂q∂q, for a point p_W rigidly attached to `link`
/// (its current world position given). H is n×n and stays symmetric.
/// @pre ForwardKinematics.
void AddPointHessian(const Model& model, const Data& data, int link,
                     const Eigen::Vector3d& p_W, const Eigen::Vector3d& w_W,
                     Eigen::Ref<Eigen::MatrixXd> H);

/// H += Σ_c w[c] ∂²y_c/∂q∂q for the end-effector pose y of eq. (2), with w
/// ordered as EndEffectorPoseVector. @pre ForwardKinematics.
void AddEndEffectorHessian(const Model& model, const Data& data,
                           const Eigen::Matrix<double, 7, 1>& w,
                           Eigen::Ref<Eigen::MatrixXd> H);

/// Validates a user-supplied configuration: its size and that every entry is
/// finite. @throws InputError naming `what` (an argument or file) and the
/// problem.
void CheckConfiguration(const Model& model, const Eigen::VectorXd& q,
                        const std::string& what);

}  // namespace vigil::robot
