#include "raycast/robot_scene.h"

#include <random>

#include <gtest/gtest.h>

#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::raycast {
namespace {

const robot::Model& DefaultRobot() {
  static const robot::Model model = robot::LoadRobot(VIGIL_DEFAULT_ROBOT);
  return model;
}

// The instanced robot at q against the same meshes moved to q vertex by
// vertex in a flat scene: every ray gives the same hit, on the same link.
TEST(RobotSceneTest, InstancedRobotMovesWithQ) {
  const robot::Model& model = DefaultRobot();
  const Device device;
  RobotScene robot_scene(device, model);
  EXPECT_EQ(robot_scene.num_triangles(), 46394);
  robot::Data data(model);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int link_hits = 0;
  int changed = 0;
  std::vector<float> previous_t;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd q = model.home;
    for (int d = 0; d < model.num_dofs(); ++d) q[d] += 0.5 * unit(rng);
    robot::ForwardKinematics(model, data, q);
    robot_scene.Update(data);

    Scene flat(device);
    std::vector<int> flat_link;
    for (int l = 0; l < model.num_links(); ++l) {
      for (const robot::CollisionMesh& mesh : model.links[l].meshes) {
        Eigen::Isometry3d X_WL = Eigen::Isometry3d::Identity();
        X_WL.linear() = data.R_WL[l];
        X_WL.translation() = data.p_WL[l];
        flat.AddMesh(mesh.vertices_L, mesh.triangles, X_WL);
        flat_link.push_back(l);
      }
    }
    flat.Commit();

    std::vector<float> ts;
    for (int l = 0; l < model.num_links(); ++l) {
      const LinkBound& bound = robot_scene.link_bounds()[l];
      if (bound.radius == 0) continue;
      const Eigen::Vector3d target = data.p_WL[l] + data.R_WL[l] * bound.centre_L;
      for (int k = 0; k < 20; ++k) {
        const Eigen::Vector3d origin(3 * unit(rng), 3 * unit(rng), 1 + unit(rng));
        const Eigen::Vector3d jitter(0.05 * unit(rng), 0.05 * unit(rng), 0.05 * unit(rng));
        const Eigen::Vector3f dir = (target + jitter - origin).normalized().cast<float>();
        const Hit a = robot_scene.scene().Intersect(origin.cast<float>(), dir);
        const Hit b = flat.Intersect(origin.cast<float>(), dir);
        ASSERT_EQ(a.hit(), b.hit());
        ts.push_back(a.hit() ? a.t : -1.0f);
        if (!a.hit()) continue;
        EXPECT_NEAR(a.t, b.t, 1e-4f);
        EXPECT_EQ(robot_scene.LinkOfInstance(a.inst_id), flat_link[b.geom_id]);
        ++link_hits;
      }
    }
    if (!previous_t.empty()) {
      for (size_t i = 0; i < ts.size(); ++i) changed += std::abs(ts[i] - previous_t[i]) > 1e-3f;
    }
    previous_t = ts;
  }
  EXPECT_GT(link_hits, 300);
  EXPECT_GT(changed, 100);  // the rays are random, but the robot did move
}

TEST(RobotSceneTest, ScaleInflatesALinkAboutItsOrigin) {
  const robot::Model& model = DefaultRobot();
  const Device device;
  RobotSceneOptions options;
  options.link_scale["iiwa_link_7"] = 1.5;
  RobotScene scaled(device, model, options);
  RobotScene plain(device, model);
  const int link7 = model.FindLink("iiwa_link_7");
  EXPECT_DOUBLE_EQ(scaled.link_scale(link7), 1.5);
  EXPECT_NEAR(scaled.link_bounds()[link7].radius, 1.5 * plain.link_bounds()[link7].radius, 1e-9);

  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  scaled.Update(data);
  plain.Update(data);
  // From 1 m out along link 7's axis, towards its origin: the scaled link
  // is hit earlier.
  const Eigen::Vector3d axis = data.R_WL[link7].col(2);
  const Eigen::Vector3d origin = data.p_WL[link7] + axis * 1.0;
  const Eigen::Vector3f dir = (-axis).cast<float>();
  const Hit a = scaled.scene().Intersect(origin.cast<float>(), dir);
  const Hit b = plain.scene().Intersect(origin.cast<float>(), dir);
  ASSERT_TRUE(a.hit() && b.hit());
  EXPECT_LT(a.t, b.t - 0.01f);
}

TEST(RobotSceneTest, BadScalesAreInputErrors) {
  const robot::Model& model = DefaultRobot();
  const Device device;
  RobotSceneOptions options;
  options.link_scale["gripper"] = 1.1;
  EXPECT_THROW(RobotScene(device, model, options), InputError);
  options.link_scale = {{"iiwa_link_7", 0.0}};
  EXPECT_THROW(RobotScene(device, model, options), InputError);
}

}  // namespace
}  // namespace vigil::raycast
