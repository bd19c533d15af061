#pragma once
/// @file
/// Sphere models fitted to a link's collision geometry, for `vigil robot
/// init`, and their coverage, for `vigil robot check` (paper, Section IV-A:
/// the robot is a set of spheres per link).
///
/// The fit covers the whole surface, not samples of it. Triangles are split
/// until no edge is longer than `max_edge_m`; the pieces are clustered
/// (k-means on their centroids) and each cluster gets the smallest ball
/// around all of its pieces' vertices (Bădoiu–Clarkson iterations, then the
/// radius to the farthest vertex). A ball holds a triangle whose three
/// vertices it holds (a ball is convex), so every point of every triangle is
/// inside a sphere, up to rounding. The number of spheres is the smallest k
/// ≤ `max_spheres` whose union volume is within `volume_slack` of the best k.
///
/// Coverage is then measured independently, on random points of the surface
/// (area-weighted, another seed): the fraction inside a sphere, the fraction
/// within `tolerance_m` of one, and the worst distance outside.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "robot/model.h"

namespace vigil::robot {

/// A link's surface as triangles in its frame L: 3 columns per triangle.
using TriangleSoup = Eigen::Matrix3Xd;

/// Every collision mesh and primitive of `link`, as triangles in L
/// (boxes 12 triangles, cylinders 64, primitive spheres an icosphere).
TriangleSoup LinkSurface(const Link& link);

struct SphereFitOptions {
  int max_spheres = 8;          ///< Per link.
  double max_edge_m = 0.02;     ///< Triangles are split to edges this short.
  double volume_slack = 0.10;   ///< k: within 10% of the smallest union volume.
  int kmeans_iterations = 30;
  std::uint32_t seed = 1;
};

/// A fitted or measured sphere set of one link.
struct SphereCoverage {
  int samples = 0;              ///< Surface points measured.
  double inside = 0.0;          ///< Fraction inside a sphere.
  double within_tolerance = 0.0;///< Fraction within tolerance_m of a sphere.
  double worst_outside_m = 0.0; ///< Largest distance outside every sphere.
  double union_volume_m3 = 0.0; ///< Volume of the union of the spheres.
  /// The volume the surface encloses (divergence theorem; meaningful for a
  /// closed mesh, and then union − enclosed is the excess volume).
  double enclosed_volume_m3 = 0.0;
};

/// Fits at most options.max_spheres spheres (centres in L) to the surface.
/// Empty surface: no spheres.
std::vector<Sphere> FitSpheres(const TriangleSoup& surface, int link,
                               const SphereFitOptions& options = {});

/// Measures `spheres` (all of them; those of other links count too) on
/// `samples` random points of `surface`, area-weighted.
SphereCoverage MeasureCoverage(const TriangleSoup& surface, const std::vector<Sphere>& spheres,
                               double tolerance_m = 0.005, int samples = 20000,
                               std::uint32_t seed = 12345);

/// Volume of a union of spheres, by Monte Carlo with `samples` points in
/// their bounding box (relative standard error about 1/sqrt(samples · fill)).
double UnionVolume(const std::vector<Sphere>& spheres, int samples = 200000, std::uint32_t seed = 7);

}  // namespace vigil::robot
