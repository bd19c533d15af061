#include "perception/sensor.h"

#include <cmath>

#include <gtest/gtest.h>

#include "perception/sensor_yaml.h"
#include "robot/errors.h"
#include "robot/loader.h"
#include "tests/default_robot.h"
#include "tests/test_utils.h"

namespace vigil::perception {
namespace {

using testing::Replace;

Sensor Camera() {
  Sensor s;
  s.type = SensorType::kDepthCamera;
  s.camera = {640, 480, 525, 525, 319.5, 239.5, 0.001};
  s.min_range = 0.5;
  s.max_range = 4.0;
  return s;
}

Sensor Laser() {
  Sensor s;
  s.type = SensorType::kLaserScanner;
  s.scan = {-M_PI / 2, M_PI / 2, M_PI / 180};
  s.min_range = 0.1;
  s.max_range = 10.0;
  return s;
}

TEST(SensorTest, RayModelGivesDepthAndRange) {
  const Sensor camera = Camera();
  EXPECT_EQ(camera.num_rays(), 640 * 480);
  // Pixel (cx, cy) looks straight ahead; a value is then the depth z.
  const Eigen::Vector3d centre = camera.RayDirection(239 * 640 + 319);
  EXPECT_NEAR(centre.z(), 1.0, 1e-12);
  EXPECT_NEAR(centre.x(), -0.5 / 525, 1e-12);
  const Eigen::Vector3d corner = camera.RayDirection(0);
  EXPECT_NEAR(corner.x(), -319.5 / 525, 1e-12);
  EXPECT_NEAR(corner.y(), -239.5 / 525, 1e-12);

  const Sensor laser = Laser();
  EXPECT_EQ(laser.num_rays(), 181);
  EXPECT_EQ(laser.width(), 181);
  EXPECT_EQ(laser.height(), 1);
  EXPECT_LT((laser.RayDirection(0) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((laser.RayDirection(90) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_NEAR(laser.RayDirection(17).norm(), 1.0, 1e-12);

  EXPECT_TRUE(camera.IsReturn(2.0f));
  EXPECT_FALSE(camera.IsReturn(0.2f));
  EXPECT_FALSE(camera.IsReturn(4.5f));
  EXPECT_FALSE(camera.IsReturn(std::nanf("")));
  EXPECT_FALSE(camera.IsReturn(INFINITY));
}

TEST(SensorTest, CameraFieldOfView) {
  const Sensor camera = Camera();
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  X_WS.translation() << 1, 2, 3;
  const auto in = [&](double x, double y, double z) {
    return InFieldOfView(camera, X_WS, X_WS * Eigen::Vector3d(x, y, z));
  };
  EXPECT_TRUE(in(0, 0, 2));
  EXPECT_FALSE(in(0, 0, 0.4));   // too near
  EXPECT_FALSE(in(0, 0, 4.1));   // too far
  EXPECT_FALSE(in(0, 0, -2));    // behind
  // The image edge: u = 525 x / z + 319.5 must stay below 639.5.
  EXPECT_TRUE(in(2 * 319.9 / 525, 0, 2));
  EXPECT_FALSE(in(2 * 320.1 / 525, 0, 2));
  EXPECT_TRUE(in(0, -2 * 239.9 / 525, 2));
  EXPECT_FALSE(in(0, -2 * 240.1 / 525, 2));
}

TEST(SensorTest, LaserFieldOfViewIsItsScanPlane) {
  const Sensor laser = Laser();
  const Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  EXPECT_TRUE(InFieldOfView(laser, X_WS, {2, 0, 0}));
  EXPECT_TRUE(InFieldOfView(laser, X_WS, {2, 0, 0.04}, 0.05));
  EXPECT_FALSE(InFieldOfView(laser, X_WS, {2, 0, 0.06}, 0.05));  // off the plane
  EXPECT_FALSE(InFieldOfView(laser, X_WS, {-2, 0.1, 0}));         // behind: outside ±90°
  EXPECT_TRUE(InFieldOfView(laser, X_WS, {0.01, 2, 0}));
  EXPECT_FALSE(InFieldOfView(laser, X_WS, {0.05, 0, 0}));         // nearer than min_range
  EXPECT_FALSE(InFieldOfView(laser, X_WS, {11, 0, 0}));
}

TEST(SensorTest, BodyToOpticalLooksAlongBodyX) {
  const Eigen::Matrix3d R = BodyToOptical();
  EXPECT_LT((R * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-12);   // forward
  EXPECT_LT((R * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitY()).norm(), 1e-12);   // right
  EXPECT_LT((R * Eigen::Vector3d::UnitY() + Eigen::Vector3d::UnitZ()).norm(), 1e-12);   // down
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
}

class RigTest : public ::testing::Test {
 protected:
  RigTest() {
    model_ = testing::DefaultRobotWithoutMeshes();
  }
  SensorRig LoadText(const std::string& sensors) {
    return LoadSensorRig(dir_.Write("rig.yaml", "sensors:\n" + sensors), model_);
  }
  robot::Model model_;
  testing::TempDir dir_;
};

TEST_F(RigTest, DefaultRigIsTwoKinectsAndTwoScanners) {
  const SensorRig rig = LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", model_);
  ASSERT_EQ(rig.sensors.size(), 4u);
  EXPECT_EQ(rig.sensors[0].type, SensorType::kDepthCamera);
  EXPECT_EQ(rig.sensors[0].num_rays(), 640 * 480);
  EXPECT_EQ(rig.sensors[2].type, SensorType::kLaserScanner);
  EXPECT_EQ(rig.sensors[2].num_rays(), 541);
  EXPECT_EQ(rig.sensors[3].num_rays(), 541);
  EXPECT_EQ(rig.Find("laser_rear"), 3);
  EXPECT_EQ(rig.sensors[0].mount_link, model_.FindLink("base_link"));

  // Mounted on the base: the sensor moves with the base joints.
  robot::Data data(model_);
  Eigen::VectorXd q = model_.home;
  robot::ForwardKinematics(model_, data, q);
  const Eigen::Isometry3d before = SensorPose(rig.sensors[0], data);
  q[0] += 1.0;
  robot::ForwardKinematics(model_, data, q);
  const Eigen::Isometry3d after = SensorPose(rig.sensors[0], data);
  EXPECT_LT((after.translation() - before.translation() - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  // The camera looks forward and down: its optical z has +x and −z parts.
  const Eigen::Vector3d z = before.linear().col(2);
  EXPECT_GT(z.x(), 0.3);
  EXPECT_LT(z.z(), -0.3);
}

TEST_F(RigTest, BadSensorsNameTheFieldAndLine) {
  const std::string camera =
      "  - {name: cam, type: depth_camera, mount: base_link, width: 64, height: 48, fx: 50, fy: 50, "
      "cx: 31.5, cy: 23.5, min_range: 0.5, max_range: 4}\n";
  EXPECT_EQ(LoadText(camera).sensors.size(), 1u);
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "mount: base_link", "mount: mast")),
                              InputError, "rig.yaml:2:", "unknown link 'mast'");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "depth_camera", "sonar")), InputError,
                              "expected depth_camera or laser_scanner");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "min_range: 0.5", "min_range: -0.5")),
                              InputError, "min_range", "cannot be negative");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "max_range: 4", "max_range: 0.3")),
                              InputError, "max_range", "must exceed min_range");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "fx: 50", "fx: 50, focal: 3")), InputError,
                              "focal", "unknown key");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(camera + camera), InputError, "'cam' is used twice");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "width: 64", "width: -64")), InputError,
                              "width and height must be positive");
  // A camera's missing pixel proves nothing: free_to_max_range is refused.
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(camera, "max_range: 4", "max_range: 4, no_return: free_to_max_range")),
                              InputError, "no_return", "laser scanners only");
  const std::string laser =
      "  - {name: scan, type: laser_scanner, mount: base_link, angle_min: -1, angle_max: 1, angle_increment: 0.01, "
      "min_range: 0.05, max_range: 10}\n";
  EXPECT_EQ(LoadText(Replace(laser, "max_range: 10", "max_range: 10, no_return: free_to_max_range")).sensors[0].no_return,
            NoReturn::kFreeToMaxRange);
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(laser, "max_range: 10", "max_range: 10, no_return: sometimes")),
                              InputError, "no_return", "expected unknown or free_to_max_range");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadText(Replace(laser, "max_range: 10", "max_range: 10, beam_divergence: -0.1")),
                              InputError, "beam_divergence", "[0, 3)");
  VIGIL_EXPECT_THROWS_MESSAGE(LoadSensorRig(dir_.Write("floored.yaml", "floor: {height: 0}\nsensors:\n" + laser), model_),
                              InputError, "floor", "height");
}

}  // namespace
}  // namespace vigil::perception
