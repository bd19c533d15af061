#include "robot/sphere_fit.h"

#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "robot/errors.h"

namespace vigil::robot {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Bounds the work for a link of huge triangles split to a fine edge.
constexpr int kMaxPieces = 400000;

void AddTriangle(TriangleSoup& soup, int& n, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                 const Eigen::Vector3d& c) {
  if (soup.cols() < 3 * (n + 1)) soup.conservativeResize(3, std::max<Eigen::Index>(48, 2 * soup.cols()));
  soup.col(3 * n) = a;
  soup.col(3 * n + 1) = b;
  soup.col(3 * n + 2) = c;
  ++n;
}

// A triangle of a convex primitive around `centre`, wound to face outward
// (so that the enclosed volume comes out right).
void AddOutward(TriangleSoup& soup, int& n, const Eigen::Vector3d& centre, const Eigen::Vector3d& a,
                const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  if ((b - a).cross(c - a).dot((a + b + c) / 3 - centre) >= 0) {
    AddTriangle(soup, n, a, b, c);
  } else {
    AddTriangle(soup, n, a, c, b);
  }
}

// The 12 triangles of a box of full extents `size`, placed by X.
void AddBox(TriangleSoup& soup, int& n, const Eigen::Isometry3d& X, const Eigen::Vector3d& size) {
  const Eigen::Vector3d h = 0.5 * size;
  const auto corner = [&](int i) {
    return X * Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  };
  // Each face as two triangles of corner indices.
  static const int kFaces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                   {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
  for (const auto& f : kFaces) {
    AddOutward(soup, n, X.translation(), corner(f[0]), corner(f[1]), corner(f[2]));
    AddOutward(soup, n, X.translation(), corner(f[0]), corner(f[2]), corner(f[3]));
  }
}

// A cylinder of `radius` and `length` along the geometry's z: 16 sides,
// as the polygon's circumscribed prism (it contains the cylinder).
void AddCylinder(TriangleSoup& soup, int& n, const Eigen::Isometry3d& X, double radius, double length) {
  constexpr int kSides = 16;
  const double r = radius / std::cos(M_PI / kSides);
  const double z = 0.5 * length;
  for (int i = 0; i < kSides; ++i) {
    const double a0 = 2 * M_PI * i / kSides, a1 = 2 * M_PI * (i + 1) / kSides;
    const Eigen::Vector3d p0(r * std::cos(a0), r * std::sin(a0), 0), p1(r * std::cos(a1), r * std::sin(a1), 0);
    const Eigen::Vector3d up(0, 0, z);
    const Eigen::Vector3d o = X.translation();
    AddOutward(soup, n, o, X * (p0 - up), X * (p1 - up), X * (p1 + up));
    AddOutward(soup, n, o, X * (p0 - up), X * (p1 + up), X * (p0 + up));
    AddOutward(soup, n, o, X * (-up), X * (p0 - up), X * (p1 - up));
    AddOutward(soup, n, o, X * up, X * (p1 + up), X * (p0 + up));
  }
}

// An octahedron around the sphere (its faces touch the sphere from outside
// after scaling by sqrt(3)): coarse, but the fit then grows a ball around
// it, and a primitive sphere is best given as a sphere of the model anyway.
void AddSphere(TriangleSoup& soup, int& n, const Eigen::Isometry3d& X, double radius) {
  const double r = radius * std::sqrt(3.0);
  const Eigen::Vector3d v[6] = {{r, 0, 0}, {-r, 0, 0}, {0, r, 0}, {0, -r, 0}, {0, 0, r}, {0, 0, -r}};
  for (int sx : {0, 1}) {
    for (int sy : {2, 3}) {
      for (int sz : {4, 5}) AddOutward(soup, n, X.translation(), X * v[sx], X * v[sy], X * v[sz]);
    }
  }
}

// Splits every triangle whose longest edge exceeds max_edge at that edge's
// midpoint, until none does (or the piece budget is spent).
TriangleSoup Subdivide(const TriangleSoup& surface, double max_edge) {
  std::vector<Eigen::Matrix3d> stack;
  TriangleSoup out(3, 0);
  int n = 0;
  for (Eigen::Index t = 0; t + 2 < surface.cols(); t += 3) {
    stack.push_back(surface.middleCols<3>(t));
    while (!stack.empty()) {
      const Eigen::Matrix3d tri = stack.back();
      stack.pop_back();
      int longest = 0;
      double length = 0.0;
      for (int e = 0; e < 3; ++e) {
        const double l = (tri.col(e) - tri.col((e + 1) % 3)).norm();
        if (l > length) length = l, longest = e;
      }
      if (length <= max_edge || n + static_cast<int>(stack.size()) >= kMaxPieces) {
        AddTriangle(out, n, tri.col(0), tri.col(1), tri.col(2));
        continue;
      }
      const Eigen::Vector3d a = tri.col(longest), b = tri.col((longest + 1) % 3), c = tri.col((longest + 2) % 3);
      const Eigen::Vector3d m = 0.5 * (a + b);
      Eigen::Matrix3d first, second;
      first << a, m, c;
      second << m, b, c;
      stack.push_back(first);
      stack.push_back(second);
    }
  }
  out.conservativeResize(3, 3 * n);
  return out;
}

// The smallest ball around `points` (the columns listed), to within a few
// percent (Bădoiu–Clarkson), then grown to hold every point exactly.
Sphere EnclosingBall(const TriangleSoup& points, const std::vector<int>& columns, int link) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const int i : columns) c += points.col(i);
  c /= static_cast<double>(columns.size());
  const auto farthest = [&](const Eigen::Vector3d& centre) {
    int best = columns.front();
    double d2 = -1.0;
    for (const int i : columns) {
      const double e = (points.col(i) - centre).squaredNorm();
      if (e > d2) d2 = e, best = i;
    }
    return std::pair<int, double>(best, d2);
  };
  constexpr int kIterations = 400;
  for (int it = 1; it <= kIterations; ++it) {
    c += (points.col(farthest(c).first) - c) / (it + 1.0);
  }
  // Rounding: the radius is grown by a micrometre so that the vertices are
  // inside, not on, the sphere.
  return {link, c, std::sqrt(farthest(c).second) + 1e-6};
}

// k-means++ then Lloyd iterations on the piece centroids: the cluster of
// each piece.
std::vector<int> KMeans(const Eigen::Matrix3Xd& centroids, int k, const SphereFitOptions& options) {
  const int n = static_cast<int>(centroids.cols());
  std::mt19937 rng(options.seed + 7919u * static_cast<std::uint32_t>(k));
  Eigen::Matrix3Xd centres(3, k);
  centres.col(0) = centroids.col(std::uniform_int_distribution<int>(0, n - 1)(rng));
  Eigen::VectorXd d2 = (centroids.colwise() - centres.col(0)).colwise().squaredNorm().transpose();
  for (int j = 1; j < k; ++j) {
    std::discrete_distribution<int> pick(d2.data(), d2.data() + n);
    centres.col(j) = centroids.col(pick(rng));
    d2 = d2.cwiseMin((centroids.colwise() - centres.col(j)).colwise().squaredNorm().transpose());
  }
  std::vector<int> assignment(n, 0);
  for (int it = 0; it < options.kmeans_iterations; ++it) {
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      int best = 0;
      (centres.colwise() - centroids.col(i)).colwise().squaredNorm().minCoeff(&best);
      changed |= best != assignment[i];
      assignment[i] = best;
    }
    Eigen::Matrix3Xd sum = Eigen::Matrix3Xd::Zero(3, k);
    Eigen::VectorXi count = Eigen::VectorXi::Zero(k);
    for (int i = 0; i < n; ++i) sum.col(assignment[i]) += centroids.col(i), ++count[assignment[i]];
    for (int j = 0; j < k; ++j) {
      if (count[j] > 0) centres.col(j) = sum.col(j) / count[j];
    }
    if (!changed && it > 0) break;
  }
  return assignment;
}

// k slabs of equal width across `axis`: for an elongated link, spheres
// strung along it.
std::vector<int> Slabs(const Eigen::Matrix3Xd& centroids, int k, const Eigen::Vector3d& axis) {
  const Eigen::VectorXd t = (axis.transpose() * centroids).transpose();
  const double lo = t.minCoeff(), width = std::max(1e-12, t.maxCoeff() - lo);
  std::vector<int> assignment(t.size());
  for (Eigen::Index i = 0; i < t.size(); ++i) {
    assignment[i] = std::min(k - 1, static_cast<int>(k * (t[i] - lo) / width));
  }
  return assignment;
}

// One enclosing ball per non-empty cluster, without the balls that lie
// inside another. Each cluster's vertices are taken once (a vertex is shared
// by about six pieces): `vertex_of` maps piece columns to unique vertices.
std::vector<Sphere> Balls(const TriangleSoup& pieces, const std::vector<int>& vertex_of,
                          const std::vector<int>& assignment, int k, int link) {
  std::vector<std::vector<int>> members(k);
  std::vector<int> seen(pieces.cols(), -1);  // per unique vertex: the last cluster it joined
  for (size_t i = 0; i < assignment.size(); ++i) {
    for (int v = 0; v < 3; ++v) {
      const int column = vertex_of[3 * i + v];
      if (seen[column] == assignment[i]) continue;
      seen[column] = assignment[i];
      members[assignment[i]].push_back(column);
    }
  }
  for (auto& m : members) {
    std::sort(m.begin(), m.end());
    m.erase(std::unique(m.begin(), m.end()), m.end());
  }
  std::vector<Sphere> spheres;
  for (const auto& m : members) {
    if (!m.empty()) spheres.push_back(EnclosingBall(pieces, m, link));
  }
  std::vector<Sphere> kept;
  for (size_t a = 0; a < spheres.size(); ++a) {
    bool inside = false;
    for (size_t b = 0; b < spheres.size() && !inside; ++b) {
      if (a == b) continue;
      const double gap = (spheres[a].p_LC - spheres[b].p_LC).norm() + spheres[a].radius - spheres[b].radius;
      inside = gap < 0 || (gap == 0 && b < a);
    }
    if (!inside) kept.push_back(spheres[a]);
  }
  return kept;
}

// Covering refinement: each piece moves to the ball its farthest vertex
// sticks out of least (or lies deepest in), then the balls are refitted.
std::vector<int> Reassign(const TriangleSoup& pieces, const std::vector<Sphere>& balls) {
  const int n = static_cast<int>(pieces.cols() / 3);
  std::vector<int> assignment(n, 0);
  for (int i = 0; i < n; ++i) {
    double best = kInf;
    for (size_t j = 0; j < balls.size(); ++j) {
      double worst = -kInf;
      for (int v = 0; v < 3; ++v) {
        worst = std::max(worst, (pieces.col(3 * i + v) - balls[j].p_LC).norm() - balls[j].radius);
      }
      if (worst < best) best = worst, assignment[i] = static_cast<int>(j);
    }
  }
  return assignment;
}

// The best of several clusterings into k: k-means, and slabs along each
// principal axis of the surface; each refined by Reassign while that
// shrinks the union.
std::vector<Sphere> FitK(const TriangleSoup& pieces, const std::vector<int>& vertex_of,
                         const Eigen::Matrix3Xd& centroids, int k, int link, const SphereFitOptions& options,
                         double* volume) {
  const Eigen::Vector3d mean = centroids.rowwise().mean();
  const Eigen::Matrix3Xd centred = centroids.colwise() - mean;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(centred * centred.transpose());
  std::vector<std::vector<int>> starts = {KMeans(centroids, k, options)};
  if (k > 1) {
    for (int a = 0; a < 3; ++a) starts.push_back(Slabs(centroids, k, pca.eigenvectors().col(a)));
  }
  std::vector<Sphere> best;
  double best_volume = kInf;
  for (const std::vector<int>& start : starts) {
    std::vector<Sphere> balls = Balls(pieces, vertex_of, start, k, link);
    double v = UnionVolume(balls, 40000, options.seed);
    for (int round = 0; round < 4; ++round) {
      std::vector<Sphere> next =
          Balls(pieces, vertex_of, Reassign(pieces, balls), static_cast<int>(balls.size()), link);
      const double w = UnionVolume(next, 40000, options.seed);
      if (!(w < v)) break;
      balls = std::move(next);
      v = w;
    }
    if (v < best_volume) best = std::move(balls), best_volume = v;
  }
  *volume = best_volume;
  return best;
}

}  // namespace

TriangleSoup LinkSurface(const Link& link) {
  TriangleSoup soup(3, 0);
  int n = 0;
  for (const CollisionMesh& mesh : link.meshes) {
    for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
      AddTriangle(soup, n, mesh.vertices_L.col(mesh.triangles(0, t)).cast<double>(),
                  mesh.vertices_L.col(mesh.triangles(1, t)).cast<double>(),
                  mesh.vertices_L.col(mesh.triangles(2, t)).cast<double>());
    }
  }
  for (const CollisionPrimitive& p : link.primitives) {
    switch (p.kind) {
      case CollisionPrimitive::Kind::kBox:
        AddBox(soup, n, p.X_LG, p.size);
        break;
      case CollisionPrimitive::Kind::kCylinder:
        AddCylinder(soup, n, p.X_LG, p.size.x(), p.size.y());
        break;
      case CollisionPrimitive::Kind::kSphere:
        AddSphere(soup, n, p.X_LG, p.size.x());
        break;
    }
  }
  soup.conservativeResize(3, 3 * n);
  return soup;
}

std::vector<Sphere> FitSpheres(const TriangleSoup& surface, int link, const SphereFitOptions& options) {
  VIGIL_DEMAND(options.max_spheres >= 1 && options.max_edge_m > 0, "sphere fit options must be positive");
  if (surface.cols() < 3) return {};
  const TriangleSoup pieces = Subdivide(surface, options.max_edge_m);
  const int n = static_cast<int>(pieces.cols() / 3);
  Eigen::Matrix3Xd centroids(3, n);
  for (int i = 0; i < n; ++i) centroids.col(i) = pieces.middleCols<3>(3 * i).rowwise().mean();
  // The first column holding each distinct vertex.
  std::vector<int> vertex_of(pieces.cols());
  {
    std::map<std::array<double, 3>, int> first;
    for (Eigen::Index c = 0; c < pieces.cols(); ++c) {
      vertex_of[c] = first.try_emplace({pieces(0, c), pieces(1, c), pieces(2, c)}, static_cast<int>(c))
                         .first->second;
    }
  }

  std::vector<std::vector<Sphere>> fits;
  std::vector<double> volumes;
  for (int k = 1; k <= std::min(options.max_spheres, n); ++k) {
    double volume = 0.0;
    fits.push_back(FitK(pieces, vertex_of, centroids, k, link, options, &volume));
    volumes.push_back(volume);
  }
  const double best = *std::min_element(volumes.begin(), volumes.end());
  for (size_t i = 0; i < fits.size(); ++i) {
    if (volumes[i] <= (1.0 + options.volume_slack) * best) return fits[i];
  }
  return fits.back();
}

double UnionVolume(const std::vector<Sphere>& spheres, int samples, std::uint32_t seed) {
  if (spheres.empty()) return 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = -lo;
  for (const Sphere& s : spheres) {
    lo = lo.cwiseMin(s.p_LC - Eigen::Vector3d::Constant(s.radius));
    hi = hi.cwiseMax(s.p_LC + Eigen::Vector3d::Constant(s.radius));
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int hits = 0;
  for (int i = 0; i < samples; ++i) {
    const Eigen::Vector3d p = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    for (const Sphere& s : spheres) {
      if ((p - s.p_LC).squaredNorm() <= s.radius * s.radius) {
        ++hits;
        break;
      }
    }
  }
  return (hi - lo).prod() * hits / samples;
}

SphereCoverage MeasureCoverage(const TriangleSoup& surface, const std::vector<Sphere>& spheres,
                               double tolerance_m, int samples, std::uint32_t seed) {
  SphereCoverage out;
  out.union_volume_m3 = UnionVolume(spheres);
  const int triangles = static_cast<int>(surface.cols() / 3);
  if (triangles == 0 || samples <= 0) return out;
  std::vector<double> area(triangles);
  for (int t = 0; t < triangles; ++t) {
    const Eigen::Vector3d a = surface.col(3 * t), b = surface.col(3 * t + 1), c = surface.col(3 * t + 2);
    area[t] = 0.5 * (b - a).cross(c - a).norm();
    out.enclosed_volume_m3 += a.dot(b.cross(c)) / 6.0;
  }
  out.enclosed_volume_m3 = std::abs(out.enclosed_volume_m3);
  std::mt19937 rng(seed);
  std::discrete_distribution<int> pick(area.begin(), area.end());
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int inside = 0, within = 0;
  for (int i = 0; i < samples; ++i) {
    const int t = pick(rng);
    double r1 = u(rng), r2 = u(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    const Eigen::Vector3d a = surface.col(3 * t);
    const Eigen::Vector3d p = a + r1 * (surface.col(3 * t + 1) - a) + r2 * (surface.col(3 * t + 2) - a);
    double outside = kInf;
    for (const Sphere& s : spheres) outside = std::min(outside, (p - s.p_LC).norm() - s.radius);
    inside += outside <= 0;
    within += outside <= tolerance_m;
    out.worst_outside_m = std::max(out.worst_outside_m, std::max(0.0, outside));
  }
  out.samples = samples;
  out.inside = static_cast<double>(inside) / samples;
  out.within_tolerance = static_cast<double>(within) / samples;
  return out;
}

}  // namespace vigil::robot
