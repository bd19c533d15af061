#include "fusion/monitor.h"

#include <array>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "perception/frame_sync.h"
#include "perception/recording.h"
#include "perception/sensor_yaml.h"
#include "perception/simulator.h"
#include "robot/errors.h"
#include "robot/loader.h"
#include "perception/world_truth.h"
#include "tests/test_utils.h"

namespace vigil::fusion {
namespace {

// A person partly hidden behind a box from the robot's cameras.
constexpr const char* kHiddenWorld = R"(objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - {name: crate, box: {size: [0.4, 1.0, 1.1]}, xyz: [1.5, 0.4, 0.55]}
  - name: person
    human:
      path: [{t: 0, xy: [2.3, -1.2]}, {t: 6, xy: [2.3, 1.8]}]
)";

// A person between the robot and the cell camera, reaching towards the arm.
constexpr const char* kBetweenWorld = R"(objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - {name: wall, box: {size: [6.0, 0.1, 2.5]}, xyz: [1.0, -1.8, 1.25]}
  - name: person
    human:
      path: [{t: 0, xy: [1.7, 0.3]}, {t: 3, xy: [1.6, 0.0]}]
      reach: [{t: [1, 5], target: [0.9, 0.0, 1.1]}]
)";

struct Tally {
  long frames = 0, false_free = 0, true_obstacle = 0, reported_obstacle = 0, robot_pairs = 0, free = 0;
};

// Runs the monitoring over a world: every step a random arm pose near home,
// noisy frames from every sensor, then checks each cell that meets a real
// object: it must be obstacle (or robot), never free.
void RunScene(const robot::Model& model, const perception::SensorRig& rig,
              const perception::World& world, double t0, double t1, int steps, std::uint64_t seed,
              const MonitorOptions& options, Tally& tally) {
  const raycast::Device device;
  raycast::RobotScene robot(device, model);
  perception::WorldScene scene(device, world);
  Monitor monitor(model, rig, robot, options);
  MonitorResult result;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int step = 0; step < steps; ++step) {
    const double t = t0 + (t1 - t0) * step / std::max(1, steps - 1);
    Eigen::VectorXd q = model.home;
    for (int d = 3; d < model.num_dofs(); ++d) q[d] += 0.4 * unit(rng);
    scene.SetTime(t);
    robot::Data data(model);
    robot::ForwardKinematics(model, data, q);
    robot.Update(data);
    std::vector<perception::DepthFrame> frames(rig.sensors.size());
    for (int s = 0; s < static_cast<int>(rig.sensors.size()); ++s) {
      frames[s] = perception::SimulateFrame(rig, s, perception::SensorPose(rig.sensors[s], data), scene,
                                            robot, t, seed * 1000 + step)
                      .frame;
      ++tally.frames;
    }
    monitor.Step(frames, q, t, result);
    const kernels::VoxelGrid& grid = result.map.grid;
    tally.reported_obstacle += result.map.Count(CellState::kObstacle);
    tally.free += result.map.Count(CellState::kFree);
    const std::vector<std::uint8_t> truth = perception::TrueObstacleCells(grid, world, t);
    for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
      const CellState state = result.map.states[c];
      if (!truth[c] || state == CellState::kOutside) continue;
      ++tally.true_obstacle;
      if (state == CellState::kFree) {
        ++tally.false_free;
        ADD_FAILURE() << "false free: cell " << c << " at " << grid.Centre(c).transpose() << " at t = " << t;
      }
    }
    for (const SpherePair& p : result.pairs) tally.robot_pairs += p.obstacle >= 0;
  }
}

// A frame is filtered and placed with the joint state at its stamp: the
// cameras' frames were taken with the arm 0.3 rad further round on joints
// 1 and 2 than the joint state at the step (0.2 s at 1.5 rad/s). With
// their own joint states, the self-filter finds the arm where it was seen;
// with the step's (the landed rule: the latest joint state), it misses
// much of it, as on the real xArm7 recording (recall 0.86 → 0.35).
// Catches: Monitor::Step ignoring the frames' joint states.
TEST(MonitorTest, FramesAreFilteredAtTheirOwnJointState) {
  const robot::Model model = robot::LoadRobot(VIGIL_DEFAULT_ROBOT);
  const perception::SensorRig rig =
      perception::LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", model);
  const raycast::Device device;
  raycast::RobotScene robot(device, model);
  const testing::TempDir dir;
  const perception::World world =
      perception::LoadWorld(dir.Write("w.yaml", "objects:\n  - {name: floor, plane: {normal: [0, 0, 1]}}\n"));
  perception::WorldScene scene(device, world);
  Eigen::VectorXd q_then = model.home;
  q_then[4] += 0.6;  // iiwa_joint_2: the arm leans forward into the cameras' view
  Eigen::VectorXd q_now = q_then;
  q_now[3] += 0.3;
  q_now[4] += 0.3;
  robot::Data data(model);
  robot::ForwardKinematics(model, data, q_then);
  robot.Update(data);
  std::vector<perception::DepthFrame> frames(rig.sensors.size());
  std::vector<std::vector<std::int32_t>> truth(rig.sensors.size());
  for (int s = 0; s < static_cast<int>(rig.sensors.size()); ++s) {
    perception::SimulatedFrame sim =
        perception::SimulateFrame(rig, s, perception::SensorPose(rig.sensors[s], data), scene, robot, 1.0, 1);
    frames[s] = std::move(sim.frame);
    truth[s] = std::move(sim.truth);
  }
  Monitor monitor(model, rig, robot, MonitorOptions{});
  MonitorResult result;
  const auto recall = [&]() {
    long robot_rays = 0, found = 0;
    for (size_t s = 0; s < rig.sensors.size(); ++s) {
      for (size_t i = 0; i < truth[s].size(); ++i) {
        if (truth[s][i] != perception::kTruthRobot || std::isnan(frames[s].values[i])) continue;
        ++robot_rays;
        const perception::PixelLabel l = result.labelled[s].labels[i];
        found += l == perception::PixelLabel::kRobot || l == perception::PixelLabel::kRobotShadow;
      }
    }
    EXPECT_GT(robot_rays, 5000);
    return static_cast<double>(found) / std::max(1L, robot_rays);
  };
  const std::vector<Eigen::VectorXd> frame_q(rig.sensors.size(), q_then);
  monitor.Step(frames, q_now, 1.0, result, &frame_q);
  const double right = recall();
  for (size_t s = 0; s < rig.sensors.size(); ++s) {
    EXPECT_TRUE(result.labelled[s].X_WS.isApprox(perception::SensorPose(rig.sensors[s], data)));
  }
  monitor.Step(frames, q_now, 1.0, result);
  const double wrong = recall();
  EXPECT_GT(right, 0.95);
  EXPECT_LT(wrong, right - 0.2);
  std::printf("self-filter recall of the arm: %.3f with the frames' joint states, %.3f with the step's\n", right,
              wrong);
  // A frame joint state of the wrong size is an error, not a guess.
  const std::vector<Eigen::VectorXd> bad(rig.sensors.size(), Eigen::VectorXd::Zero(3));
  EXPECT_THROW(monitor.Step(frames, q_now, 1.0, result, &bad), InputError);
}

TEST(MonitorTest, NoFalseFreeCellsOverNoisyFramesOfSeveralScenes) {
  const robot::Model model = robot::LoadRobot(VIGIL_DEFAULT_ROBOT);
  perception::SensorRig rig = perception::LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", model);
  // A camera fixed in the cell, facing the robot from 3 m.
  const testing::TempDir dir;
  const perception::SensorRig cell = perception::LoadSensorRig(
      dir.Write("cell.yaml", "sensors:\n  - {name: cell_camera, type: depth_camera, mount: world, "
                             "xyz: [3.2, 0.0, 1.8], rpy: [0, 0.35, 3.14159], width: 640, height: 480, "
                             "fx: 525, fy: 525, cx: 319.5, cy: 239.5, min_range: 0.4, max_range: 5.0, "
                             "noise: {dropout: 0.01}}\n"),
      model);
  rig.sensors.push_back(cell.sensors[0]);

  MonitorOptions options;
  options.size_m << 6, 6, 2.4;
  Tally tally;
  RunScene(model, rig, perception::LoadWorld(VIGIL_DATA_DIR "/worlds/cell.yaml"), 0.0, 13.0, 14, 1, options, tally);
  RunScene(model, rig, perception::LoadWorld(dir.Write("hidden.yaml", kHiddenWorld)), 0.0, 6.0, 14, 2, options, tally);
  RunScene(model, rig, perception::LoadWorld(dir.Write("between.yaml", kBetweenWorld)), 0.0, 5.0, 14, 3, options, tally);
  EXPECT_GE(tally.frames, 200);
  EXPECT_EQ(tally.false_free, 0);
  EXPECT_GT(tally.true_obstacle, 10000);
  EXPECT_GE(tally.reported_obstacle, tally.true_obstacle / 2);
  EXPECT_GT(tally.robot_pairs, 0);
  // The sensors do clear space (133 826 free cells when written; more than
  // the obstacle cells before rays without a return and planar scans
  // stopped freeing any).
  EXPECT_GT(tally.free, tally.true_obstacle / 4);
  std::printf("frames %ld, true obstacle cells %ld, reported obstacle cells %ld, free cells %ld, false free %ld\n",
              tally.frames, tally.true_obstacle, tally.reported_obstacle, tally.free, tally.false_free);
}


// The controller's obstacle spheres are the flagged cells in index order,
// less the interior ones: a cell whose six neighbours and itself all carry
// kSphereNow (an obstacle may be in each now) adds no nearest pair. Checked
// against that rule cell by cell on the cell world at 5 cm (its unknown
// space makes large interior regions: 52 372 spheres, 541 882 interior
// cells left out). Fails if the listing dropped a boundary cell (without
// the +z neighbour in Monitor::Step's interior test: 51 634 spheres), kept
// an interior one, or took a sphere's times from another cell. (A
// branch-free rewrite of that listing was tried against it: the same
// spheres, 23% more instructions, not landed.)
TEST(MonitorTest, ObstacleSpheresAreTheFlaggedCellsLessTheInteriorOnes) {
  const robot::Model model = robot::LoadRobot(VIGIL_DEFAULT_ROBOT);
  const perception::SensorRig rig =
      perception::LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", model);
  const raycast::Device device;
  raycast::RobotScene robot(device, model);
  const perception::World world = perception::LoadWorld(VIGIL_DATA_DIR "/worlds/cell.yaml");
  perception::WorldScene scene(device, world);
  const double t = 6.0;
  scene.SetTime(t);
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot.Update(data);
  std::vector<perception::DepthFrame> frames(rig.sensors.size());
  for (int s = 0; s < static_cast<int>(rig.sensors.size()); ++s) {
    frames[s] = perception::SimulateFrame(rig, s, perception::SensorPose(rig.sensors[s], data), scene, robot, t, 1).frame;
  }
  MonitorOptions options;
  options.resolution_m = 0.05;
  Monitor monitor(model, rig, robot, options);
  MonitorResult result;
  monitor.Step(frames, model.home, t, result);
  const ObstacleMap& map = result.map;
  const kernels::VoxelGrid& grid = map.grid;
  const auto flag = [&](int i, int j, int k) { return map.sphere_flags[grid.Index(i, j, k)]; };
  std::vector<ObstacleSphere> expected;
  long interior = 0;
  for (int k = 0; k < grid.dims[2]; ++k) {
    for (int j = 0; j < grid.dims[1]; ++j) {
      for (int i = 0; i < grid.dims[0]; ++i) {
        if (!(flag(i, j, k) & ObstacleMap::kSphere)) continue;
        const bool inner = i > 0 && j > 0 && k > 0 && i + 1 < grid.dims[0] && j + 1 < grid.dims[1] && k + 1 < grid.dims[2];
        if (inner) {
          bool all_now = true;
          for (const auto& [di, dj, dk] : {std::array{0, 0, 0}, std::array{-1, 0, 0}, std::array{1, 0, 0},
                                           std::array{0, -1, 0}, std::array{0, 1, 0}, std::array{0, 0, -1},
                                           std::array{0, 0, 1}}) {
            all_now = all_now && (flag(i + di, j + dj, k + dk) & ObstacleMap::kSphereNow);
          }
          if (all_now) {
            ++interior;
            continue;
          }
        }
        expected.push_back({grid.Centre(i, j, k), monitor.reachability()->time(i, j, k),
                            map.arrival_s[grid.Index(i, j, k)]});
      }
    }
  }
  const std::vector<ObstacleSphere>& spheres = result.obstacle_spheres();
  std::printf("%zu spheres, %ld interior cells left out\n", spheres.size(), interior);
  EXPECT_GT(interior, 10000);  // the premise: large interior regions
  ASSERT_EQ(spheres.size(), expected.size());
  for (size_t n = 0; n < spheres.size(); ++n) {
    ASSERT_EQ(spheres[n].p_W, expected[n].p_W) << n;
    ASSERT_EQ(spheres[n].t_reach_s, expected[n].t_reach_s) << n;
    ASSERT_EQ(spheres[n].t_arrive_s, expected[n].t_arrive_s) << n;
  }
}

// The obstacle cells the monitor puts where the robot's own spheres are, on
// real frames (data/real/lbr_med7_zed2i: five ZED2i frames of a KUKA LBR
// Med 7 on a table, SAM2 robot masks as truth), each classified by the
// frame's obstacle returns inside it against the mask.
struct RobotCellSplit {
  long cells = 0;             // obstacle cells a robot sphere reaches, over the frames
  long robot_only = 0;        // held only by returns the mask calls robot: the robot itself
  long with_background = 0;   // with a return outside the mask: something real beside it
  long without_returns = 0;   // no return inside: occluded, or occupied by one within the noise margin
  std::vector<long> robot_only_per_frame;
};

RobotCellSplit SplitRobotCellsOnMed7(int edge_margin_px) {
  const std::string dir = VIGIL_DATA_DIR "/real/lbr_med7_zed2i";
  const robot::Model model = robot::LoadRobot(VIGIL_DATA_DIR "/robots/lbr_med7/lbr_med7.yaml");
  const auto reader = perception::OpenRecording(dir + "/recording", &model);
  const perception::SensorRig rig = reader->rig();
  EXPECT_EQ(rig.sensors.size(), 1u);
  const raycast::Device device;
  raycast::RobotScene scene(device, model);
  MonitorOptions options;
  options.obstacle_points = true;
  options.self_filter.edge_margin_px = edge_margin_px;
  Monitor monitor(model, rig, scene, options);
  std::vector<perception::DepthFrame> frames(1);
  std::vector<Eigen::VectorXd> frame_q(1);
  MonitorResult result;
  robot::Data data(model);
  RobotCellSplit split;
  int frame_index = 0;
  const auto process = [&](perception::DepthFrame frame, const Eigen::VectorXd& q) {
    const int index = frame_index++;
    frames[0] = std::move(frame);
    frame_q[0] = q;
    monitor.Step(frames, q, frames[0].stamp_s, result, &frame_q);
    const cv::Mat mask = cv::imread(dir + "/truth/mask_" + std::to_string(index) + ".png", cv::IMREAD_GRAYSCALE);
    const perception::LabelledFrame& labelled = result.labelled[0];
    ASSERT_EQ(mask.cols, labelled.width) << "mask " << index;
    ASSERT_EQ(mask.rows, labelled.height) << "mask " << index;
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    const kernels::VoxelGrid& grid = result.map.grid;
    // Per cell: its obstacle returns in the mask, and outside it.
    std::map<std::int64_t, std::pair<long, long>> returns;
    for (size_t p = 0; p < labelled.obstacle_points_W.size(); ++p) {
      const Eigen::Vector3f& x = labelled.obstacle_points_W[p];
      std::array<int, 3> ijk;
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        ijk[a] = grid.Coordinate(x[a], a);
        inside = inside && ijk[a] >= 0 && ijk[a] < grid.dims[a];
      }
      if (!inside) continue;
      const int ray = labelled.obstacle_rays[p];
      const bool robot = mask.at<std::uint8_t>(ray / labelled.width, ray % labelled.width) > 0;
      auto& [in_mask, outside_mask] = returns[grid.Index(ijk[0], ijk[1], ijk[2])];
      ++(robot ? in_mask : outside_mask);
    }
    long robot_only = 0;
    const std::vector<std::int64_t> cells = ObstacleCellsInRobotSpheres(result.map, model, data);
    for (const std::int64_t c : cells) {
      const auto it = returns.find(c);
      if (it == returns.end()) {
        ++split.without_returns;
      } else if (it->second.second == 0) {
        ++robot_only;
      } else {
        ++split.with_background;
      }
    }
    split.cells += static_cast<long>(cells.size());
    split.robot_only += robot_only;
    split.robot_only_per_frame.push_back(robot_only);
  };
  perception::FrameSync sync(model, reader->has_joint_states(), 0.5, process);
  perception::RecordedMessage message;
  while (reader->Next(message)) sync.Add(message);
  sync.Finish();
  EXPECT_EQ(frame_index, 5);
  return split;
}

// The issue's "no obstacle cell inside the robot's own spheres where
// nothing else is near", measured against the masks (the README's "Real
// edges"). Measured with the default edge test: 343 cells over the five
// frames (51-79 a frame), 46 held only by returns the mask calls robot
// (7-11 a frame: the robot reported as an obstacle, returns just outside
// the fitted spheres), 79 with returns of the table or other background,
// 218 without a return inside; without the edge test 454 cells, 75 robot
// only. Not the target (0 robot-only cells) yet: this pins what the edge
// test removes. Fails if the edge test stops relabelling (LabelEdges
// skipped: 75 robot-only cells), and if it took the table for the robot
// (no cell with background returns left).
TEST(MonitorOnRealFramesTest, TheEdgeTestRemovesRobotCellsAndKeepsTheTable) {
  const RobotCellSplit with_edges = SplitRobotCellsOnMed7(perception::SelfFilterOptions{}.edge_margin_px);
  const RobotCellSplit without = SplitRobotCellsOnMed7(0);
  std::printf("edge test on: %ld cells, %ld robot only, %ld with background returns, %ld without returns\n",
              with_edges.cells, with_edges.robot_only, with_edges.with_background, with_edges.without_returns);
  std::printf("edge test off: %ld cells, %ld robot only, %ld with background returns, %ld without returns\n",
              without.cells, without.robot_only, without.with_background, without.without_returns);
  ASSERT_EQ(with_edges.robot_only_per_frame.size(), 5u);
  EXPECT_GT(without.robot_only, 0);  // the premise: real edges leak
  EXPECT_LT(with_edges.robot_only, 0.75 * without.robot_only);
  EXPECT_LT(with_edges.cells, without.cells);
  EXPECT_GT(with_edges.with_background, 0.5 * without.with_background);  // the table stays
}

}  // namespace
}  // namespace vigil::fusion
