#pragma once
/// @file
/// Slow, obviously-correct kinematics: the reference that tests check
/// robot/kinematics.h against, and the baseline of `vigil bench kinematics`.
/// Every link pose is recomputed from the world along its path with 4×4
/// transforms and every Jacobian column is found by walking the tree. It
/// allocates; never use it in a hot loop.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "robot/model.h"

namespace vigil::robot {

/// Pose X_WL of one link, built from scratch along its path.
Eigen::Isometry3d ReferenceLinkPose(const Model& model, const Eigen::VectorXd& q,
                                    int link);

/// Everything ComputeAllKinematics() computes, the slow way.
struct ReferenceKinematics {
  std::vector<Eigen::Isometry3d> X_WL;
  Eigen::Matrix3Xd p_WS;
  std::vector<Eigen::Matrix3Xd> J_WS;  ///< Per sphere, 3×n.
};
ReferenceKinematics ComputeReferenceKinematics(const Model& model,
                                               const Eigen::VectorXd& q);

}  // namespace vigil::robot
