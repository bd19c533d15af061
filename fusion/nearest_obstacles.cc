#include "fusion/nearest_obstacles.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/voxel_grid.h"

namespace vigil::fusion {

inline Eigen::Vector3i NearestObstacles::BucketOf(const Eigen::Vector3d& p) const {
  // A product, not a division (one per axis and obstacle). Rounding may put
  // a point within an ulp of a bucket face into its neighbour; the search's
  // stopping margin allows for that (Nearest).
  return {kernels::FloorToInt(p.x() * inverse_bucket_), kernels::FloorToInt(p.y() * inverse_bucket_),
          kernels::FloorToInt(p.z() * inverse_bucket_)};
}

void NearestObstacles::BucketRange(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Eigen::Vector3i& b0,
                                   Eigen::Vector3i& b1) const {
  b0 = (BucketOf(lo) - Eigen::Vector3i::Ones()).cwiseMax(lo_);
  b1 = (BucketOf(hi) + Eigen::Vector3i::Ones()).cwiseMin(hi_);
}

NearestObstacles::NearestObstacles(std::vector<ObstacleSphere> obstacles, double radius_m,
                                   double bucket_m, double horizon_s)
    : obstacles_(std::move(obstacles)), radius_m_(radius_m), bucket_m_(bucket_m), horizon_s_(horizon_s) {
  if (obstacles_.empty()) return;
  Eigen::Vector3d lo = obstacles_[0].p_W, hi = lo;
  for (const ObstacleSphere& o : obstacles_) {
    lo = lo.cwiseMin(o.p_W);
    hi = hi.cwiseMax(o.p_W);
  }
  // Keep the dense bucket grid small for widely spread obstacles.
  constexpr double kMaxBuckets = 1 << 24;
  while (((hi - lo) / bucket_m_ + Eigen::Vector3d::Ones()).prod() > kMaxBuckets) bucket_m_ *= 2;
  inverse_bucket_ = 1.0 / bucket_m_;
  lo_ = BucketOf(lo);
  hi_ = BucketOf(hi);
  dims_ = hi_ - lo_ + Eigen::Vector3i::Ones();
  for (int a = 0; a < 3; ++a) {
    extent_m_ = std::max({extent_m_, std::abs(lo_[a] * bucket_m_), std::abs((hi_[a] + 1) * bucket_m_)});
  }
  const auto flat = [&](const Eigen::Vector3i& b) {
    const Eigen::Vector3i d = b - lo_;
    return d.x() + dims_.x() * (d.y() + dims_.y() * d.z());
  };
  // Counting sort of the obstacles by bucket.
  std::vector<int> bucket(obstacles_.size());
  start_.assign(static_cast<size_t>(dims_.prod()) + 1, 0);
  for (size_t o = 0; o < obstacles_.size(); ++o) {
    bucket[o] = flat(BucketOf(obstacles_[o].p_W));
    ++start_[bucket[o] + 1];
  }
  for (size_t b = 1; b < start_.size(); ++b) start_[b] += start_[b - 1];
  order_.resize(obstacles_.size());
  std::vector<int> fill(start_.begin(), start_.end() - 1);
  for (size_t o = 0; o < obstacles_.size(); ++o) order_[fill[bucket[o]]++] = static_cast<int>(o);
  centres_.resize(obstacles_.size());
  for (size_t n = 0; n < order_.size(); ++n) centres_[n] = obstacles_[order_[n]].p_W;
}

std::pair<int, double> NearestObstacles::Nearest(const Eigen::Vector3d& p) const {
  return NearestWithin(p, std::numeric_limits<double>::infinity());
}

std::pair<int, double> NearestObstacles::NearestWithin(const Eigen::Vector3d& p, double within_m) const {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  if (obstacles_.empty() || !(within_m >= 0)) return {-1, kInfinity};
  const Eigen::Vector3i q = BucketOf(p);
  // Rings beyond this one hold no bucket.
  const int last_ring = std::max({std::abs(q.x() - lo_.x()), std::abs(q.x() - hi_.x()),
                                  std::abs(q.y() - lo_.y()), std::abs(q.y() - hi_.y()),
                                  std::abs(q.z() - lo_.z()), std::abs(q.z() - hi_.z())});
  // best_sq starts at the limit: a bucket or centre beyond it is pruned as
  // one beyond a centre found.
  int best = -1;
  double best_sq = within_m * within_m;
  // A bucket whose box lies farther from p than the best so far holds no
  // nearer obstacle, nor an equally near one, less the rounding of
  // BucketOf's product and of the gaps below: both grow with the
  // coordinates (a georeferenced world frame reaches 10⁶–10⁷ m).
  const double slack =
      1e-9 * bucket_m_ + 16 * std::numeric_limits<double>::epsilon() * std::max(p.cwiseAbs().maxCoeff(), extent_m_);
  const auto gap = [&](int i, double x) {  // from x to bucket i's interval, less the slack
    return std::max(0.0, std::max(i * bucket_m_ - x, x - (i + 1) * bucket_m_) - slack);
  };
  const auto visit = [&](int i, int j, int k) {
    if (i < lo_.x() || i > hi_.x() || j < lo_.y() || j > hi_.y() || k < lo_.z() || k > hi_.z()) return;
    if (best_sq < kInfinity) {  // else nothing to prune against: no gaps needed
      const double gx = gap(i, p.x()), gy = gap(j, p.y()), gz = gap(k, p.z());
      if (gx * gx + gy * gy + gz * gz > best_sq) return;
    }
    const int b = (i - lo_.x()) + dims_.x() * ((j - lo_.y()) + dims_.y() * (k - lo_.z()));
    for (int n = start_[b]; n < start_[b + 1]; ++n) {
      const double d = (centres_[n] - p).squaredNorm();
      // At the limit itself a centre counts (d ≤ within²), but no centre
      // at an infinite distance (squares that overflow) does.
      if (d < best_sq || (d == best_sq && (best < 0 ? d < kInfinity : order_[n] < best))) {
        best_sq = d;
        best = order_[n];
      }
    }
  };
  // Rings closer than the grid's box are empty: start at the box.
  int first_ring = 0;
  for (int a = 0; a < 3; ++a) first_ring = std::max({first_ring, lo_[a] - q[a], q[a] - hi_[a]});
  for (int r = first_ring; r <= last_ring; ++r) {
    // The ring's buckets (Chebyshev distance r from q) inside the grid.
    const int z0 = std::max(q.z() - r, lo_.z()), z1 = std::min(q.z() + r, hi_.z());
    const int y0 = std::max(q.y() - r, lo_.y()), y1 = std::min(q.y() + r, hi_.y());
    const int x0 = std::max(q.x() - r, lo_.x()), x1 = std::min(q.x() + r, hi_.x());
    // A plane or row of buckets whose z (or y and z) gap alone exceeds the
    // best so far holds nothing visit() would not skip: skipped whole.
    for (int k = z0; k <= z1; ++k) {
      const double gz = gap(k, p.z());
      if (gz * gz > best_sq) continue;
      for (int j = y0; j <= y1; ++j) {
        const double gy = gap(j, p.y());
        if (gy * gy + gz * gz > best_sq) continue;
        if (std::abs(k - q.z()) == r || std::abs(j - q.y()) == r) {
          for (int i = x0; i <= x1; ++i) visit(i, j, k);
        } else {
          visit(q.x() - r, j, k);
          if (r > 0) visit(q.x() + r, j, k);
        }
      }
    }
    // Every bucket outside the rings searched so far lies at least this far
    // from p: the distance from p to those faces of the searched cube that
    // the grid reaches beyond (none: every bucket has been searched).
    double margin = kInfinity;
    for (int a = 0; a < 3; ++a) {
      if (lo_[a] < q[a] - r) margin = std::min(margin, p[a] - (q[a] - r) * bucket_m_);
      if (hi_[a] > q[a] + r) margin = std::min(margin, (q[a] + r + 1) * bucket_m_ - p[a]);
    }
    margin -= slack;  // the same rounding at the cube's faces
    if (margin > 0 && best_sq <= margin * margin) break;
  }
  if (best < 0) return {-1, kInfinity};
  return {best, std::sqrt(best_sq)};
}

double NearestObstacles::NearestArrivedBy(const Eigen::Vector3d& p, double t_by_s, double within_m) const {
  double best = std::numeric_limits<double>::infinity();
  if (obstacles_.empty() || !(within_m >= 0)) return best;
  // Most queries end here: nothing within reach, or the nearest of all can
  // be there by then (so it is the nearest of those that can).
  const auto [nearest, d_nearest] = NearestWithin(p, within_m);
  if (nearest < 0) return best;
  if (!(obstacles_[nearest].t_arrive_s > t_by_s)) return d_nearest;
  // Else every bucket the ball touches (a segment of length zero).
  ForEachArrivedNearSegment(p, p, t_by_s, within_m, [&](const ObstacleSphere&, double d) { best = std::min(best, d); });
  return best;
}

double NearestObstacles::NearestToSegmentArrivedBy(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t_by_s,
                                                   double within_m) const {
  double best = std::numeric_limits<double>::infinity();
  ForEachArrivedNearSegment(a, b, t_by_s, within_m, [&](const ObstacleSphere&, double d) { best = std::min(best, d); });
  return best;
}

std::vector<SpherePair> NearestObstacles::PerSphere(const robot::Model& model,
                                                    const robot::Data& data) const {
  std::vector<SpherePair> out;
  PerSphere(model, data, out);
  return out;
}

void NearestObstacles::PerSphere(const robot::Model& model, const robot::Data& data,
                                 std::vector<SpherePair>& out) const {
  out.assign(model.num_spheres(), SpherePair());
  for (int s = 0; s < model.num_spheres(); ++s) {
    const auto [o, d] = Nearest(data.p_WS.col(s));
    out[s].robot_sphere = s;
    if (o < 0) continue;
    out[s].obstacle = o;
    out[s].distance_m = d - model.spheres[s].radius - radius_m_;
    out[s].t_reach_s = obstacles_[o].t_reach_s;
    out[s].t_arrive_s = obstacles_[o].t_arrive_s;
  }
}

std::vector<LinkPair> NearestObstacles::PerLink(const robot::Model& model,
                                                const robot::Data& data) const {
  return LinkPairsOf(model, PerSphere(model, data));
}

std::vector<LinkPair> LinkPairsOf(const robot::Model& model, const std::vector<SpherePair>& per_sphere) {
  std::vector<LinkPair> by_link;
  LinkPairsByLink(model, per_sphere, by_link);
  std::vector<LinkPair> out;
  for (const LinkPair& p : by_link) {
    if (p.link >= 0) out.push_back(p);
  }
  return out;
}

void LinkPairsByLink(const robot::Model& model, const std::vector<SpherePair>& per_sphere,
                     std::vector<LinkPair>& by_link) {
  by_link.assign(model.num_links(), LinkPair{});
  for (const SpherePair& p : per_sphere) {
    LinkPair& best = by_link[model.spheres[p.robot_sphere].link];
    best.link = model.spheres[p.robot_sphere].link;
    if (p.obstacle >= 0 && p.distance_m < best.distance_m) {
      best.robot_sphere = p.robot_sphere;
      best.obstacle = p.obstacle;
      best.distance_m = p.distance_m;
      best.t_reach_s = p.t_reach_s;
      best.t_arrive_s = p.t_arrive_s;
    }
  }
}

std::vector<int> LinkObstaclesOf(const robot::Model& model, const std::vector<SpherePair>& per_sphere) {
  std::vector<LinkPair> by_link;
  LinkPairsByLink(model, per_sphere, by_link);
  std::vector<int> link_obstacle(by_link.size());
  for (size_t l = 0; l < by_link.size(); ++l) link_obstacle[l] = by_link[l].obstacle;
  return link_obstacle;
}

std::vector<SpherePair> NearestObstacles::PerLinkForAllSpheres(const robot::Model& model,
                                                               const robot::Data& data) const {
  const std::vector<int> link_obstacle = LinkObstaclesOf(model, PerSphere(model, data));
  std::vector<SpherePair> out(model.num_spheres());
  for (int s = 0; s < model.num_spheres(); ++s) {
    out[s].robot_sphere = s;
    const int o = link_obstacle[model.spheres[s].link];
    if (o < 0) continue;
    out[s].obstacle = o;
    out[s].distance_m = (obstacles_[o].p_W - data.p_WS.col(s)).norm() - model.spheres[s].radius - radius_m_;
    out[s].t_reach_s = obstacles_[o].t_reach_s;
    out[s].t_arrive_s = obstacles_[o].t_arrive_s;
  }
  return out;
}

}  // namespace vigil::fusion
