#include <cmath>

#include <gtest/gtest.h>

#include "robot/errors.h"
#include "robot/kinematics.h"
#include "robot/loader.h"
#include "tests/robot/meshes.h"
#include "tests/robot/toy_robot.h"
#include "tests/test_utils.h"

namespace vigil::robot {
namespace {

using testing::TempDir;
using testing::ToyUrdf;

Model Load(const std::filesystem::path& urdf, const std::string& ee = "ee",
           BaseType base = BaseType::kFixed) {
  UrdfRobotOptions options;
  options.end_effector = ee;
  options.base = base;
  return LoadUrdfRobot(urdf, options);
}

// Wraps joints and links in a robot element.
std::string Robot(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n" + body + "</robot>\n";
}

std::string Joint(const std::string& name, const std::string& type, const std::string& parent,
                  const std::string& child, const std::string& extra = "") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent +
         "\"/><child link=\"" + child + "\"/><axis xyz=\"0 0 1\"/>" +
         "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>" + extra + "</joint>\n";
}

TEST(LoadUrdfRobotTest, ToyRobotTreeLimitsAndCollisionGeometry) {
  const TempDir dir;
  const Model model = Load(dir.Write("toy.urdf", ToyUrdf()));
  EXPECT_EQ(model.name, "toy");
  EXPECT_EQ(model.num_links(), 6);
  ASSERT_EQ(model.num_dofs(), 3);
  EXPECT_EQ(model.dofs[0].name, "j1");
  EXPECT_EQ(model.dofs[2].type, DofType::kPrismatic);
  EXPECT_EQ(model.dofs[1].v_max, 2.0);
  EXPECT_EQ(model.dofs[2].q_min, -1.0);
  EXPECT_TRUE(std::isinf(model.dofs[0].a_max));  // a URDF has no acceleration limits
  EXPECT_EQ(model.home, Eigen::Vector3d::Zero());
  EXPECT_EQ(model.links[model.ee_link].name, "ee");
  // Parents come before children, and the ee's support is the whole chain.
  for (int l = 1; l < model.num_links(); ++l) EXPECT_LT(model.links[l].parent, l);
  EXPECT_EQ(model.links[model.ee_link].support, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(model.links[model.FindLink("sensor")].support, (std::vector<int>{0}));
  // URDF <sphere> collisions become the sphere model; the box a primitive.
  ASSERT_EQ(model.num_spheres(), 2);
  EXPECT_EQ(model.links[model.spheres[0].link].name, "l1");
  EXPECT_EQ(model.spheres[0].p_LC, Eigen::Vector3d(0.5, 0, 0));
  EXPECT_EQ(model.spheres[1].radius, 0.05);
  const Link& l3 = model.links[model.FindLink("l3")];
  ASSERT_EQ(l3.primitives.size(), 1u);
  EXPECT_EQ(l3.primitives[0].kind, CollisionPrimitive::Kind::kBox);
  EXPECT_EQ(l3.primitives[0].size, Eigen::Vector3d(0.1, 0.2, 0.3));
}

TEST(LoadUrdfRobotTest, MeshesResolveRelativeAndPackagePaths) {
  const TempDir dir;
  dir.Write("toy_pkg/meshes/tet.stl", testing::TetrahedronStl());
  const std::string collisions =
      R"(<collision><geometry><mesh filename="../meshes/tet.stl"/></geometry></collision>
         <collision><origin xyz="0 0 1"/>
           <geometry><mesh filename="package://toy_pkg/meshes/tet.stl" scale="2 2 2"/></geometry>
         </collision>)";
  const Model model = Load(dir.Write("toy_pkg/urdf/toy.urdf", ToyUrdf(collisions)));
  const Link& root = model.links[model.FindLink("root")];
  ASSERT_EQ(root.meshes.size(), 2u);
  EXPECT_EQ(root.meshes[0].triangles.cols(), 4);
  EXPECT_FLOAT_EQ(root.meshes[1].vertices_L.row(2).maxCoeff(), 3.0f);  // 1 + 2·1
}

TEST(LoadUrdfRobotTest, MissingFile) {
  VIGIL_EXPECT_THROWS_MESSAGE(Load("/nonexistent/robot.urdf"), InputError,
                              "/nonexistent/robot.urdf", "file not found");
}

TEST(LoadUrdfRobotTest, MalformedXmlNamesFileAndLine) {
  const TempDir dir;
  const auto file = dir.Write("bad.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n"
                                          "  <link name=\"a\">\n</robot>\n");
  VIGIL_EXPECT_THROWS_MESSAGE(Load(file), InputError, "bad.urdf:", "malformed XML");
}

TEST(LoadUrdfRobotTest, InvalidUrdfCarriesUrdfdomsReason) {
  const TempDir dir;
  // Well-formed XML, but the joint's child link does not exist.
  const auto file =
      dir.Write("bad.urdf", Robot("<link name=\"a\"/>\n" + Joint("j", "revolute", "a", "ghost")));
  VIGIL_EXPECT_THROWS_MESSAGE(Load(file, "a"), InputError, "bad.urdf", "invalid URDF",
                              "ghost");
}

TEST(LoadUrdfRobotTest, UnknownEndEffectorListsLinks) {
  const TempDir dir;
  VIGIL_EXPECT_THROWS_MESSAGE(Load(dir.Write("toy.urdf", ToyUrdf()), "gripper"), InputError,
                              "toy.urdf", "end-effector link 'gripper' not found", "l1");
}

TEST(LoadUrdfRobotTest, EndEffectorBehindAFloatingJointIsNotASerialChain) {
  const TempDir dir;
  const auto file = dir.Write(
      "float.urdf", Robot("<link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>\n" +
                          Joint("free", "floating", "a", "b") + Joint("j", "revolute", "b", "c")));
  VIGIL_EXPECT_THROWS_MESSAGE(Load(file, "c"), InputError, "float.urdf",
                              "end-effector 'c' is not reachable from root 'a' by a serial chain",
                              "joint 'free' is floating");
  // Off the end-effector's path the same joints are held (see
  // FloatingJointOffThePathIsHeldAtItsOrigin): no dofs at all.
  EXPECT_EQ(Load(file, "a").num_dofs(), 0);
}

TEST(LoadUrdfRobotTest, MimicJointOnThePathIsRefused) {
  const TempDir dir;
  const auto file = dir.Write(
      "mimic.urdf", Robot("<link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>\n" +
                          Joint("j1", "revolute", "a", "b") +
                          Joint("j2", "revolute", "b", "c", "<mimic joint=\"j1\"/>")));
  VIGIL_EXPECT_THROWS_MESSAGE(Load(file, "c"), InputError, "mimic.urdf", "joint 'j2'",
                              "mimic");
}

TEST(LoadUrdfRobotTest, UnloadableAndMissingMeshes) {
  const TempDir dir;
  dir.Write("junk.stl", "definitely not a mesh");
  VIGIL_EXPECT_THROWS_MESSAGE(
      Load(dir.Write("a.urdf", ToyUrdf(R"(<collision><geometry><mesh filename="junk.stl"/>
                                          </geometry></collision>)"))),
      InputError, "junk.stl", "cannot load mesh");
  VIGIL_EXPECT_THROWS_MESSAGE(
      Load(dir.Write("b.urdf", ToyUrdf(R"(<collision><geometry><mesh filename="gone.stl"/>
                                          </geometry></collision>)"))),
      InputError, "b.urdf", "link 'root'", "gone.stl", "does not exist");
  VIGIL_EXPECT_THROWS_MESSAGE(
      Load(dir.Write("c.urdf", ToyUrdf(R"(<collision><geometry>
                                            <mesh filename="package://nowhere/m.stl"/>
                                          </geometry></collision>)"))),
      InputError, "c.urdf", "package 'nowhere' not found");
}

TEST(LoadUrdfRobotTest, SkippingMeshesSkipsTheirErrors) {
  const TempDir dir;
  UrdfRobotOptions options;
  options.end_effector = "ee";
  options.load_meshes = false;
  const Model model = LoadUrdfRobot(
      dir.Write("a.urdf", ToyUrdf(R"(<collision><geometry><mesh filename="gone.stl"/>
                                     </geometry></collision>)")),
      options);
  EXPECT_TRUE(model.links[model.FindLink("root")].meshes.empty());
}


// ---------------------------------------------------------------------------
// Any URDF: held joints (off the end-effector's path) and mimic joints.

const std::filesystem::path kPanda = VIGIL_TEST_DIR "/robot/data/panda_hand.urdf";

// Franka's modified Denavit-Hartenberg table (Craig's convention:
// T_i = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i)), then the
// flange's d = 0.107: an FK written from the datasheet, not from the URDF.
Eigen::Isometry3d PandaFlangeByDh(const Eigen::VectorXd& q) {
  const double a[7] = {0, 0, 0, 0.0825, -0.0825, 0, 0.088};
  const double d[7] = {0.333, 0, 0.316, 0, 0.384, 0, 0};
  const double alpha[7] = {0, -M_PI / 2, M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, M_PI / 2};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 7; ++i) {
    T = T * Eigen::AngleAxisd(alpha[i], Eigen::Vector3d::UnitX()) * Eigen::Translation3d(a[i], 0, 0) *
        Eigen::AngleAxisd(q[i], Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(0, 0, d[i]);
  }
  return T * Eigen::Translation3d(0, 0, 0.107);
}

// Fails if mimic joints were refused again, if off-path joints (the fingers)
// became dofs, or if a held joint's value were folded in wrongly (the
// fingers' positions below).
TEST(LoadUrdfRobotTest, StockPandaWithMimicGripperLoadsWithTheArmsJointsAsDofs) {
  UrdfRobotOptions options;
  options.end_effector = "panda_hand_tcp";
  options.load_meshes = false;
  const Model model = LoadUrdfRobot(kPanda, options);
  ASSERT_EQ(model.num_dofs(), 7);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(model.dofs[i].name, "panda_joint" + std::to_string(i + 1));
  ASSERT_EQ(model.held_joints.size(), 2u);
  EXPECT_EQ(model.held_joints[model.FindHeldJoint("panda_finger_joint2")].mimic_of, "panda_finger_joint1");
  EXPECT_TRUE(model.held_joints[model.FindHeldJoint("panda_finger_joint1")].mimic_of.empty());
  // Home: zero clamped into the limits (joint 4 is below zero, -0.0698 at most).
  EXPECT_DOUBLE_EQ(model.home[3], -0.0698);

  Data data(model);
  std::srand(7);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q = Eigen::VectorXd::Random(7) * 2.5;
    ForwardKinematics(model, data, q);
    const Eigen::Isometry3d T = PandaFlangeByDh(q);
    const int flange = model.FindLink("panda_link8");
    EXPECT_LT((data.p_WL[flange] - T.translation()).norm(), 1e-12);
    EXPECT_LT((data.R_WL[flange] - T.linear()).norm(), 1e-12);
    // The tcp: 0.1034 m along the flange's z, the hand turned by -45°.
    const Eigen::Vector3d tcp = T * Eigen::Vector3d(0, 0, 0.1034);
    EXPECT_LT((data.p_WL[model.ee_link] - tcp).norm(), 1e-12);
    // Fingers held at 0: both at the hand's origin + 0.0584 along z.
    const Eigen::Vector3d finger = T * Eigen::Vector3d(0, 0, 0.0584);
    EXPECT_LT((data.p_WL[model.FindLink("panda_leftfinger")] - finger).norm(), 1e-12);
    EXPECT_LT((data.p_WL[model.FindLink("panda_rightfinger")] - finger).norm(), 1e-12);
  }
}

// Fails if a held value were ignored, if a mimic did not follow its master,
// or if the multiplier or offset were dropped.
TEST(LoadUrdfRobotTest, HeldValuesAndMimicsFollowTheirMaster) {
  const TempDir dir;
  const auto file = dir.Write(
      "gripper.urdf",
      Robot("<link name=\"a\"/><link name=\"ee\"/><link name=\"f1\"/><link name=\"f2\"/><link name=\"f3\"/>\n" +
            Joint("arm", "revolute", "a", "ee") +
            "<joint name=\"g1\" type=\"prismatic\"><parent link=\"ee\"/><child link=\"f1\"/>"
            "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"0.5\" velocity=\"1\" effort=\"1\"/></joint>\n"
            "<joint name=\"g2\" type=\"prismatic\"><parent link=\"ee\"/><child link=\"f2\"/>"
            "<axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>"
            "<mimic joint=\"g1\" multiplier=\"-2\" offset=\"0.1\"/></joint>\n"
            "<joint name=\"g3\" type=\"revolute\"><parent link=\"f2\"/><child link=\"f3\"/>"
            "<origin xyz=\"0 0 1\"/><axis xyz=\"0 0 1\"/><limit lower=\"-9\" upper=\"9\" velocity=\"1\" effort=\"1\"/>"
            "<mimic joint=\"g2\" multiplier=\"10\"/></joint>\n"));
  UrdfRobotOptions options;
  options.end_effector = "ee";
  options.held_values = {{"g1", 0.3}, {"arm", 0.5}};  // "arm" is a dof: ignored here
  const Model model = LoadUrdfRobot(file, options);
  ASSERT_EQ(model.num_dofs(), 1);
  EXPECT_DOUBLE_EQ(model.held_joints[model.FindHeldJoint("g2")].value, -2 * 0.3 + 0.1);
  EXPECT_DOUBLE_EQ(model.held_joints[model.FindHeldJoint("g3")].value, 10 * (-2 * 0.3 + 0.1));
  Data data(model);
  ForwardKinematics(model, data, Eigen::VectorXd::Zero(1));
  EXPECT_LT((data.p_WL[model.FindLink("f1")] - Eigen::Vector3d(0.3, 0, 0)).norm(), 1e-15);
  EXPECT_LT((data.p_WL[model.FindLink("f2")] - Eigen::Vector3d(0, -0.5, 0)).norm(), 1e-15);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-5.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((data.R_WL[model.FindLink("f3")] - R).norm(), 1e-14);

  options.held_values = {{"g1", 0.7}};
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(file, options), InputError, "gripper.urdf",
                              "held joint 'g1'", "outside its limits");
  options.held_values = {};
  options.extra_dofs = {"g1"};  // g2 mimics it: Vigil cannot move g2 along
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(file, options), InputError, "mimic joint 'g2'",
                              "follows 'g1', which is a dof");
  options.extra_dofs = {"nope"};
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(file, options), InputError, "extra dof 'nope'");
  // Found by a review: each of these loaded silently.
  options.extra_dofs = {};
  options.held_values = {{"g1", 0.3}, {"typo", 1.0}};
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(file, options), InputError, "held value for 'typo'");
  options.held_values = {{"g2", 0.3}};
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(file, options), InputError, "mimic joint 'g2'", "master 'g1'");
  const auto far = dir.Write(
      "far.urdf", Robot("<link name=\"a\"/><link name=\"ee\"/><link name=\"f\"/><link name=\"g\"/>\n" +
                        Joint("arm", "revolute", "a", "ee") +
                        "<joint name=\"m\" type=\"prismatic\"><parent link=\"ee\"/><child link=\"f\"/>"
                        "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"1\" velocity=\"1\" effort=\"1\"/></joint>\n"
                        "<joint name=\"s\" type=\"prismatic\"><parent link=\"ee\"/><child link=\"g\"/>"
                        "<axis xyz=\"1 0 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>"
                        "<mimic joint=\"m\" offset=\"1e300\"/></joint>\n"));
  options.held_values = {};
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(far, options), InputError, "joint 's' would be held at", "1e4");
  const auto inverted = dir.Write(
      "inverted.urdf", Robot("<link name=\"a\"/><link name=\"ee\"/><link name=\"f\"/>\n" +
                             Joint("arm", "revolute", "a", "ee") +
                             "<joint name=\"h\" type=\"prismatic\"><parent link=\"ee\"/><child link=\"f\"/>"
                             "<axis xyz=\"1 0 0\"/><limit lower=\"0.5\" upper=\"0.2\" velocity=\"1\" effort=\"1\"/>"
                             "</joint>\n"));
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(inverted, options), InputError, "joint 'h'", "lower exceeds upper");
}

// Fails if extra_dofs were ignored or numbered out of depth-first order.
TEST(LoadUrdfRobotTest, ExtraDofsOffThePathBecomeDofs) {
  UrdfRobotOptions options;
  options.end_effector = "panda_link8";
  options.load_meshes = false;
  options.extra_dofs = {"panda_finger_joint1"};
  // finger_joint2 mimics finger_joint1: refused, as above.
  VIGIL_EXPECT_THROWS_MESSAGE(LoadUrdfRobot(kPanda, options), InputError, "panda_finger_joint2");
  const TempDir dir;
  const auto file = dir.Write(
      "pan_tilt.urdf",
      Robot("<link name=\"a\"/><link name=\"ee\"/><link name=\"head\"/>\n" + Joint("arm", "revolute", "a", "ee") +
            Joint("pan", "revolute", "a", "head")));
  options.end_effector = "ee";
  options.extra_dofs = {"pan"};
  const Model model = LoadUrdfRobot(file, options);
  ASSERT_EQ(model.num_dofs(), 2);
  EXPECT_EQ(model.dofs[0].name, "arm");
  EXPECT_EQ(model.dofs[1].name, "pan");
  EXPECT_TRUE(model.held_joints.empty());
}

// Off the path, a floating joint (a camera's calibration frame) is held at
// its origin instead of refusing the URDF.
TEST(LoadUrdfRobotTest, FloatingJointOffThePathIsHeldAtItsOrigin) {
  const TempDir dir;
  const auto file = dir.Write(
      "cam.urdf", Robot("<link name=\"a\"/><link name=\"ee\"/><link name=\"cam\"/>\n" +
                        Joint("arm", "revolute", "a", "ee") +
                        "<joint name=\"mount\" type=\"floating\"><origin xyz=\"1 2 3\"/><parent link=\"a\"/>"
                        "<child link=\"cam\"/></joint>\n"));
  const Model model = Load(file);
  Data data(model);
  ForwardKinematics(model, data, Eigen::VectorXd::Zero(1));
  EXPECT_LT((data.p_WL[model.FindLink("cam")] - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
}

}  // namespace
}  // namespace vigil::robot
