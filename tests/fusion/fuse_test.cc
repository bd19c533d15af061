#include "fusion/fuse.h"

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/test_utils.h"

namespace vigil::fusion {
namespace {

// A robot far away from the cells under test, with a huge speed bound so
// that the close range covers the grid.
class FuseTest : public ::testing::Test {
 protected:
  FuseTest()
      : model_(Model()),
        grid_(kernels::VoxelGrid::Centred({0, 0, 0.5}, {0.4, 0.1, 0.1}, 0.1)),
        reach_(model_, grid_),
        data_(model_) {
    robot::ForwardKinematics(model_, data_, Eigen::VectorXd::Zero(model_.num_dofs()));
    robot::ComputeSphereCentres(model_, data_);
    reach_.Update(data_);
  }
  static robot::Model Model() {
    testing::TempDir dir;
    robot::UrdfRobotOptions options;
    options.end_effector = "ball";
    // One sphere at z = 0.5, 10 m away, on a fast prismatic joint.
    return robot::LoadUrdfRobot(
        dir.Write("r.urdf", R"(<robot name="r"><link name="root"/>
          <joint name="slide" type="prismatic"><parent link="root"/><child link="ball"/>
            <origin xyz="10 0 0.5"/><axis xyz="1 0 0"/><limit lower="-20" upper="20" velocity="1000" effort="1"/></joint>
          <link name="ball"><collision><geometry><sphere radius="0.05"/></geometry></collision></link></robot>)"),
        options);
  }
  SensorVolume Volume(int sensor, double stamp, std::vector<CellClass> cells) {
    return {sensor, stamp, std::move(cells)};
  }

  robot::Model model_;
  kernels::VoxelGrid grid_;
  ReachabilityGrid reach_;
  robot::Data data_;
};

// The paper's Fig. 1: sensor 1 sees an obstacle in cell A and is occluded
// behind it in B and C; sensor 2 sees B free and is itself occluded in C.
// Fused: A and C are obstacle, B is free, D (seen by neither) is unknown.
TEST_F(FuseTest, PaperFigure1TwoSensorCase) {
  using C = CellClass;
  ASSERT_EQ(grid_.num_cells(), 4);
  const std::vector<SensorVolume> volumes = {
      Volume(0, 1.0, {C::kOccupied, C::kOccludedByObstacle, C::kOccludedByObstacle, C::kUnseen}),
      Volume(1, 1.0, {C::kUnseen, C::kFree, C::kOccludedByObstacle, C::kUnseen})};
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 1.0, FusionOptions{}, map);
  EXPECT_EQ(map.states, (std::vector<CellState>{CellState::kObstacle, CellState::kFree,
                                                CellState::kObstacle, CellState::kUnknown}));
  EXPECT_EQ(map.occupied, (std::vector<std::uint8_t>{1, 0, 0, 0}));
  EXPECT_EQ(map.Count(CellState::kObstacle), 2);
}

TEST_F(FuseTest, RobotOcclusionNeverClearsAndOnlyOptionallyBlocks) {
  using C = CellClass;
  const std::vector<SensorVolume> volumes = {
      Volume(0, 1.0, {C::kOccludedByObstacle, C::kOccludedByRobot, C::kOccludedByRobot, C::kUnseen}),
      Volume(1, 1.0, {C::kOccludedByRobot, C::kUnseen, C::kFree, C::kUnseen})};
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 1.0, FusionOptions{}, map);
  // Cell 0: robot occlusion by sensor 1 does not clear sensor 0's occlusion.
  EXPECT_EQ(map.states[0], CellState::kObstacle);
  // Cell 1: robot-occluded alone is no obstacle by default...
  EXPECT_EQ(map.states[1], CellState::kUnknown);
  EXPECT_EQ(map.states[2], CellState::kFree);
  FusionOptions strict;
  strict.robot_occluded_is_obstacle = true;
  Fuse(volumes, reach_, model_, data_, 1.0, strict, map);
  EXPECT_EQ(map.states[1], CellState::kObstacle);  // ... but is with the option,
  EXPECT_EQ(map.states[2], CellState::kFree);      // unless another sensor sees it free.
  EXPECT_EQ(map.states[3], CellState::kUnknown);
  strict.unseen_is_obstacle = true;
  Fuse(volumes, reach_, model_, data_, 1.0, strict, map);
  EXPECT_EQ(map.states[3], CellState::kObstacle);
}

TEST_F(FuseTest, StaleSensorsStopGuaranteeingFreeSpace) {
  using C = CellClass;
  const std::vector<SensorVolume> volumes = {
      Volume(0, 2.0, {C::kOccludedByObstacle, C::kOccludedByObstacle, C::kUnseen, C::kUnseen}),
      Volume(1, 1.0, {C::kFree, C::kOccupied, C::kFree, C::kUnseen})};  // 1 s old at t = 2
  FusionOptions options;
  options.max_age_s = 0.5;
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 2.0, options, map);
  EXPECT_EQ(map.states[0], CellState::kObstacle);  // the stale free no longer clears
  EXPECT_EQ(map.states[1], CellState::kObstacle);  // stale obstacles still count
  EXPECT_EQ(map.states[2], CellState::kUnknown);
  options.max_age_s = 2.0;
  Fuse(volumes, reach_, model_, data_, 2.0, options, map);
  EXPECT_EQ(map.states[0], CellState::kFree);
}

TEST_F(FuseTest, OnlyTheCloseRangeIsMonitored) {
  using C = CellClass;
  const std::vector<SensorVolume> volumes = {Volume(0, 1.0, std::vector<C>(4, C::kOccupied))};
  FusionOptions options;
  options.close_range_s = 1e-6;  // nothing is reachable that fast
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 1.0, options, map);
  EXPECT_EQ(map.Count(CellState::kOutside), 4);
  EXPECT_EQ(CloseRangeMask(reach_, 1e-6), std::vector<std::uint8_t>(4, 0));
  EXPECT_EQ(CloseRangeMask(reach_, 100.0), std::vector<std::uint8_t>(4, 1));
}

}  // namespace
}  // namespace vigil::fusion
