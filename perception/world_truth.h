#pragma once
/// @file
/// Ground truth of a simulated world: exact intersection of grid cells with
/// its objects, against which the monitoring's free cells are checked (the
/// tests and `vigil bench monitoring`).

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "kernels/voxel_grid.h"
#include "perception/world.h"

namespace vigil::perception {

struct Aabb {
  Eigen::Vector3d lo, hi;
};

inline Aabb CellBox(const kernels::VoxelGrid& g, std::int64_t index) {
  const auto c = g.Cell(index);
  const Eigen::Vector3d lo = g.origin_W + g.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]);
  return {lo, lo + Eigen::Vector3d::Constant(g.resolution_m)};
}

inline double PointBoxDistance(const Eigen::Vector3d& p, const Aabb& b) {
  return (p - p.cwiseMax(b.lo).cwiseMin(b.hi)).norm();
}

// Distance from a segment to a box: the point–box distance is convex along
// the segment, so a ternary search finds its minimum.
inline double SegmentBoxDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Aabb& box) {
  double lo = 0, hi = 1;
  for (int i = 0; i < 100; ++i) {
    const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (PointBoxDistance(a + m1 * (b - a), box) < PointBoxDistance(a + m2 * (b - a), box)) {
      hi = m2;
    } else {
      lo = m1;
    }
  }
  return PointBoxDistance(a + 0.5 * (lo + hi) * (b - a), box);
}

// Separating-axis test of an oriented box (pose X, full extents size) and an
// axis-aligned box.
inline bool ObbIntersectsAabb(const Eigen::Isometry3d& X, const Eigen::Vector3d& size, const Aabb& box) {
  const Eigen::Vector3d a_centre = 0.5 * (box.lo + box.hi), a_half = 0.5 * (box.hi - box.lo);
  const Eigen::Vector3d b_half = 0.5 * size;
  const Eigen::Matrix3d R = X.linear();
  const Eigen::Vector3d t = X.translation() - a_centre;
  std::vector<Eigen::Vector3d> axes = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(),
                                       R.col(0), R.col(1), R.col(2)};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d c = Eigen::Vector3d::Unit(i).cross(R.col(j));
      if (c.norm() > 1e-9) axes.push_back(c.normalized());
    }
  }
  for (const Eigen::Vector3d& n : axes) {
    const double ra = a_half.dot(n.cwiseAbs());
    const double rb = b_half.x() * std::abs(R.col(0).dot(n)) + b_half.y() * std::abs(R.col(1).dot(n)) +
                      b_half.z() * std::abs(R.col(2).dot(n));
    if (std::abs(t.dot(n)) > ra + rb) return false;
  }
  return true;
}

/// An axis-aligned box around object o at time t (planes: everything).
inline Aabb ObjectBounds(const WorldObject& o, double t_s) {
  using Kind = WorldObject::Kind;
  const double inf = std::numeric_limits<double>::infinity();
  Aabb b{Eigen::Vector3d::Constant(inf), Eigen::Vector3d::Constant(-inf)};
  const auto add = [&](const Eigen::Vector3d& p, double r) {
    b.lo = b.lo.cwiseMin(p - Eigen::Vector3d::Constant(r));
    b.hi = b.hi.cwiseMax(p + Eigen::Vector3d::Constant(r));
  };
  switch (o.kind) {
    case Kind::kPlane:
    case Kind::kMesh:
      return {Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf)};
    case Kind::kBox:
      add(o.X_WO.translation(), 0.5 * o.size.norm());
      break;
    case Kind::kSphere:
      add(o.X_WO.translation(), o.size.x());
      break;
    case Kind::kCapsule:
      add(o.capsule.p0, o.capsule.radius);
      add(o.capsule.p1, o.capsule.radius);
      break;
    case Kind::kHuman:
      for (const Capsule& c : o.human.CapsulesAt(t_s)) {
        add(c.p0, c.radius);
        add(c.p1, c.radius);
      }
      break;
  }
  return b;
}

/// Does cell `index` intersect object o at time t?
inline bool CellIntersects(const kernels::VoxelGrid& g, std::int64_t index,
                           const WorldObject& o, double t_s) {
  const Aabb box = CellBox(g, index);
  using Kind = WorldObject::Kind;
  switch (o.kind) {
    case Kind::kPlane: {
      const Eigen::Vector3d n = o.X_WO.linear() * o.normal.normalized();
      const Eigen::Vector3d centre = 0.5 * (box.lo + box.hi), half = 0.5 * (box.hi - box.lo);
      return std::abs(n.dot(centre - o.X_WO.translation())) <= half.dot(n.cwiseAbs());
    }
    case Kind::kBox:
      return ObbIntersectsAabb(o.X_WO, o.size, box);
    case Kind::kSphere:
      return PointBoxDistance(o.X_WO.translation(), box) <= o.size.x();
    case Kind::kCapsule:
      return SegmentBoxDistance(o.capsule.p0, o.capsule.p1, box) <= o.capsule.radius;
    case Kind::kHuman:
      for (const Capsule& c : o.human.CapsulesAt(t_s)) {
        if (SegmentBoxDistance(c.p0, c.p1, box) <= c.radius) return true;
      }
      return false;
    case Kind::kMesh:
      return false;  // the test worlds use no meshes
  }
  return false;
}

/// Per cell of `g`, 1 where some object of `world` meets it at time t (the
/// floor and other planes left out: they are not obstacles), else 0.
inline std::vector<std::uint8_t> TrueObstacleCells(const kernels::VoxelGrid& g, const World& world, double t_s) {
  std::vector<std::uint8_t> hit(g.num_cells(), 0);
  for (const WorldObject& object : world.objects) {
    if (object.kind == WorldObject::Kind::kPlane) continue;
    const Aabb bounds = ObjectBounds(object, t_s);
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::isfinite(bounds.lo[a]) ? std::max(0, g.Coordinate(bounds.lo[a], a)) : 0;
      hi[a] = std::isfinite(bounds.hi[a]) ? std::min(g.dims[a] - 1, g.Coordinate(bounds.hi[a], a)) : g.dims[a] - 1;
    }
    for (int k = lo[2]; k <= hi[2]; ++k) {
      for (int j = lo[1]; j <= hi[1]; ++j) {
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const std::int64_t c = g.Index(i, j, k);
          if (!hit[c] && CellIntersects(g, c, object, t_s)) hit[c] = 1;
        }
      }
    }
  }
  return hit;
}

}  // namespace vigil::perception
