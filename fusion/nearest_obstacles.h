#pragma once
/// @file
/// Obstacle spheres and nearest robot–obstacle pairs (paper, Section IV-C).
/// Each obstacle cell of resolution r becomes a sphere at its centre with
/// r_O = (√3/2)·r, which contains the cell. Queries give the nearest
/// obstacle sphere per robot sphere (case 4), per link (cases 1 and 2), and
/// per link for every sphere of that link (case 3). Every pair carries the
/// obstacle's reachability time T_O for eq. (23).
///
/// All obstacle spheres have one radius, so the nearest sphere is the
/// nearest centre. Centres are bucketed in a dense uniform grid (counting
/// sort, O(n)); a query searches rings of buckets outwards until no unseen
/// bucket can hold a nearer one, so results are exact
/// (tests/fusion/nearest_obstacles_test.cc compares against brute force).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::fusion {

struct ObstacleSphere {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  ///< Centre (the cell centre).
  float t_reach_s = 0.0f;  ///< T_O: the reachability time of its cell [s].
  /// T_A − t: how soon an obstacle can be in its cell [s] (0: it may be
  /// there now; fusion/fuse.h).
  float t_arrive_s = 0.0f;
};

/// A robot sphere and its nearest obstacle sphere.
struct SpherePair {
  int robot_sphere = -1;
  int obstacle = -1;  ///< Index into the obstacle list; -1 when there is none.
  /// Distance between the sphere surfaces [m], |p_R − p_O| − r_R − r_O
  /// (negative when they overlap).
  double distance_m = std::numeric_limits<double>::infinity();
  float t_reach_s = std::numeric_limits<float>::infinity();  ///< The obstacle's T_O.
  float t_arrive_s = 0.0f;  ///< The obstacle's T_A − t.
};

/// A link and the obstacle sphere nearest to any of its spheres.
struct LinkPair {
  int link = -1;
  int robot_sphere = -1;  ///< The link's sphere that is nearest.
  int obstacle = -1;
  double distance_m = std::numeric_limits<double>::infinity();
  float t_reach_s = std::numeric_limits<float>::infinity();
  float t_arrive_s = 0.0f;
};

class NearestObstacles {
 public:
  /// @param radius_m r_O of every obstacle sphere.
  /// @param bucket_m the edge of the search buckets (a few cells); grown
  ///   when the obstacles span more than 2²⁴ buckets.
  /// @param horizon_s arrivals up to this far ahead are among the spheres
  ///   (cells whose obstacle can arrive later have none; +inf: every cell).
  NearestObstacles(std::vector<ObstacleSphere> obstacles, double radius_m, double bucket_m,
                   double horizon_s = std::numeric_limits<double>::infinity());

  const std::vector<ObstacleSphere>& obstacles() const { return obstacles_; }
  double radius_m() const { return radius_m_; }
  /// How far ahead the spheres cover arrivals [s]: a check at a later time
  /// cannot rely on them (safety/shield.h).
  double horizon_s() const { return horizon_s_; }

  /// The nearest obstacle centre to p_W: its index (or -1 if there are
  /// none) and distance between centres.
  std::pair<int, double> Nearest(const Eigen::Vector3d& p_W) const;
  /// The nearest obstacle centre to p_W among those within within_m of it,
  /// |p_W − c|² ≤ within_m² as ForEachArrivedNearSegment tests it (or −1
  /// and +inf if there is none): the same answer as Nearest's when that one
  /// lies within within_m, from the buckets the ball touches only.
  std::pair<int, double> NearestWithin(const Eigen::Vector3d& p_W, double within_m) const;

  /// The time-indexed query of the safety shield (safety/shield.h): the
  /// distance from p_W to the nearest centre of an obstacle sphere whose
  /// obstacle can be there by t_by_s (t_arrive_s ≤ t_by_s), if one lies
  /// within within_m; +inf otherwise. Searches only the buckets the ball
  /// of within_m touches.
  double NearestArrivedBy(const Eigen::Vector3d& p_W, double t_by_s, double within_m) const;
  /// The same for the segment from a_W to b_W: the smallest distance from
  /// a point of it to the centre of an obstacle sphere that can be there by
  /// t_by_s, if one lies within within_m; +inf otherwise (the shield's
  /// swept check, safety/shield.h).
  double NearestToSegmentArrivedBy(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, double t_by_s,
                                   double within_m) const;
  /// Calls visit(sphere, distance) for every obstacle sphere that can be
  /// there by t_by_s and whose centre lies within within_m of the segment
  /// from a_W to b_W (distance: centre to segment). Same buckets as
  /// NearestToSegmentArrivedBy.
  template <typename Visit>
  void ForEachArrivedNearSegment(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, double t_by_s,
                                 double within_m, Visit&& visit) const;

  /// Case 4: per robot sphere (model order), its nearest obstacle sphere.
  std::vector<SpherePair> PerSphere(const robot::Model& model, const robot::Data& data) const;
  /// The same into `out` (replaced; no allocation once it holds as many).
  void PerSphere(const robot::Model& model, const robot::Data& data, std::vector<SpherePair>& out) const;
  /// Cases 1–2: per link that has spheres, the obstacle nearest to any of them.
  std::vector<LinkPair> PerLink(const robot::Model& model, const robot::Data& data) const;
  /// Case 3: every robot sphere paired with its link's nearest obstacle.
  std::vector<SpherePair> PerLinkForAllSpheres(const robot::Model& model,
                                               const robot::Data& data) const;

 private:
  Eigen::Vector3i BucketOf(const Eigen::Vector3d& p) const;
  // The buckets that can hold a centre in the box [lo, hi] (one more on
  // each side: BucketOf's rounding at the faces), clipped to the grid.
  void BucketRange(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Eigen::Vector3i& b0, Eigen::Vector3i& b1) const;

  std::vector<ObstacleSphere> obstacles_;
  double radius_m_;
  double bucket_m_;
  double horizon_s_;
  double inverse_bucket_ = 0.0;  // 1 / bucket_m_
  double extent_m_ = 0.0;        // the largest |coordinate| of the bucket grid's faces [m]
  Eigen::Vector3i lo_ = Eigen::Vector3i::Zero(), hi_ = Eigen::Vector3i::Zero();  // bucket bounds
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  // Bucket b holds obstacles order_[start_[b] .. start_[b + 1]), whose
  // centres are centres_[start_[b] .. start_[b + 1]) (contiguous: the
  // nearest-centre scan reads them in order).
  std::vector<int> start_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> centres_;
};

template <typename Visit>
void NearestObstacles::ForEachArrivedNearSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t_by_s,
                                                 double within_m, Visit&& visit) const {
  if (obstacles_.empty() || !(within_m >= 0)) return;
  const Eigen::Vector3d ab = b - a;
  const double length_sq = ab.squaredNorm();
  const double limit_sq = within_m * within_m;
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(within_m);
  Eigen::Vector3i b0, b1;
  BucketRange(a.cwiseMin(b) - r, a.cwiseMax(b) + r, b0, b1);
  for (int k = b0.z(); k <= b1.z(); ++k) {
    for (int j = b0.y(); j <= b1.y(); ++j) {
      for (int i = b0.x(); i <= b1.x(); ++i) {
        const int bucket = (i - lo_.x()) + dims_.x() * ((j - lo_.y()) + dims_.y() * (k - lo_.z()));
        for (int n = start_[bucket]; n < start_[bucket + 1]; ++n) {
          const ObstacleSphere& o = obstacles_[order_[n]];
          if (o.t_arrive_s > t_by_s) continue;  // NaN: may be there now
          const Eigen::Vector3d ao = o.p_W - a;
          const double u = length_sq > 0 ? std::clamp(ao.dot(ab) / length_sq, 0.0, 1.0) : 0.0;
          const double d_sq = (ao - u * ab).squaredNorm();
          if (d_sq <= limit_sq) visit(o, std::sqrt(d_sq));
        }
      }
    }
  }
}

/// Cases 1–2 from the case-4 pairs (PerSphere): per link that has spheres,
/// its sphere's pair of smallest distance (what PerLink computes).
std::vector<LinkPair> LinkPairsOf(const robot::Model& model, const std::vector<SpherePair>& per_sphere);
/// The same indexed by link, every link of the model (link −1 and no
/// obstacle for one without spheres), into `by_link`: replaced, its storage
/// kept. LinkPairsOf is its links with spheres.
void LinkPairsByLink(const robot::Model& model, const std::vector<SpherePair>& per_sphere,
                     std::vector<LinkPair>& by_link);

/// Per link (indexed by link), the obstacle of its nearest pair among the
/// case-4 pairs; −1 for a link without spheres or without an obstacle.
std::vector<int> LinkObstaclesOf(const robot::Model& model, const std::vector<SpherePair>& per_sphere);

}  // namespace vigil::fusion
