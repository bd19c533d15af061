#include "perception/simulator.h"

#include <cmath>

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/test_utils.h"

namespace vigil::perception {
namespace {

// A camera 2 m above a floor, looking straight down, and a laser 0.5 m in
// front of a wall; no robot in sight (a robot with no meshes).
class SimulatorTest : public ::testing::Test {
 protected:
  SimulatorTest() : robot_model_(EmptyRobot()), robot_(device_, robot_model_) {
    world_.objects.push_back({});
    world_.objects.back().name = "floor";
    world_.objects.back().kind = WorldObject::Kind::kPlane;
    WorldObject wall;
    wall.name = "wall";
    wall.kind = WorldObject::Kind::kBox;
    wall.size << 0.1, 30, 5;
    wall.X_WO.translation() << 10.55, 0, 2.5;
    world_.objects.push_back(wall);
    scene_ = std::make_unique<WorldScene>(device_, world_);

    Sensor camera;
    camera.name = "down";
    camera.type = SensorType::kDepthCamera;
    camera.camera = {64, 48, 50, 50, 31.5, 23.5, 0.001};
    camera.min_range = 0.3;
    camera.max_range = 5;
    camera.noise = {0.0012, 0.0019, 0.4, 0.0};
    rig_.sensors.push_back(camera);
    Sensor laser;
    laser.name = "laser";
    laser.type = SensorType::kLaserScanner;
    laser.scan = {-0.5, 0.5, 0.01};
    laser.min_range = 0.05;
    laser.max_range = 20;
    laser.noise = {0.01, 0, 0, 0};
    rig_.sensors.push_back(laser);
  }

  static robot::Model EmptyRobot() {
    testing::TempDir dir;
    robot::UrdfRobotOptions options;
    options.end_effector = "a";
    return robot::LoadUrdfRobot(dir.Write("r.urdf", "<robot name=\"r\"><link name=\"a\"/></robot>"), options);
  }

  Eigen::Isometry3d DownCamera() const {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() << 0, 0, 2;
    X.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();  // z down
    return X;
  }
  Eigen::Isometry3d Laser() const {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() << 0, 0, 0.2;
    return X;
  }

  raycast::Device device_;
  robot::Model robot_model_;
  raycast::RobotScene robot_;
  World world_;
  std::unique_ptr<WorldScene> scene_;
  SensorRig rig_;
};

TEST_F(SimulatorTest, NoiseFreeDepthAndRangeAreExact) {
  SimulationOptions options;
  options.noise = false;
  const SimulatedFrame cam = SimulateFrame(rig_, 0, DownCamera(), *scene_, robot_, 1.5, 0, options);
  EXPECT_EQ(cam.frame.sensor, 0);
  EXPECT_EQ(cam.frame.stamp_s, 1.5);
  ASSERT_EQ(cam.frame.num_rays(), 64 * 48);
  for (int i = 0; i < cam.frame.num_rays(); ++i) {
    EXPECT_NEAR(cam.frame.values[i], 2.0f, 1e-4f);  // depth, not range: every pixel reads 2 m
    EXPECT_EQ(cam.truth[i], 0);
  }
  const SimulatedFrame scan = SimulateFrame(rig_, 1, Laser(), *scene_, robot_, 1.5, 0, options);
  ASSERT_EQ(scan.frame.num_rays(), 101);
  for (int i = 0; i < 101; ++i) {
    const double angle = -0.5 + 0.01 * i;
    EXPECT_NEAR(scan.frame.values[i], 10.5 / std::cos(angle), 1e-4) << i;
    EXPECT_EQ(scan.truth[i], 1);
  }
}

TEST_F(SimulatorTest, NoiseMatchesTheModelAndIsSeeded) {
  Sensor& camera = rig_.sensors[0];
  camera.camera = {320, 240, 250, 250, 159.5, 119.5, 0.001};
  camera.noise.dropout = 0.05;
  SimulationOptions options;
  options.seed = 42;
  const SimulatedFrame a = SimulateFrame(rig_, 0, DownCamera(), *scene_, robot_, 0, 7, options);
  const SimulatedFrame b = SimulateFrame(rig_, 0, DownCamera(), *scene_, robot_, 0, 7, options);
  EXPECT_EQ(std::memcmp(a.frame.values.data(), b.frame.values.data(), a.frame.values.size() * 4), 0);
  const SimulatedFrame c = SimulateFrame(rig_, 0, DownCamera(), *scene_, robot_, 0, 8, options);
  EXPECT_NE(std::memcmp(a.frame.values.data(), c.frame.values.data(), a.frame.values.size() * 4), 0);

  double sum = 0, sum2 = 0;
  int returns = 0;
  for (float v : a.frame.values) {
    if (std::isnan(v)) continue;
    ++returns;
    sum += v - 2.0;
    sum2 += (v - 2.0) * (v - 2.0);
  }
  const int n = a.frame.num_rays();
  EXPECT_NEAR(1.0 - static_cast<double>(returns) / n, 0.05, 0.01);  // dropouts
  const double sigma = 0.0012 + 0.0019 * 1.6 * 1.6;                   // at 2 m
  EXPECT_NEAR(sum / returns, 0.0, 4 * sigma / std::sqrt(returns));
  EXPECT_NEAR(std::sqrt(sum2 / returns), sigma, 0.05 * sigma);
}

}  // namespace
}  // namespace vigil::perception
