#include "perception/world.h"

#include <gtest/gtest.h>

#include "robot/errors.h"
#include "tests/test_utils.h"

namespace vigil::perception {
namespace {

using testing::Replace;

HumanMotion Walker() {
  HumanMotion h;
  h.path = {{0.0, {0, 0}}, {2.0, {2, 0}}, {4.0, {2, 2}}};
  h.reaches = {{5.0, 7.0, {2.5, 2.0, 1.2}}};
  h.blend_s = 0.5;
  return h;
}

TEST(HumanMotionTest, WalksTheWaypointsFacingAhead) {
  const HumanMotion h = Walker();
  const auto torso_xy = [&](double t) -> Eigen::Vector2d { return h.CapsulesAt(t)[0].p0.head<2>(); };
  EXPECT_LT((torso_xy(-1.0) - Eigen::Vector2d(0, 0)).norm(), 1e-12);  // waits at the start
  EXPECT_LT((torso_xy(1.0) - Eigen::Vector2d(1, 0)).norm(), 1e-12);
  EXPECT_LT((torso_xy(3.0) - Eigen::Vector2d(2, 1)).norm(), 1e-12);
  EXPECT_LT((torso_xy(9.0) - Eigen::Vector2d(2, 2)).norm(), 1e-12);   // stays at the end
  const std::vector<Capsule> body = h.CapsulesAt(3.0);
  ASSERT_EQ(body.size(), 6u);
  // Walking along +y: the left shoulder (body +y) is at world −x.
  EXPECT_LT(body[4].p0.x(), 2.0 - 0.1);
  // Head above torso, feet near the floor, 1.75 m tall.
  EXPECT_NEAR(body[1].p0.z() + body[1].radius, 1.74, 0.02);
  EXPECT_LT(std::min(body[2].p1.z(), body[3].p1.z()) - body[2].radius, 0.02);
}

TEST(HumanMotionTest, RightHandReachesTowardsTheTarget) {
  const HumanMotion h = Walker();
  const Eigen::Vector3d target(2.5, 2.0, 1.2);
  const Capsule rest = h.CapsulesAt(4.5).back();
  const Capsule reach = h.CapsulesAt(6.0).back();
  // The target is 0.5 m from the shoulder, within the 0.62 m arm: reached.
  EXPECT_LT((reach.p1 - target).norm(), 0.05);
  EXPECT_GT((rest.p1 - target).norm(), 0.3);
  const Capsule after = h.CapsulesAt(8.0).back();
  EXPECT_LT((after.p1 - rest.p1).norm(), 1e-9);
}

TEST(HumanMotionTest, TurnsAndStepsAtBoundedSpeeds) {
  // Walks in, stands reaching, then walks back out the way they came: a
  // half turn. Turning on the spot would swing the hand through a metre in
  // one instant, and switching the gait on or off would move the feet by
  // 0.2 m; every capsule end stays below 1.6 m/s (the obstacle speed Vigil
  // assumes), and the person faces the new way once the turn is done.
  HumanMotion h;
  h.path = {{0.0, {0, 0}}, {2.0, {1, 0}}, {4.0, {1, 0}}, {6.0, {0, 0}}};
  h.reaches = {{2.0, 4.5, {1.6, -0.2, 1.0}}};
  h.blend_s = 1.0;
  EXPECT_NEAR(h.HeadingAt(1.0), 0.0, 1e-12);
  EXPECT_NEAR(h.HeadingAt(3.9), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(h.HeadingAt(7.5)), M_PI, 1e-9);
  const double dt = 0.01;
  double fastest = 0.0;
  for (double t = 0.0; t < 8.0; t += dt) {
    const std::vector<Capsule> a = h.CapsulesAt(t), b = h.CapsulesAt(t + dt);
    for (size_t c = 0; c < a.size(); ++c) {
      fastest = std::max({fastest, (b[c].p0 - a[c].p0).norm() / dt, (b[c].p1 - a[c].p1).norm() / dt});
    }
  }
  EXPECT_LT(fastest, 1.6);
  EXPECT_GT(fastest, 0.5);  // the legs and the turn do move
}

TEST(WorldTest, LoadsTheCellAndRaysHitThePerson) {
  const World world = LoadWorld(VIGIL_DATA_DIR "/worlds/cell.yaml");
  ASSERT_EQ(world.objects.size(), 6u);
  const int person = world.Find("person");
  ASSERT_GE(person, 0);
  EXPECT_EQ(world.objects[person].kind, WorldObject::Kind::kHuman);
  const raycast::Device device;
  WorldScene scene(device, world);
  // At t = 6 the person stands at (1.0, 0.9): a ray from far along +y at
  // torso height meets the torso capsule first.
  scene.SetTime(6.0);
  const Eigen::Vector3d torso = world.objects[person].human.CapsulesAt(6.0)[0].p0;
  const Eigen::Vector3f origin(static_cast<float>(torso.x()), 5.0f, 1.1f);
  const raycast::Hit hit = scene.scene().Intersect(origin, Eigen::Vector3f(0, -1, 0));
  ASSERT_TRUE(hit.hit());
  EXPECT_EQ(scene.ObjectOfGeometry(hit.geom_id), person);
  EXPECT_NEAR(hit.t, 5.0 - torso.y() - 0.17 * 1.78 / 1.75, 1e-3);
  // At t = 0 the person is elsewhere; the same ray reaches the wall-side floor or nothing of theirs.
  scene.SetTime(0.0);
  const raycast::Hit later = scene.scene().Intersect(origin, Eigen::Vector3f(0, -1, 0));
  EXPECT_TRUE(!later.hit() || scene.ObjectOfGeometry(later.geom_id) != person);
}

TEST(WorldTest, BadWorldsNameTheProblem) {
  const testing::TempDir dir;
  const std::string good =
      "objects:\n  - name: b\n    box: {size: [1, 1, 1]}\n    xyz: [0, 0, 0.5]\n";
  EXPECT_EQ(LoadWorld(dir.Write("w.yaml", good)).objects.size(), 1u);
  VIGIL_EXPECT_THROWS_MESSAGE(LoadWorld(dir.Write("w.yaml", Replace(good, "[1, 1, 1]", "[1, 0, 1]"))),
                              InputError, "w.yaml:3:", "sizes must be positive");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadWorld(dir.Write("w.yaml", Replace(good, "box:", "cube:"))),
                              InputError, "cube", "unknown key");
  VIGIL_EXPECT_THROWS_MESSAGE(
      LoadWorld(dir.Write("w.yaml", good + "    sphere: {radius: 1}\n")), InputError,
      "needs exactly one of");
  VIGIL_EXPECT_THROWS_MESSAGE(
      LoadWorld(dir.Write("w.yaml", "objects:\n  - name: p\n    human:\n      path: "
                                    "[{t: 1, xy: [0, 0]}, {t: 1, xy: [1, 0]}]\n")),
      InputError, "waypoint times must increase");
  VIGIL_EXPECT_THROWS_MESSAGE(
      LoadWorld(dir.Write("w.yaml", "objects:\n  - name: m\n    mesh: {file: gone.stl}\n")),
      InputError, "gone.stl", "does not exist");
}

}  // namespace
}  // namespace vigil::perception
