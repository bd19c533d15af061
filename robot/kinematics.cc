#include "robot/kinematics.h"

#include <cmath>
#include <sstream>

#include "robot/errors.h"

namespace vigil::robot {

Data::Data(const Model& model)
    : R_WL(model.links.size(), Eigen::Matrix3d::Identity()),
      p_WL(model.links.size(), Eigen::Vector3d::Zero()),
      quat_WL(model.links.size(), Eigen::Quaterniond::Identity()),
      axis_W(Eigen::Matrix3Xd::Zero(3, model.num_dofs())),
      origin_W(Eigen::Matrix3Xd::Zero(3, model.num_dofs())),
      p_WS(Eigen::Matrix3Xd::Zero(3, model.num_spheres())),
      J_WS(Eigen::Matrix3Xd::Zero(3, model.num_spheres() * model.num_dofs())),
      J_ee(Eigen::Matrix<double, 7, Eigen::Dynamic>::Zero(7, model.num_dofs())) {}

void ForwardKinematics(const Model& model, Data& data,
                       const Eigen::Ref<const Eigen::VectorXd>& q) {
  VIGIL_DEMAND(q.size() == model.num_dofs(), "q has the wrong size");
  for (int i = 0; i < model.num_links(); ++i) {
    const Link& link = model.links[i];
    Eigen::Quaterniond quat_WJ;
    Eigen::Vector3d p_WJ;
    if (link.parent < 0) {
      quat_WJ = link.quat_PJ;
      p_WJ = link.p_PJ;
    } else {
      quat_WJ = data.quat_WL[link.parent] * link.quat_PJ;
      p_WJ = data.p_WL[link.parent] + data.R_WL[link.parent] * link.p_PJ;
    }
    if (link.dof < 0) {
      data.quat_WL[i] = quat_WJ;
      data.p_WL[i] = p_WJ;
      data.R_WL[i] = quat_WJ.toRotationMatrix();
      continue;
    }
    const double value = q[link.dof];
    if (model.dofs[link.dof].type == DofType::kRevolute) {
      const double half = 0.5 * value;
      const double s = std::sin(half);
      const Eigen::Quaterniond joint(std::cos(half), s * link.axis_J.x(),
                                     s * link.axis_J.y(), s * link.axis_J.z());
      data.quat_WL[i] = quat_WJ * joint;
      data.R_WL[i] = data.quat_WL[i].toRotationMatrix();
      data.p_WL[i] = p_WJ;
      // The rotation about axis_J leaves axis_J fixed: axis_W = R_WL axis_J.
      data.axis_W.col(link.dof) = data.R_WL[i] * link.axis_J;
    } else {
      data.quat_WL[i] = quat_WJ;
      data.R_WL[i] = quat_WJ.toRotationMatrix();
      data.axis_W.col(link.dof) = data.R_WL[i] * link.axis_J;
      data.p_WL[i] = p_WJ + value * data.axis_W.col(link.dof);
    }
    data.origin_W.col(link.dof) = p_WJ;
  }
}

void ComputeSphereCentres(const Model& model, Data& data) {
  for (int s = 0; s < model.num_spheres(); ++s) {
    const Sphere& sphere = model.spheres[s];
    data.p_WS.col(s) =
        data.p_WL[sphere.link] + data.R_WL[sphere.link] * sphere.p_LC;
  }
}

namespace {

// Column d of the Jacobian of a point p_W attached downstream of dof d.
inline Eigen::Vector3d PointJacobianColumn(const Model& model,
                                           const Data& data, int d,
                                           const Eigen::Vector3d& p_W) {
  const auto z = data.axis_W.col(d);
  if (model.dofs[d].type == DofType::kPrismatic) return z;
  return z.cross(p_W - data.origin_W.col(d));
}

}  // namespace

void ComputeSphereJacobian(const Model& model, Data& data, int s) {
  const int n = model.num_dofs();
  const Eigen::Vector3d p_WS = data.p_WS.col(s);
  for (const int d : model.links[model.spheres[s].link].support) {
    data.J_WS.col(s * n + d) = PointJacobianColumn(model, data, d, p_WS);
  }
}

void ComputeSphereJacobians(const Model& model, Data& data) {
  for (int s = 0; s < model.num_spheres(); ++s) ComputeSphereJacobian(model, data, s);
}

void ComputeEndEffectorJacobian(const Model& model, Data& data) {
  const int ee = model.ee_link;
  const Eigen::Vector3d& p_WE = data.p_WL[ee];
  const Eigen::Quaterniond& quat = data.quat_WL[ee];
  const Eigen::Vector3d v = quat.vec();
  for (const int d : model.links[ee].support) {
    data.J_ee.col(d).head<3>() = PointJacobianColumn(model, data, d, p_WE);
    if (model.dofs[d].type == DofType::kRevolute) {
      // dQ/dq_d = ½ [0, z] ⊗ Q with the world-frame axis z.
      const Eigen::Vector3d z = data.axis_W.col(d);
      data.J_ee(3, d) = -0.5 * z.dot(v);
      data.J_ee.col(d).tail<3>() = 0.5 * (quat.w() * z + z.cross(v));
    } else {
      data.J_ee.col(d).tail<4>().setZero();
    }
  }
}

void ComputeAllKinematics(const Model& model, Data& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q) {
  ForwardKinematics(model, data, q);
  ComputeSphereCentres(model, data);
  ComputeSphereJacobians(model, data);
  ComputeEndEffectorJacobian(model, data);
}

Pose EndEffectorPose(const Model& model, const Data& data) {
  return {data.p_WL[model.ee_link], data.quat_WL[model.ee_link]};
}

Eigen::Matrix<double, 7, 1> EndEffectorPoseVector(const Model& model,
                                                  const Data& data) {
  const Pose pose = EndEffectorPose(model, data);
  Eigen::Matrix<double, 7, 1> y;
  y << pose.p, pose.quat.w(), pose.quat.x(), pose.quat.y(), pose.quat.z();
  return y;
}

void AddPointHessian(const Model& model, const Data& data, int link,
                     const Eigen::Vector3d& p_W, const Eigen::Vector3d& w_W,
                     Eigen::Ref<Eigen::MatrixXd> H) {
  const std::vector<int>& support = model.links[link].support;
  for (size_t ib = 0; ib < support.size(); ++ib) {
    const int b = support[ib];
    const Eigen::Vector3d J_b = PointJacobianColumn(model, data, b, p_W);
    for (size_t ia = 0; ia <= ib; ++ia) {
      const int a = support[ia];
      if (model.dofs[a].type == DofType::kPrismatic) continue;
      // ∂²p/∂q_a∂q_b = z_a × J_b for a upstream of b.
      const double h = w_W.dot(data.axis_W.col(a).cross(J_b));
      H(a, b) += h;
      if (a != b) H(b, a) += h;
    }
  }
}

void AddEndEffectorHessian(const Model& model, const Data& data,
                           const Eigen::Matrix<double, 7, 1>& w,
                           Eigen::Ref<Eigen::MatrixXd> H) {
  const int ee = model.ee_link;
  AddPointHessian(model, data, ee, data.p_WL[ee], w.head<3>(), H);
  const Eigen::Quaterniond& quat = data.quat_WL[ee];
  const std::vector<int>& support = model.links[ee].support;
  for (size_t ib = 0; ib < support.size(); ++ib) {
    const int b = support[ib];
    if (model.dofs[b].type == DofType::kPrismatic) continue;
    const Eigen::Vector3d z_b = data.axis_W.col(b);
    for (size_t ia = 0; ia <= ib; ++ia) {
      const int a = support[ia];
      if (model.dofs[a].type == DofType::kPrismatic) continue;
      const Eigen::Vector3d z_a = data.axis_W.col(a);
      // s = [0,z_a] ⊗ [0,z_b]; ∂²Q/∂q_a∂q_b = ¼ s ⊗ Q.
      const Eigen::Vector3d c = z_a.cross(z_b);
      const Eigen::Quaterniond s(-z_a.dot(z_b), c.x(), c.y(), c.z());
      const Eigen::Quaterniond t = s * quat;
      const double h = 0.25 * (w[3] * t.w() + w[4] * t.x() + w[5] * t.y() +
                               w[6] * t.z());
      H(a, b) += h;
      if (a != b) H(b, a) += h;
    }
  }
}

void CheckConfiguration(const Model& model, const Eigen::VectorXd& q,
                        const std::string& what) {
  if (q.size() != model.num_dofs()) {
    std::ostringstream msg;
    msg << what << ": expected " << model.num_dofs() << " joint values (";
    for (int i = 0; i < model.num_dofs(); ++i) {
      msg << (i ? ", " : "") << model.dofs[i].name;
    }
    msg << "), got " << q.size();
    throw InputError(msg.str());
  }
  for (int i = 0; i < q.size(); ++i) {
    if (!std::isfinite(q[i])) {
      std::ostringstream msg;
      msg << what << ": value " << i + 1 << " (" << model.dofs[i].name
          << ") is " << q[i] << ", expected a finite number";
      throw InputError(msg.str());
    }
  }
}

}  // namespace vigil::robot
