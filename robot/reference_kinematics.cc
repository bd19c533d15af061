#include "robot/reference_kinematics.h"

namespace vigil::robot {

namespace {

// Pose of the joint frame J of `link` (before its joint moves it).
Eigen::Isometry3d JointFramePose(const Model& model, const Eigen::VectorXd& q,
                                 int link) {
  const Link& l = model.links[link];
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();
  X_PJ.linear() = l.quat_PJ.toRotationMatrix();
  X_PJ.translation() = l.p_PJ;
  if (l.parent < 0) return X_PJ;
  return ReferenceLinkPose(model, q, l.parent) * X_PJ;
}

bool IsAncestorOrSelf(const Model& model, int ancestor, int link) {
  for (int l = link; l >= 0; l = model.links[l].parent) {
    if (l == ancestor) return true;
  }
  return false;
}

}  // namespace

Eigen::Isometry3d ReferenceLinkPose(const Model& model, const Eigen::VectorXd& q,
                                    int link) {
  const Link& l = model.links[link];
  Eigen::Isometry3d X_JL = Eigen::Isometry3d::Identity();
  if (l.dof >= 0) {
    if (model.dofs[l.dof].type == DofType::kRevolute) {
      X_JL.linear() = Eigen::AngleAxisd(q[l.dof], l.axis_J).toRotationMatrix();
    } else {
      X_JL.translation() = q[l.dof] * l.axis_J;
    }
  }
  return JointFramePose(model, q, link) * X_JL;
}

ReferenceKinematics ComputeReferenceKinematics(const Model& model,
                                               const Eigen::VectorXd& q) {
  ReferenceKinematics out;
  const int n = model.num_dofs();
  for (int l = 0; l < model.num_links(); ++l) {
    out.X_WL.push_back(ReferenceLinkPose(model, q, l));
  }
  out.p_WS.resize(3, model.num_spheres());
  for (int s = 0; s < model.num_spheres(); ++s) {
    const Sphere& sphere = model.spheres[s];
    out.p_WS.col(s) = out.X_WL[sphere.link] * sphere.p_LC;
    Eigen::Matrix3Xd J = Eigen::Matrix3Xd::Zero(3, n);
    for (int d = 0; d < n; ++d) {
      const int joint_link = model.dofs[d].link;
      if (!IsAncestorOrSelf(model, joint_link, sphere.link)) continue;
      const Eigen::Isometry3d X_WJ = JointFramePose(model, q, joint_link);
      const Eigen::Vector3d z = X_WJ.linear() * model.links[joint_link].axis_J;
      J.col(d) = model.dofs[d].type == DofType::kRevolute
                     ? Eigen::Vector3d(z.cross(out.p_WS.col(s) - X_WJ.translation()))
                     : z;
    }
    out.J_WS.push_back(std::move(J));
  }
  return out;
}

}  // namespace vigil::robot
