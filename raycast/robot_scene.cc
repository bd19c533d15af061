#include "raycast/robot_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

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

using Triangle = std::array<Eigen::Vector3d, 3>;

// Splits triangles until every edge is at most `cell` long.
void SplitTriangles(std::vector<Triangle>& triangles, double cell) {
  std::vector<Triangle> done;
  while (!triangles.empty()) {
    const Triangle t = triangles.back();
    triangles.pop_back();
    const double longest = std::max({(t[0] - t[1]).norm(), (t[1] - t[2]).norm(), (t[2] - t[0]).norm()});
    if (longest <= cell) {
      done.push_back(t);
      continue;
    }
    const Eigen::Vector3d a = 0.5 * (t[0] + t[1]), b = 0.5 * (t[1] + t[2]), c = 0.5 * (t[2] + t[0]);
    triangles.push_back({t[0], a, c});
    triangles.push_back({a, t[1], b});
    triangles.push_back({c, b, t[2]});
    triangles.push_back({a, b, c});
  }
  triangles = std::move(done);
}

std::vector<LinkBound> CullSpheres(std::vector<Triangle> triangles, double cell) {
  SplitTriangles(triangles, cell);
  struct Group {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    std::vector<int> members;
  };
  std::map<std::array<long, 3>, Group> groups;
  for (int i = 0; i < static_cast<int>(triangles.size()); ++i) {
    const Eigen::Vector3d centroid = (triangles[i][0] + triangles[i][1] + triangles[i][2]) / 3.0;
    Group& g = groups[{std::lround(std::floor(centroid.x() / cell)), std::lround(std::floor(centroid.y() / cell)),
                       std::lround(std::floor(centroid.z() / cell))}];
    for (const Eigen::Vector3d& v : triangles[i]) {
      g.lo = g.lo.cwiseMin(v);
      g.hi = g.hi.cwiseMax(v);
    }
    g.members.push_back(i);
  }
  std::vector<LinkBound> out;
  for (const auto& [key, g] : groups) {
    LinkBound sphere;
    sphere.centre_L = 0.5 * (g.lo + g.hi);
    for (const int i : g.members) {
      for (const Eigen::Vector3d& v : triangles[i]) {
        sphere.radius = std::max(sphere.radius, (v - sphere.centre_L).norm());
      }
    }
    out.push_back(sphere);
  }
  return out;
}

}  // namespace

RobotScene::RobotScene(const Device& device, const robot::Model& model,
                       const RobotSceneOptions& options)
    : model_(model), top_(device, /*dynamic=*/true) {
  if (!(options.scale > 0)) throw InputError("robot scene: scale must be positive");
  if (!(options.cull_cell_m > 0)) throw InputError("robot scene: cull_cell_m must be positive");
  scales_.assign(model.num_links(), options.scale);
  for (const auto& [name, scale] : options.link_scale) {
    const int link = model.FindLink(name);
    if (link < 0) throw InputError("robot scene: link_scale names unknown link '" + name + "'");
    if (!(scale > 0)) throw InputError("robot scene: link_scale of '" + name + "' must be positive");
    scales_[link] = scale;
  }
  link_instance_.assign(model.num_links(), -1);
  bounds_.resize(model.num_links());
  cull_spheres_.resize(model.num_links());
  link_scenes_.resize(model.num_links());
  for (int l = 0; l < model.num_links(); ++l) {
    const robot::Link& link = model.links[l];
    if (link.meshes.empty() && link.primitives.empty()) continue;
    auto scene = std::make_unique<Scene>(device);
    std::vector<Eigen::Vector3d> points;
    std::vector<Triangle> triangles;
    for (const robot::CollisionMesh& mesh : link.meshes) {
      scene->AddMesh(mesh.vertices_L, mesh.triangles);
      num_triangles_ += static_cast<int>(mesh.triangles.cols());
      for (Eigen::Index v = 0; v < mesh.vertices_L.cols(); ++v) {
        points.push_back(mesh.vertices_L.col(v).cast<double>());
      }
      for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
        Triangle tri;
        for (int k = 0; k < 3; ++k) tri[k] = scales_[l] * mesh.vertices_L.col(mesh.triangles(k, t)).cast<double>();
        triangles.push_back(tri);
      }
    }
    for (const robot::CollisionPrimitive& p : link.primitives) {
      std::vector<Eigen::Vector3d> corners;
      AppendPrimitiveCorners(p, corners);
      LinkBound around;
      for (const Eigen::Vector3d& c : corners) around.centre_L += c / 8.0;
      for (const Eigen::Vector3d& c : corners) around.radius = std::max(around.radius, (c - around.centre_L).norm());
      around.centre_L *= scales_[l];
      around.radius *= scales_[l];
      cull_spheres_[l].push_back(around);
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
    for (const LinkBound& sphere : CullSpheres(std::move(triangles), options.cull_cell_m)) {
      cull_spheres_[l].push_back(sphere);
    }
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
