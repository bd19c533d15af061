#include "perception/self_filter.h"

#include <random>

#include <gtest/gtest.h>

#include "perception/ray_tiles.h"
#include "perception/sensor_yaml.h"
#include "perception/simulator.h"
#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::perception {
namespace {

// The default robot, rig and work cell, rendered with noise at several
// configurations and times, with ground truth from the render.
class SelfFilterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new robot::Model(robot::LoadRobot(VIGIL_DEFAULT_ROBOT));
    rig_ = new SensorRig(LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", *model_));
    world_ = new World(LoadWorld(VIGIL_DATA_DIR "/worlds/cell.yaml"));
  }
  static void TearDownTestSuite() {
    delete world_;
    delete rig_;
    delete model_;
  }

  SelfFilterTest() : robot_(device_, *model_), scene_(device_, *world_), data_(*model_) {}

  // Moves the robot to q and the world to t.
  void SetState(const Eigen::VectorXd& q, double t) {
    robot::ForwardKinematics(*model_, data_, q);
    robot_.Update(data_);
    scene_.SetTime(t);
  }

  inline static robot::Model* model_ = nullptr;
  inline static SensorRig* rig_ = nullptr;
  inline static World* world_ = nullptr;
  raycast::Device device_;
  raycast::RobotScene robot_;
  WorldScene scene_;
  robot::Data data_;
};

// The bar: >= 99.5% of robot pixels labelled robot, < 0.1% of
// obstacle pixels labelled robot. A pixel counts when the sensor returned
// a value (a dropout cannot be labelled anything but no-return).
TEST_F(SelfFilterTest, LabelsMatchGroundTruthOnNoisyFrames) {
  const SelfFilter filter(*model_, *rig_);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  long robot_pixels = 0, robot_as_robot = 0, obstacle_pixels = 0, obstacle_as_robot = 0;
  int frames = 0;
  LabelledFrame out;
  for (int trial = 0; trial < 12; ++trial) {
    Eigen::VectorXd q = model_->home;
    q[0] = 0.3 * unit(rng);
    q[1] = 0.3 * unit(rng);
    q[2] = 0.5 * unit(rng);
    for (int d = 3; d < model_->num_dofs(); ++d) q[d] += 0.8 * unit(rng);
    const double t = 1.0 * trial;
    SetState(q, t);
    for (int s = 0; s < static_cast<int>(rig_->sensors.size()); ++s) {
      const Eigen::Isometry3d X_WS = SensorPose(rig_->sensors[s], data_);
      const SimulatedFrame sim = SimulateFrame(*rig_, s, X_WS, scene_, robot_, t, trial);
      filter.Apply(sim.frame, X_WS, robot_, data_, out);
      ++frames;
      for (int i = 0; i < sim.frame.num_rays(); ++i) {
        if (!rig_->sensors[s].IsReturn(sim.frame.values[i])) continue;
        const bool labelled_robot = out.labels[i] == PixelLabel::kRobot;
        if (sim.truth[i] == kTruthRobot) {
          ++robot_pixels;
          robot_as_robot += labelled_robot;
        } else if (sim.truth[i] >= 0) {
          ++obstacle_pixels;
          obstacle_as_robot += labelled_robot;
        }
      }
    }
  }
  EXPECT_EQ(frames, 48);
  ASSERT_GT(robot_pixels, 50000);
  ASSERT_GT(obstacle_pixels, 1000000);
  EXPECT_GE(static_cast<double>(robot_as_robot) / robot_pixels, 0.995)
      << robot_as_robot << " of " << robot_pixels;
  EXPECT_LT(static_cast<double>(obstacle_as_robot) / obstacle_pixels, 0.001)
      << obstacle_as_robot << " of " << obstacle_pixels;
}

// Culling must never drop a ray that meets the robot.
TEST_F(SelfFilterTest, RobotTilesCoverEveryRobotRay) {
  const SelfFilter filter(*model_, *rig_);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  long robot_rays = 0;
  for (int trial = 0; trial < 8; ++trial) {
    Eigen::VectorXd q = model_->home;
    for (int d = 3; d < model_->num_dofs(); ++d) q[d] += 1.2 * unit(rng);
    SetState(q, 0.0);
    for (int s = 0; s < 2; ++s) {  // the cameras
      const Eigen::Isometry3d X_WS = SensorPose(rig_->sensors[s], data_);
      SimulationOptions noiseless;
      noiseless.noise = false;
      const SimulatedFrame sim = SimulateFrame(*rig_, s, X_WS, scene_, robot_, 0.0, 0, noiseless);
      const std::vector<std::uint8_t> tiles = filter.RobotTiles(s, X_WS, robot_, data_);
      const RayTiles tiling(rig_->sensors[s]);
      int marked = 0;
      for (auto m : tiles) marked += m;
      EXPECT_LT(marked, tiling.num_tiles());  // it does cull something
      for (int i = 0; i < sim.frame.num_rays(); ++i) {
        if (sim.truth[i] != kTruthRobot) continue;
        ++robot_rays;
        const int u = i % sim.frame.width, v = i / sim.frame.width;
        ASSERT_TRUE(tiles[tiling.TileOfPixel(u, v)]) << "pixel " << u << "," << v;
      }
    }
  }
  EXPECT_GT(robot_rays, 10000);
}

TEST_F(SelfFilterTest, ReturnsBehindTheRobotAreRobotShadow) {
  const SelfFilter filter(*model_, *rig_);
  SetState(model_->home, 0.0);
  const int s = 0;
  const Eigen::Isometry3d X_WS = SensorPose(rig_->sensors[s], data_);
  SimulationOptions noiseless;
  noiseless.noise = false;
  SimulatedFrame sim = SimulateFrame(*rig_, s, X_WS, scene_, robot_, 0.0, 0, noiseless);
  // Push every robot return 0.3 m behind the robot's surface.
  int moved = 0;
  for (int i = 0; i < sim.frame.num_rays(); ++i) {
    if (sim.truth[i] == kTruthRobot && std::isfinite(sim.frame.values[i]) && sim.frame.values[i] < 4.5f) {
      sim.frame.values[i] += 0.3f;
      ++moved;
    }
  }
  ASSERT_GT(moved, 1000);
  LabelledFrame out;
  filter.Apply(sim.frame, X_WS, robot_, data_, out);
  int shadow = 0;
  for (int i = 0; i < sim.frame.num_rays(); ++i) {
    if (sim.truth[i] != kTruthRobot || !std::isfinite(sim.true_values[i]) || sim.true_values[i] >= 4.5f) continue;
    shadow += out.labels[i] == PixelLabel::kRobotShadow;
    EXPECT_NEAR(out.robot_values[i], sim.true_values[i], 1e-3f);
  }
  EXPECT_EQ(shadow, moved);
  EXPECT_EQ(out.Count(PixelLabel::kRobot), 0);
}

TEST_F(SelfFilterTest, ObstaclePointsAreTheReturnsInTheWorldFrame) {
  const SelfFilter filter(*model_, *rig_);
  SetState(model_->home, 6.0);
  for (int s = 0; s < static_cast<int>(rig_->sensors.size()); ++s) {
    const Sensor& sensor = rig_->sensors[s];
    const Eigen::Isometry3d X_WS = SensorPose(sensor, data_);
    const SimulatedFrame sim = SimulateFrame(*rig_, s, X_WS, scene_, robot_, 6.0, 1);
    LabelledFrame out;
    filter.Apply(sim.frame, X_WS, robot_, data_, out);
    ASSERT_EQ(out.obstacle_points_W.size(), static_cast<size_t>(out.Count(PixelLabel::kObstacle)));
    ASSERT_EQ(out.obstacle_rays.size(), out.obstacle_points_W.size());
    for (size_t k = 0; k < out.obstacle_rays.size(); k += 97) {
      const int i = out.obstacle_rays[k];
      EXPECT_EQ(out.labels[i], PixelLabel::kObstacle);
      const Eigen::Vector3d expected = X_WS * (sim.frame.values[i] * sensor.RayDirection(i));
      EXPECT_LT((out.obstacle_points_W[k].cast<double>() - expected).norm(), 1e-4);
    }
  }
}

TEST_F(SelfFilterTest, FrameOfTheWrongSizeIsAnInputError) {
  const SelfFilter filter(*model_, *rig_);
  SetState(model_->home, 0.0);
  DepthFrame frame;
  frame.sensor = 0;
  frame.width = 320;
  frame.height = 240;
  frame.values.assign(320 * 240, 1.0f);
  LabelledFrame out;
  EXPECT_THROW(filter.Apply(frame, Eigen::Isometry3d::Identity(), robot_, data_, out), InputError);
  frame.sensor = 9;
  EXPECT_THROW(filter.Apply(frame, Eigen::Isometry3d::Identity(), robot_, data_, out), InputError);
  SelfFilterOptions bad;
  bad.link_padding_m["gripper"] = 0.01;
  EXPECT_THROW(SelfFilter(*model_, *rig_, bad), InputError);
}

}  // namespace
}  // namespace vigil::perception
