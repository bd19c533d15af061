// The embedded default robot: data/robots/omni_iiwa14.

#include <map>
#include <random>

#include <gtest/gtest.h>

#include "robot/kinematics.h"
#include "robot/loader.h"

namespace vigil::robot {
namespace {

const Model& DefaultRobot() {
  static const Model model = LoadRobot(VIGIL_DEFAULT_ROBOT);
  return model;
}

TEST(DefaultRobotTest, JointsLinksAndLimits) {
  const Model& model = DefaultRobot();
  EXPECT_EQ(model.base, BaseType::kOmni);
  ASSERT_EQ(model.num_dofs(), 10);
  const std::vector<std::string> names = {
      "base_x",       "base_y",       "base_yaw",     "iiwa_joint_1", "iiwa_joint_2",
      "iiwa_joint_3", "iiwa_joint_4", "iiwa_joint_5", "iiwa_joint_6", "iiwa_joint_7"};
  for (int d = 0; d < 10; ++d) {
    EXPECT_EQ(model.dofs[d].name, names[d]);
    EXPECT_GT(model.dofs[d].v_max, 0);
    EXPECT_TRUE(std::isfinite(model.dofs[d].v_max));
    EXPECT_GT(model.dofs[d].a_max, 0);
    EXPECT_TRUE(std::isfinite(model.dofs[d].a_max));
  }
  EXPECT_EQ(model.dofs[0].v_max, 1.0);
  EXPECT_NEAR(model.dofs[3].v_max, 85 * M_PI / 180, 1e-9);  // KUKA: A1 85 deg/s
  EXPECT_NEAR(model.dofs[9].v_max, 135 * M_PI / 180, 1e-9);  // KUKA: A7 135 deg/s
  EXPECT_EQ(model.num_urdf_links(), 11);
  EXPECT_EQ(model.links[model.ee_link].name, "iiwa_link_ee");
  EXPECT_EQ(model.links[model.ee_link].support.size(), 10u);
}

TEST(DefaultRobotTest, MeshesAreLoadedInMetres) {
  const Model& model = DefaultRobot();
  int meshes = 0;
  for (const Link& link : model.links) {
    for (const CollisionMesh& mesh : link.meshes) {
      ++meshes;
      EXPECT_GT(mesh.triangles.cols(), 100) << mesh.source;
      // No iiwa link or base is bigger than a metre.
      EXPECT_LT(mesh.vertices_L.cwiseAbs().maxCoeff(), 1.0f) << mesh.source;
    }
  }
  EXPECT_EQ(meshes, 9);  // the base and iiwa links 0..7
  // The Ridgeback's collision body: x ±0.466, y ±0.395, z 0.004..0.28 m.
  const CollisionMesh& base = model.links[model.FindLink("base_link")].meshes.at(0);
  const Eigen::Vector3f lo = base.vertices_L.rowwise().minCoeff();
  const Eigen::Vector3f hi = base.vertices_L.rowwise().maxCoeff();
  EXPECT_NEAR(lo.x(), -0.466, 0.01);
  EXPECT_NEAR(hi.x(), 0.466, 0.01);
  EXPECT_NEAR(lo.y(), -0.395, 0.01);
  EXPECT_NEAR(hi.y(), 0.395, 0.01);
  EXPECT_NEAR(lo.z(), 0.004, 0.01);
  EXPECT_NEAR(hi.z(), 0.28, 0.01);
}

TEST(DefaultRobotTest, SphereAndSelfCollisionPairCounts) {
  const Model& model = DefaultRobot();
  std::map<std::string, int> per_link;
  for (const Sphere& s : model.spheres) ++per_link[model.links[s.link].name];
  EXPECT_EQ(per_link["base_link"], 12);
  EXPECT_EQ(per_link["iiwa_link_2"], 9);
  EXPECT_EQ(per_link["iiwa_link_7"], 1);
  ASSERT_EQ(model.num_spheres(), 58);  // 12 base + Drake's 46

  // Independent count: bodies are {base_link, iiwa_link_0} and links 1..7;
  // pairs need bodies two or more joints apart, minus the excluded 5–7.
  const std::vector<int> n = {per_link["base_link"] + per_link["iiwa_link_0"],
                              per_link["iiwa_link_1"], per_link["iiwa_link_2"],
                              per_link["iiwa_link_3"], per_link["iiwa_link_4"],
                              per_link["iiwa_link_5"], per_link["iiwa_link_6"],
                              per_link["iiwa_link_7"]};
  int expected = 0;
  for (int i = 0; i < 8; ++i) {
    for (int j = i + 2; j < 8; ++j) expected += n[i] * n[j];
  }
  expected -= n[5] * n[7];
  EXPECT_EQ(static_cast<int>(model.self_collision_pairs.size()), expected);
  EXPECT_EQ(expected, 1044);
}

// The base spheres are deliberately oversized (paper, Fig. 3): every vertex
// of the base's collision mesh is at least 7.5 cm inside some base sphere.
TEST(DefaultRobotTest, BaseSpheresEnvelopTheBaseWithMargin) {
  const Model& model = DefaultRobot();
  const int base = model.FindLink("base_link");
  const CollisionMesh& mesh = model.links[base].meshes.at(0);
  double worst = std::numeric_limits<double>::infinity();
  for (int v = 0; v < mesh.vertices_L.cols(); ++v) {
    const Eigen::Vector3d p = mesh.vertices_L.col(v).cast<double>();
    double depth = -std::numeric_limits<double>::infinity();
    for (const Sphere& s : model.spheres) {
      if (s.link == base) depth = std::max(depth, s.radius - (p - s.p_LC).norm());
    }
    worst = std::min(worst, depth);
  }
  EXPECT_GE(worst, 0.075);
}

TEST(DefaultRobotTest, HomeIsFreeOfSelfCollision) {
  const Model& model = DefaultRobot();
  Data data(model);
  ForwardKinematics(model, data, model.home);
  ComputeSphereCentres(model, data);
  for (const SelfCollisionPair& pair : model.self_collision_pairs) {
    EXPECT_GT((data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm(), pair.min_distance)
        << "spheres " << pair.a << " and " << pair.b;
  }
}

// Why iiwa_link_5–iiwa_link_7 is excluded (as Drake filters the wrist): the
// real wrist reaches A6's ±120° limit without self-contact, but the dense
// spheres of links 5 and 7 overlap once |q6| nears that limit. Constraints
// on them would cut A6's range for no physical reason; the joint limit
// keeps the links apart (paper, Section IV-A).
double DeepestWristOverlap(const Model& model, double q6, std::mt19937_64& rng) {
  const int link5 = model.FindLink("iiwa_link_5");
  const int link7 = model.FindLink("iiwa_link_7");
  Data data(model);
  double deepest = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::VectorXd q = model.home;
    q[7] = std::uniform_real_distribution<double>(-2.9, 2.9)(rng);
    q[8] = q6;
    q[9] = std::uniform_real_distribution<double>(-3.0, 3.0)(rng);
    ForwardKinematics(model, data, q);
    ComputeSphereCentres(model, data);
    for (int a = 0; a < model.num_spheres(); ++a) {
      for (int b = 0; b < model.num_spheres(); ++b) {
        if (model.spheres[a].link != link5 || model.spheres[b].link != link7) continue;
        deepest = std::min(deepest, (data.p_WS.col(a) - data.p_WS.col(b)).norm() -
                                        model.spheres[a].radius - model.spheres[b].radius);
      }
    }
  }
  return deepest;
}

TEST(DefaultRobotTest, ExcludedWristPairOverlapsOnlyNearTheA6Limit) {
  const Model& model = DefaultRobot();
  std::mt19937_64 rng(1);
  for (const double q6 : {0.0, 0.5, 1.0, 1.5, -1.5}) {
    EXPECT_GT(DeepestWristOverlap(model, q6, rng), 0.0) << "q6 = " << q6;
  }
  for (const double q6 : {2.0, -2.0, 2.09}) {
    EXPECT_LT(DeepestWristOverlap(model, q6, rng), 0.0) << "q6 = " << q6;
  }
}

}  // namespace
}  // namespace vigil::robot
