#include "fusion/nearest_obstacles.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vigil::fusion {

namespace {

constexpr int kKeyBits = 21;
constexpr std::int64_t kKeyOffset = std::int64_t{1} << (kKeyBits - 1);

int BucketOf(double x, double bucket) { return static_cast<int>(std::floor(x / bucket)); }

}  // namespace

NearestObstacles::Key NearestObstacles::KeyOf(int i, int j, int k) const {
  return ((i + kKeyOffset) << (2 * kKeyBits)) | ((j + kKeyOffset) << kKeyBits) | (k + kKeyOffset);
}

NearestObstacles::NearestObstacles(std::vector<ObstacleSphere> obstacles, double radius_m,
                                   double bucket_m)
    : obstacles_(std::move(obstacles)), radius_m_(radius_m), bucket_m_(bucket_m) {
  for (int o = 0; o < static_cast<int>(obstacles_.size()); ++o) {
    const Eigen::Vector3d& p = obstacles_[o].p_W;
    const Eigen::Vector3i b(BucketOf(p.x(), bucket_m_), BucketOf(p.y(), bucket_m_), BucketOf(p.z(), bucket_m_));
    if (o == 0) {
      lo_ = hi_ = b;
    } else {
      lo_ = lo_.cwiseMin(b);
      hi_ = hi_.cwiseMax(b);
    }
    buckets_[KeyOf(b.x(), b.y(), b.z())].push_back(o);
  }
}

std::pair<int, double> NearestObstacles::Nearest(const Eigen::Vector3d& p) const {
  if (obstacles_.empty()) return {-1, std::numeric_limits<double>::infinity()};
  const Eigen::Vector3i q(BucketOf(p.x(), bucket_m_), BucketOf(p.y(), bucket_m_), BucketOf(p.z(), bucket_m_));
  // Rings beyond this one hold no bucket.
  const int last_ring = std::max({std::abs(q.x() - lo_.x()), std::abs(q.x() - hi_.x()),
                                  std::abs(q.y() - lo_.y()), std::abs(q.y() - hi_.y()),
                                  std::abs(q.z() - lo_.z()), std::abs(q.z() - hi_.z())});
  int best = -1;
  double best_sq = std::numeric_limits<double>::infinity();
  const auto visit = [&](int i, int j, int k) {
    if (i < lo_.x() || i > hi_.x() || j < lo_.y() || j > hi_.y() || k < lo_.z() || k > hi_.z()) return;
    const auto it = buckets_.find(KeyOf(i, j, k));
    if (it == buckets_.end()) return;
    for (const int o : it->second) {
      const double d = (obstacles_[o].p_W - p).squaredNorm();
      if (d < best_sq || (d == best_sq && o < best)) {
        best_sq = d;
        best = o;
      }
    }
  };
  for (int r = 0; r <= last_ring; ++r) {
    for (int dz = -r; dz <= r; ++dz) {
      for (int dy = -r; dy <= r; ++dy) {
        if (std::abs(dz) == r || std::abs(dy) == r) {
          for (int dx = -r; dx <= r; ++dx) visit(q.x() + dx, q.y() + dy, q.z() + dz);
        } else {
          visit(q.x() - r, q.y() + dy, q.z() + dz);
          if (r > 0) visit(q.x() + r, q.y() + dy, q.z() + dz);
        }
      }
    }
    // Every bucket outside the rings searched so far lies at least this far
    // from p: the distance from p to the faces of the searched cube.
    double margin = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      margin = std::min({margin, p[a] - (q[a] - r) * bucket_m_, (q[a] + r + 1) * bucket_m_ - p[a]});
    }
    if (best >= 0 && best_sq <= margin * margin) break;
  }
  return {best, std::sqrt(best_sq)};
}

std::vector<SpherePair> NearestObstacles::PerSphere(const robot::Model& model,
                                                    const robot::Data& data) const {
  std::vector<SpherePair> out(model.num_spheres());
  for (int s = 0; s < model.num_spheres(); ++s) {
    const auto [o, d] = Nearest(data.p_WS.col(s));
    out[s].robot_sphere = s;
    if (o < 0) continue;
    out[s].obstacle = o;
    out[s].distance_m = d - model.spheres[s].radius - radius_m_;
    out[s].t_reach_s = obstacles_[o].t_reach_s;
  }
  return out;
}

std::vector<LinkPair> NearestObstacles::PerLink(const robot::Model& model,
                                                const robot::Data& data) const {
  std::vector<LinkPair> by_link(model.num_links());
  for (const SpherePair& p : PerSphere(model, data)) {
    LinkPair& best = by_link[model.spheres[p.robot_sphere].link];
    best.link = model.spheres[p.robot_sphere].link;
    if (p.obstacle >= 0 && p.distance_m < best.distance_m) {
      best.robot_sphere = p.robot_sphere;
      best.obstacle = p.obstacle;
      best.distance_m = p.distance_m;
      best.t_reach_s = p.t_reach_s;
    }
  }
  std::vector<LinkPair> out;
  for (const LinkPair& p : by_link) {
    if (p.link >= 0) out.push_back(p);
  }
  return out;
}

std::vector<SpherePair> NearestObstacles::PerLinkForAllSpheres(const robot::Model& model,
                                                               const robot::Data& data) const {
  std::vector<int> link_obstacle(model.num_links(), -1);
  for (const LinkPair& p : PerLink(model, data)) link_obstacle[p.link] = p.obstacle;
  std::vector<SpherePair> out(model.num_spheres());
  for (int s = 0; s < model.num_spheres(); ++s) {
    out[s].robot_sphere = s;
    const int o = link_obstacle[model.spheres[s].link];
    if (o < 0) continue;
    out[s].obstacle = o;
    out[s].distance_m = (obstacles_[o].p_W - data.p_WS.col(s)).norm() - model.spheres[s].radius - radius_m_;
    out[s].t_reach_s = obstacles_[o].t_reach_s;
  }
  return out;
}

}  // namespace vigil::fusion
