#include "raycast/scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

namespace vigil::raycast {
namespace {

constexpr float kTolerance = 1e-4f;  // the bound on analytic depth

TEST(SceneTest, PlaneAtKnownDistance) {
  const Device device;
  Scene scene(device);
  scene.AddPlane(Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(0, 0, -1));
  scene.Commit();
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> angle(-0.6f, 0.6f);
  for (int i = 0; i < 100; ++i) {
    // Unit rays leaving the origin at up to ~35° from the plane's normal.
    const Eigen::Vector3f dir = Eigen::Vector3f(std::tan(angle(rng)), std::tan(angle(rng)), 1).normalized();
    const Hit hit = scene.Intersect(Eigen::Vector3f::Zero(), dir);
    ASSERT_TRUE(hit.hit());
    EXPECT_NEAR(hit.t, 2.0f / dir.z(), kTolerance);
  }
  // Beyond t_far: no hit.
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitZ(), 0.0f, 1.9f).hit());
  // Facing away: no hit.
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3f::Zero(), -Eigen::Vector3f::UnitZ()).hit());
}

// The ray o + t·d meets the sphere |x − c| = r at the smaller root of
// |d|²t² − 2 d·(c − o) t + |c − o|² − r² = 0.
TEST(SceneTest, SphereMatchesAnalyticIntersection) {
  const Device device;
  Scene scene(device);
  const Eigen::Vector3d centre(0.3, -0.2, 3.0);
  const double radius = 0.5;
  scene.AddSphere(centre, radius);
  scene.Commit();
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> offset(-0.45, 0.45);
  int hits = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d target = centre + Eigen::Vector3d(offset(rng), offset(rng), 0);
    const Eigen::Vector3d d = target.normalized();
    const double b = d.dot(centre);
    const double disc = b * b - (centre.squaredNorm() - radius * radius);
    const Hit hit = scene.Intersect(Eigen::Vector3f::Zero(), d.cast<float>());
    ASSERT_EQ(hit.hit(), disc >= 0);
    if (!hit.hit()) continue;
    ++hits;
    EXPECT_NEAR(hit.t, b - std::sqrt(disc), kTolerance);
    EXPECT_EQ(hit.geom_id, 0u);
    EXPECT_EQ(hit.inst_id, kNoHit);
  }
  EXPECT_GT(hits, 150);
}

TEST(SceneTest, CapsuleSideAndEndCaps) {
  const Device device;
  Scene scene(device);
  scene.AddCapsule(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 1), 0.2);
  scene.Commit();
  // The side: from x = 2 towards the axis at z = 0.5 hits at x = 0.2.
  Hit hit = scene.Intersect(Eigen::Vector3f(2, 0, 0.5f), Eigen::Vector3f(-1, 0, 0));
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 1.8f, kTolerance);
  // The top cap: down the axis from z = 3 hits at z = 1.2.
  hit = scene.Intersect(Eigen::Vector3f(0, 0, 3), Eigen::Vector3f(0, 0, -1));
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 1.8f, kTolerance);
  // The bottom cap off-axis: x = 0.1 from below hits the sphere at the
  // origin at z = -sqrt(0.2² − 0.1²).
  hit = scene.Intersect(Eigen::Vector3f(0.1f, 0, -2), Eigen::Vector3f(0, 0, 1));
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 2.0f - std::sqrt(0.03f), kTolerance);
  // Just outside the radius: a miss.
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3f(0.21f, 0, -2), Eigen::Vector3f(0, 0, 1)).hit());
}

// Slow reference: march along the ray until the distance to the segment
// drops below the radius, then bisect.
double CapsuleReference(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
  const auto inside = [&](double t) {
    const Eigen::Vector3d p = o + t * d;
    const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (p - (a + s * (b - a))).norm() <= r;
  };
  const double step = 1e-3;
  for (double t = 0; t < 20; t += step) {
    if (!inside(t)) continue;
    double lo = t - step, hi = t;
    for (int i = 0; i < 60; ++i) (inside(0.5 * (lo + hi)) ? hi : lo) = 0.5 * (lo + hi);
    return hi;
  }
  return std::numeric_limits<double>::infinity();
}

TEST(SceneTest, CapsuleMatchesReferenceIncludingAxisParallelRays) {
  const Device device;
  Scene scene(device);
  const Eigen::Vector3d a(0.2, 0.1, 0.5), b(0.2, 0.1, 1.7);  // vertical, like a torso
  const double r = 0.15;
  scene.AddCapsule(a, b, r);
  scene.Commit();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 300; ++i) {
    Eigen::Vector3d o(3 * u(rng), 3 * u(rng), 1 + 2 * u(rng));
    Eigen::Vector3d target = a + (b - a) * (0.5 + 0.7 * u(rng)) + Eigen::Vector3d(0.2 * u(rng), 0.2 * u(rng), 0);
    if (i % 3 == 0) {  // straight down or up the axis, as a ceiling camera sees a head
      o = Eigen::Vector3d(a.x() + 0.2 * u(rng), a.y() + 0.2 * u(rng), i % 2 ? 4.0 : -2.0);
      target = Eigen::Vector3d(o.x(), o.y(), 1.0);
    }
    const Eigen::Vector3d d = (target - o).normalized();
    const double expected = CapsuleReference(o, d, a, b, r);
    const Hit hit = scene.Intersect(o.cast<float>(), d.cast<float>());
    ASSERT_EQ(hit.hit(), std::isfinite(expected)) << i;
    if (!hit.hit()) continue;
    ++hits;
    EXPECT_NEAR(hit.t, expected, kTolerance) << i;
  }
  EXPECT_GT(hits, 100);
}

TEST(SceneTest, BoxFacesAtKnownDistances) {
  const Device device;
  Scene scene(device);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << 1, 2, 3;
  scene.AddBox(X, Eigen::Vector3d(0.2, 0.4, 0.6));
  scene.Commit();
  const Eigen::Vector3f c(1, 2, 3);
  const std::vector<std::pair<Eigen::Vector3f, float>> faces = {
      {Eigen::Vector3f::UnitX(), 0.1f}, {Eigen::Vector3f::UnitY(), 0.2f},
      {Eigen::Vector3f::UnitZ(), 0.3f}};
  for (const auto& [axis, half] : faces) {
    for (const float sign : {1.0f, -1.0f}) {
      // Off the face centre, within the face.
      Eigen::Vector3f offset(0.01f, 0.02f, 0.03f);
      offset -= offset.dot(axis) * axis;
      const Eigen::Vector3f origin = c + sign * 5.0f * axis + offset;
      const Hit hit = scene.Intersect(origin, -sign * axis);
      ASSERT_TRUE(hit.hit()) << axis.transpose() << " " << sign;
      EXPECT_NEAR(hit.t, 5.0f - half, kTolerance);
    }
  }
}

TEST(SceneTest, InstancesMoveAndScale) {
  const Device device;
  Scene child(device);
  child.AddSphere(Eigen::Vector3d::Zero(), 0.5);
  child.Commit();
  Scene top(device, /*dynamic=*/true);
  Eigen::Affine3d X = Eigen::Affine3d::Identity();
  X.translation() << 0, 0, 4;
  const std::uint32_t id = top.AddInstance(child, X);
  top.Commit();
  Hit hit = top.Intersect(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitZ());
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 3.5f, kTolerance);
  EXPECT_EQ(hit.inst_id, id);
  // Moved and doubled: the surface is at z = 6 − 1.
  X = Eigen::Translation3d(0, 0, 6) * Eigen::Scaling(2.0);
  top.SetInstanceTransform(id, X);
  top.Commit();
  hit = top.Intersect(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitZ());
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 5.0f, kTolerance);
}

// Every lane of a reset packet is a finite ray, the lanes a caller leaves
// unused too: Debian's Embree checks them in its coherent packet path and
// aborts on a NaN (a 5-beam laser's self-filter did, with whatever the
// stack held). Mutation: ResetPacket without the org/dir stores.
TEST(SceneTest, AResetPacketHoldsOnlyFiniteRays) {
  RayHitPacket16 packet;
  std::memset(&packet, 0xff, sizeof(packet));  // NaN in every float
  Scene::ResetPacket(packet);
  for (int i = 0; i < 16; ++i) {
    for (const float v : {packet.org_x[i], packet.org_y[i], packet.org_z[i], packet.dir_x[i], packet.dir_y[i],
                          packet.dir_z[i], packet.tnear[i], packet.tfar[i], packet.time[i]}) {
      EXPECT_TRUE(std::isfinite(v)) << "lane " << i;
    }
  }
}

TEST(SceneTest, PacketsAgreeWithSingleRays) {
  const Device device;
  Scene scene(device);
  scene.AddSphere(Eigen::Vector3d(0, 0, 3), 1.0);
  scene.AddPlane(Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, 1));
  scene.Commit();
  RayHitPacket16 packet;
  Scene::ResetPacket(packet);
  for (int i = 0; i < 16; ++i) {
    const Eigen::Vector3f d((i % 4 - 1.5f) * 0.3f, (i / 4 - 1.5f) * 0.3f, 1.0f);
    packet.org_x[i] = packet.org_y[i] = packet.org_z[i] = 0.0f;
    packet.dir_x[i] = d.x();
    packet.dir_y[i] = d.y();
    packet.dir_z[i] = d.z();
    packet.tfar[i] = i == 5 ? 0.0f : 100.0f;  // lane 5 is off
  }
  scene.Intersect16(packet);
  for (int i = 0; i < 16; ++i) {
    const Eigen::Vector3f d(packet.dir_x[i], packet.dir_y[i], packet.dir_z[i]);
    if (i == 5) {
      EXPECT_EQ(packet.geom_id[i], kNoHit);
      continue;
    }
    const Hit single = scene.Intersect(Eigen::Vector3f::Zero(), d, 0.0f, 100.0f);
    ASSERT_TRUE(single.hit());
    EXPECT_EQ(packet.geom_id[i], single.geom_id);
    EXPECT_NEAR(packet.tfar[i], single.t, 1e-5f);
  }
}

TEST(DeviceTest, EmbreeErrorsBecomeExceptions) {
  try {
    const Device device("threads=abc");
    ADD_FAILURE() << "Embree accepted a bad configuration";
  } catch (const EmbreeError& e) {
    EXPECT_NE(std::string(e.what()).find("rtcNewDevice"), std::string::npos) << e.what();
    EXPECT_NE(e.code(), 0);
  }
}

TEST(SceneDeathTest, UnknownGeometryIdIsAnInternalError) {
  const Device device;
  Scene scene(device, true);
  scene.AddSphere(Eigen::Vector3d::Zero(), 1.0);
  EXPECT_DEATH(scene.SetInstanceTransform(7, Eigen::Affine3d::Identity()), "no geometry");
  EXPECT_DEATH(scene.SetInstanceTransform(0, Eigen::Affine3d::Identity()), "no geometry");
}

}  // namespace
}  // namespace vigil::raycast
