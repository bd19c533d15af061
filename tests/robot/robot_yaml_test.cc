#include <gtest/gtest.h>

#include "robot/errors.h"
#include "robot/loader.h"
#include "tests/robot/toy_robot.h"
#include "tests/test_utils.h"

namespace vigil::robot {
namespace {

using testing::TempDir;

// A valid robot YAML for the toy URDF; tests replace single lines.
std::string ToyYaml() {
  return R"(name: toy_on_omni
urdf: toy.urdf
end_effector: ee
base: omni
home: {base_x: 0.5, base_y: 0, base_yaw: 0, j1: 0.1, j2: 0.2, j3: 0.3}
limits:
  base_x: {velocity: 1.0, acceleration: 2.0, position: [-5, 5]}
  base_y: {velocity: 1.0, acceleration: 2.0}
  base_yaw: {velocity: 1.5, acceleration: 3.0}
  j1: {velocity: 0.7, acceleration: 4.0}
  j2: {acceleration: 5.0}
  j3: {acceleration: 6.0}
spheres:
  root:
    - {centre: [0, 0, 0.1], radius: 0.3}
  l3:
    - {centre: [0, 0, 0], radius: 0.1}
    - {centre: [0, 0, 0.2], radius: 0.05}
self_collision:
  exclude:
    - [root, ee]
)";
}

using testing::Replace;

class RobotYamlTest : public ::testing::Test {
 protected:
  RobotYamlTest() { dir_.Write("toy.urdf", testing::ToyUrdf()); }
  Model LoadText(const std::string& yaml) { return LoadRobot(dir_.Write("robot.yaml", yaml)); }
  TempDir dir_;
};

TEST_F(RobotYamlTest, LoadsLimitsHomeSpheresAndExclusions) {
  const Model model = LoadText(ToyYaml());
  EXPECT_EQ(model.name, "toy_on_omni");
  EXPECT_EQ(model.base, BaseType::kOmni);
  ASSERT_EQ(model.num_dofs(), 6);
  EXPECT_EQ(model.dofs[0].q_min, -5.0);
  EXPECT_EQ(model.dofs[0].a_max, 2.0);
  EXPECT_EQ(model.dofs[3].v_max, 0.7);  // overrides the URDF's 1.0
  EXPECT_EQ(model.dofs[4].v_max, 2.0);  // kept from the URDF
  EXPECT_EQ(model.dofs[5].a_max, 6.0);
  Eigen::VectorXd home(6);
  home << 0.5, 0, 0, 0.1, 0.2, 0.3;
  EXPECT_EQ(model.home, home);
  // The YAML's spheres replace the URDF's two <sphere> collisions.
  ASSERT_EQ(model.num_spheres(), 3);
  EXPECT_EQ(model.links[model.spheres[2].link].name, "l3");
  EXPECT_EQ(model.spheres[2].p_LC, Eigen::Vector3d(0, 0, 0.2));
  ASSERT_EQ(model.self_collision_exclude.size(), 1u);
  // root and l3 are two joints apart: one pair per sphere, 0.3 + r each.
  ASSERT_EQ(model.self_collision_pairs.size(), 2u);
  EXPECT_DOUBLE_EQ(model.self_collision_pairs[0].min_distance, 0.4);
}

TEST_F(RobotYamlTest, MissingAndMalformedFiles) {
  VIGIL_EXPECT_THROWS_MESSAGE(LoadRobot(dir_ / "none.yaml"), InputError, "none.yaml",
                              "file not found");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText("urdf: toy.urdf\nbase: [omni\n"), InputError,
                              "robot.yaml:", "malformed YAML");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText("- just\n- a list\n"), InputError, "robot.yaml",
                              "expected a YAML map");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "urdf: toy.urdf", "urdf: gone.urdf")),
                              InputError, "gone.urdf", "file not found");
}

TEST_F(RobotYamlTest, MissingAndUnknownKeys) {
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "end_effector: ee\n", "")),
                              InputError, "robot.yaml", "end_effector", "required key is missing");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "spheres:", "sphere:")), InputError,
                              "robot.yaml:13:", "sphere", "unknown key");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "base: omni", "base: tracked")),
                              InputError, "robot.yaml:4:", "expected 'fixed', 'omni' or 'differential'");
}

TEST_F(RobotYamlTest, UnknownLinksAndJoints) {
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "end_effector: ee", "end_effector: tcp")),
                              InputError, "toy.urdf", "end-effector link 'tcp' not found");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "  l3:\n", "  l9:\n")), InputError,
                              "robot.yaml:16:", "spheres", "unknown link 'l9'");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "  j3: {acc", "  j4: {acc")),
                              InputError, "robot.yaml:12:", "unknown joint 'j4'");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "[root, ee]", "[root, gripper]")),
                              InputError, "self_collision.exclude", "unknown link 'gripper'");
}

TEST_F(RobotYamlTest, LimitsMustBeCompleteAndPositive) {
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "j3: {acceleration: 6.0}",
                                               "j3: {velocity: 1.0}")),
                              InputError, "robot.yaml", "joint 'j3' has no acceleration limit");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "velocity: 0.7", "velocity: -0.7")),
                              InputError, "robot.yaml:10:", "limits.j1.velocity",
                              "expected a number in [1e-06, 1000], found -0.7");
  // Far beyond any robot: rejected too (a home of 1e308 crashed the ray caster).
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "velocity: 0.7", "velocity: 1e308")),
                              InputError, "robot.yaml:10:", "limits.j1.velocity", "found 1e+308");
  VIGIL_EXPECT_THROWS_MESSAGE(
      LoadText(Replace(ToyYaml(), "base_y: {velocity: 1.0, ", "base_y: {")), InputError,
      "joint 'base_y' has no velocity limit");
}

TEST_F(RobotYamlTest, HomeMustNameEveryJointWithinLimits) {
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "j3: 0.3}", "j3: 1.5}")), InputError,
                              "robot.yaml:5:", "home.j3", "outside the joint limits");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), ", j3: 0.3}", "}")), InputError,
                              "home", "joint 'j3' is missing");
}

TEST_F(RobotYamlTest, BadNumbers) {
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "radius: 0.3", "radius: .nan")),
                              InputError, "robot.yaml:15:", "spheres.root.radius",
                              "expected a finite number");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "radius: 0.3", "radius: big")),
                              InputError, "spheres.root.radius", "expected a number, found 'big'");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(ToyYaml(), "[0, 0, 0.1]", "[0, 0.1]")),
                              InputError, "spheres.root.centre", "expected a list of 3 numbers");
}


// The Panda with its gripper: home sets a held finger; a mimic finger's home
// is refused (its master sets it). Fails if `home` demanded held joints, if a
// held joint's home were dropped, or if a mimic joint's home were accepted.
TEST(RobotYamlPandaTest, HomeSetsHeldJointsAndRefusesMimics) {
  const TempDir dir;
  const std::string urdf = VIGIL_TEST_DIR "/robot/data/panda_hand.urdf";
  std::string yaml = "urdf: " + urdf + R"(
end_effector: panda_hand_tcp
base: fixed
home: {panda_joint1: 0, panda_joint2: 0, panda_joint3: 0, panda_joint4: -1.5, panda_joint5: 0,
       panda_joint6: 1.5, panda_joint7: 0, panda_finger_joint1: 0.03}
limits:
  panda_joint1: {acceleration: 15}
  panda_joint2: {acceleration: 7.5}
  panda_joint3: {acceleration: 10}
  panda_joint4: {acceleration: 12.5}
  panda_joint5: {acceleration: 15}
  panda_joint6: {acceleration: 20}
  panda_joint7: {acceleration: 20}
spheres:
  panda_hand:
    - {centre: [0, 0, 0.03], radius: 0.1}
)";
  const Model model = LoadRobot(dir.Write("panda.yaml", yaml), {false});
  EXPECT_EQ(model.num_dofs(), 7);
  EXPECT_DOUBLE_EQ(model.held_joints[model.FindHeldJoint("panda_finger_joint1")].value, 0.03);
  EXPECT_DOUBLE_EQ(model.held_joints[model.FindHeldJoint("panda_finger_joint2")].value, 0.03);
  yaml = Replace(yaml, "panda_finger_joint1: 0.03", "panda_finger_joint2: 0.03");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadRobot(dir.Write("mimic.yaml", yaml), {false}), InputError, "mimic.yaml:",
                              "'panda_finger_joint2' is a mimic joint of 'panda_finger_joint1'");
}

}  // namespace
}  // namespace vigil::robot
