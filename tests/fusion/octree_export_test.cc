#include "fusion/octree_export.h"

#include <map>

#include <gtest/gtest.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include "fusion/monitor.h"
#include "perception/sensor_yaml.h"
#include "perception/simulator.h"
#include "robot/errors.h"
#include "robot/loader.h"
#include "tests/test_utils.h"

namespace vigil::fusion {
namespace {

class OctreeTest : public ::testing::Test {
 protected:
  // One noisy frame set of the work cell, monitored at 10 cm.
  static void SetUpTestSuite() {
    model_ = new robot::Model(robot::LoadRobot(VIGIL_DEFAULT_ROBOT));
    rig_ = new perception::SensorRig(perception::LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", *model_));
    const perception::World world = perception::LoadWorld(VIGIL_DATA_DIR "/worlds/cell.yaml");
    const raycast::Device device;
    raycast::RobotScene robot(device, *model_);
    perception::WorldScene scene(device, world);
    scene.SetTime(6.0);
    robot::Data data(*model_);
    robot::ForwardKinematics(*model_, data, model_->home);
    robot.Update(data);
    frames_ = new std::vector<perception::DepthFrame>();
    origins_ = new std::vector<Eigen::Vector3d>();
    for (int s = 0; s < static_cast<int>(rig_->sensors.size()); ++s) {
      const Eigen::Isometry3d X_WS = perception::SensorPose(rig_->sensors[s], data);
      frames_->push_back(perception::SimulateFrame(*rig_, s, X_WS, scene, robot, 6.0, 9).frame);
      origins_->push_back(X_WS.translation());
    }
    MonitorOptions options;
    options.obstacle_points = true;  // fed to OctoMap below
    Monitor monitor(*model_, *rig_, robot, options);
    result_ = new MonitorResult();
    monitor.Step(*frames_, model_->home, 6.0, *result_);
  }
  static void TearDownTestSuite() {
    delete result_;
    delete origins_;
    delete frames_;
    delete rig_;
    delete model_;
  }
  inline static robot::Model* model_ = nullptr;
  inline static perception::SensorRig* rig_ = nullptr;
  inline static std::vector<perception::DepthFrame>* frames_ = nullptr;
  inline static std::vector<Eigen::Vector3d>* origins_ = nullptr;
  inline static MonitorResult* result_ = nullptr;
};

// OctoMap's own insertPointCloud on the same obstacle returns: every cell it
// marks occupied, Vigil calls obstacle.
TEST_F(OctreeTest, EveryCellOctoMapMarksOccupiedIsObstacle) {
  const ObstacleMap& map = result_->map;
  octomap::OcTree tree(map.grid.resolution_m);
  for (size_t s = 0; s < result_->labelled.size(); ++s) {
    octomap::Pointcloud cloud;
    ASSERT_FALSE(result_->labelled[s].obstacle_points_W.empty());
    const Eigen::Vector3d& o = (*origins_)[s];
    const perception::Sensor& sensor = rig_->sensors[s];
    const perception::LabelledFrame& labelled = result_->labelled[s];
    // The rig's floor plane z = 0: a return within 5 σ of it along its ray,
    // projected on the vertical, is floor, and so is a lone non-floor return
    // between two floor returns in its row (sensor_volume.cc). Both are fed
    // the same obstacles.
    std::map<int, bool> floor;  // obstacle ray → floor return
    for (size_t k = 0; k < labelled.obstacle_points_W.size(); ++k) {
      const Eigen::Vector3f& p = labelled.obstacle_points_W[k];
      const double value = (*frames_)[s].values[labelled.obstacle_rays[k]];
      floor[labelled.obstacle_rays[k]] = p.z() < 5 * sensor.noise.Sigma(value) * std::abs(p.z() - o.z()) / value;
    }
    const auto floor_return = [&](int ray) {
      const auto it = floor.find(ray);
      return it != floor.end() && it->second;
    };
    for (size_t k = 0; k < labelled.obstacle_points_W.size(); ++k) {
      const int ray = labelled.obstacle_rays[k];
      const int u = ray % sensor.width();
      const bool lone = u > 0 && u + 1 < sensor.width() && floor_return(ray - 1) && floor_return(ray + 1);
      if (floor_return(ray) || lone) continue;
      const Eigen::Vector3f& p = labelled.obstacle_points_W[k];
      cloud.push_back(p.x(), p.y(), p.z());
    }
    tree.insertPointCloud(cloud, octomap::point3d(o.x(), o.y(), o.z()), rig_->sensors[s].max_range);
  }
  long checked = 0;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (!tree.isNodeOccupied(*it) || it.getSize() > map.grid.resolution_m * 1.01) continue;
    const octomap::point3d p = it.getCoordinate();
    const int i = map.grid.Coordinate(p.x(), 0), j = map.grid.Coordinate(p.y(), 1), k = map.grid.Coordinate(p.z(), 2);
    if (!map.grid.Contains(i, j, k)) continue;
    const std::int64_t c = map.grid.Index(i, j, k);
    if (map.states[c] == CellState::kOutside) continue;
    ++checked;
    // The same cell: the grid is aligned to OctoMap's keys.
    ASSERT_LT((map.grid.Centre(c) - Eigen::Vector3d(p.x(), p.y(), p.z())).norm(), 1e-4);
    ASSERT_EQ(map.states[c], CellState::kObstacle) << "at " << p;
  }
  EXPECT_GT(checked, 500);  // 911 when floor returns were left out (1569 with them)
}

TEST_F(OctreeTest, WritesFilesOctovisOpens) {
  const testing::TempDir dir;
  const ObstacleMap& map = result_->map;
  WriteOctree(map, dir / "map.ot");
  WriteOctree(map, dir / "map.bt");
  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read((dir / "map.ot").string()));
  auto* color = dynamic_cast<octomap::ColorOcTree*>(read.get());
  ASSERT_NE(color, nullptr);
  octomap::OcTree bt(0.1);
  ASSERT_TRUE(bt.readBinary((dir / "map.bt").string()));
  long occupied_ot = 0, occupied_bt = 0, red = 0;
  for (auto it = color->begin_leafs(); it != color->end_leafs(); ++it) {
    if (!color->isNodeOccupied(*it)) continue;
    occupied_ot += static_cast<long>(std::lround(std::pow(it.getSize() / 0.1, 3)));
    red += it->getColor().r == 220;
  }
  for (auto it = bt.begin_leafs(); it != bt.end_leafs(); ++it) {
    if (bt.isNodeOccupied(*it)) occupied_bt += static_cast<long>(std::lround(std::pow(it.getSize() / 0.1, 3)));
  }
  EXPECT_EQ(occupied_ot, map.Count(CellState::kObstacle));
  EXPECT_EQ(occupied_bt, map.Count(CellState::kObstacle));
  EXPECT_GT(red, 0);
  VIGIL_EXPECT_THROWS_MESSAGE(WriteOctree(map, dir / "map.ply"), InputError, "map.ply", ".ot");
  VIGIL_EXPECT_THROWS_MESSAGE(WriteOctree(map, "/nonexistent/dir/map.bt"), InputError, "cannot write");
}

// A map whose cells lie beyond OctoMap's key range (±32768 cells: ±3.3 km
// at 0.1 m; the robot's base 5 km out puts its grid there) is one clear
// error. Mutation: dropping the null-node check in Fill dereferences the
// null that updateNode returns (SIGSEGV).
TEST_F(OctreeTest, CellsBeyondTheKeyRangeAreAnError) {
  ObstacleMap far = result_->map;
  far.grid.origin_W.x() += 5000.0;
  const testing::TempDir dir;
  VIGIL_EXPECT_THROWS_MESSAGE(WriteOctree(far, dir / "far.ot"), InputError, "OctoMap's key range", "joint state");
}

}  // namespace
}  // namespace vigil::fusion
