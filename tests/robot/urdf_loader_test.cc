#include <cmath>

#include <gtest/gtest.h>

#include "robot/errors.h"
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
  // Off the end-effector's path, the same joint is still refused.
  VIGIL_EXPECT_THROWS_MESSAGE(Load(file, "a"), InputError, "float.urdf",
                              "joint 'free' has unsupported type floating");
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

}  // namespace
}  // namespace vigil::robot
