#include "raycast/robot_scene.h"

#include <cmath>

#include "robot/errors.h"

namespace vigil::raycast {

namespace {

// A cylinder of `radius` and `length` along z, centred, as a 32-sided prism.
void AddCylinder(Scene& scene, const Eigen::Isometry3d& X, double radius, double length) {
  constexpr int kSides = 32;
  Eigen::Matrix3Xf vertices(3, 2 * kSides + 2);
  for (int i = 0; i < kSides; ++i) {
    const double a = 2 * M_PI * i / kSides;
    // Circumscribed polygon: the prism contains the cylinder.
    const double r = radius / std::cos(M_PI / kSides);
    vertices.col(i) << r * std::cos(a), r * std::sin(a), -0.5 * length;
    vertices.col(kSides + i) << r * std::cos(a), r * std::sin(a), 0.5 * length;
  }
  vertices.col(2 * kSides) << 0, 0, -0.5 * length;
  vertices.col(2 * kSides + 1) << 0, 0, 0.5 * length;
  Eigen::Matrix<std::uint32_t, 3, Eigen::Dynamic> triangles(3, 4 * kSides);
  for (std::uint32_t i = 0; i < kSides; ++i) {
    const std::uint32_t j = (i + 1) % kSides;
    triangles.col(4 * i) << i, j, kSides + j;
    triangles.col(4 * i + 1) << i, kSides + j, kSides + i;
    triangles.col(4 * i + 2) << 2 * kSides, j, i;
    triangles.col(4 * i + 3) << 2 * kSides + 1, kSides + i, kSides + j;
  }
  scene.AddMesh(vertices, triangles, X);
}

// Points bounding the link's geometry, for its bounding sphere.
void AppendPrimitiveCorners(const robot::CollisionPrimitive& p, std::vector<Eigen::Vector3d>& out) {
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  switch (p.kind) {
    case robot::CollisionPrimitive::Kind::kBox: half = 0.5 * p.size; break;
    case robot::CollisionPrimitive::Kind::kSphere: half.setConstant(p.size.x()); break;
    case robot::CollisionPrimitive::Kind::kCylinder:
      half << p.size.x() * 1.01, p.size.x() * 1.01, 0.5 * p.size.y();
      break;
  }
  for (int i = 0; i < 8; ++i) {
    out.push_back(p.X_LG * Eigen::Vector3d(i & 1 ? half.x() : -half.x(),
                                           i & 2 ? half.y() : -half.y(),
                                           i & 4 ? half.z() : -half.z()));
  }
}

}  // namespace

RobotScene::RobotScene(const Device& device, const robot::Model& model,
                       const RobotSceneOptions& options)
    : model_(model), top_(device, /*dynamic=*/true) {
  if (!(options.scale > 0)) throw InputError("robot scene: scale must be positive");
  scales_.assign(model.num_links(), options.scale);
  for (const auto& [name, scale] : options.link_scale) {
    const int link = model.FindLink(name);
    if (link < 0) throw InputError("robot scene: link_scale names unknown link '" + name + "'");
    if (!(scale > 0)) throw InputError("robot scene: link_scale of '" + name + "' must be positive");
    scales_[link] = scale;
  }
  link_instance_.assign(model.num_links(), -1);
  bounds_.resize(model.num_links());
  link_scenes_.resize(model.num_links());
  for (int l = 0; l < model.num_links(); ++l) {
    const robot::Link& link = model.links[l];
    if (link.meshes.empty() && link.primitives.empty()) continue;
    auto scene = std::make_unique<Scene>(device);
    std::vector<Eigen::Vector3d> points;
    for (const robot::CollisionMesh& mesh : link.meshes) {
      scene->AddMesh(mesh.vertices_L, mesh.triangles);
      num_triangles_ += static_cast<int>(mesh.triangles.cols());
      for (Eigen::Index v = 0; v < mesh.vertices_L.cols(); ++v) {
        points.push_back(mesh.vertices_L.col(v).cast<double>());
      }
    }
    for (const robot::CollisionPrimitive& p : link.primitives) {
      switch (p.kind) {
        case robot::CollisionPrimitive::Kind::kBox: scene->AddBox(p.X_LG, p.size); break;
        case robot::CollisionPrimitive::Kind::kSphere:
          scene->AddSphere(p.X_LG.translation(), p.size.x());
          break;
        case robot::CollisionPrimitive::Kind::kCylinder:
          AddCylinder(*scene, p.X_LG, p.size.x(), p.size.y());
          break;
      }
      AppendPrimitiveCorners(p, points);
    }
    scene->Commit();
    Eigen::Vector3d lo = points.front(), hi = points.front();
    for (const Eigen::Vector3d& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    LinkBound& bound = bounds_[l];
    bound.centre_L = 0.5 * (lo + hi);
    for (const Eigen::Vector3d& p : points) {
      bound.radius = std::max(bound.radius, (p - bound.centre_L).norm());
    }
    // The instance scales about the link origin.
    bound.centre_L *= scales_[l];
    bound.radius *= scales_[l];
    link_instance_[l] = static_cast<int>(
        top_.AddInstance(*scene, Eigen::Affine3d(Eigen::Scaling(scales_[l]))));
    instance_link_.resize(link_instance_[l] + 1, -1);
    instance_link_[link_instance_[l]] = l;
    link_scenes_[l] = std::move(scene);
  }
  top_.Commit();
}

void RobotScene::Update(const robot::Data& data) {
  for (int l = 0; l < model_.num_links(); ++l) {
    if (link_instance_[l] < 0) continue;
    Eigen::Affine3d X_WL = Eigen::Affine3d::Identity();
    X_WL.linear() = data.R_WL[l] * scales_[l];
    X_WL.translation() = data.p_WL[l];
    top_.SetInstanceTransform(static_cast<std::uint32_t>(link_instance_[l]), X_WL);
  }
  top_.Commit();
}

int RobotScene::LinkOfInstance(std::uint32_t inst_id) const {
  if (inst_id >= instance_link_.size()) return -1;
  return instance_link_[inst_id];
}

}  // namespace vigil::raycast
