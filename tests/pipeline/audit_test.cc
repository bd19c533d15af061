#include "pipeline/audit.h"

#include <cstdio>
#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "perception/sensor_yaml.h"
#include "perception/world.h"
#include "robot/errors.h"
#include "robot/kinematics.h"
#include "robot/loader.h"
#include "tests/test_utils.h"

// The monitoring's safety claim attacked as a hostile tester would, with
// truth from the worlds' exact geometry (pipeline/audit.h): no cell that
// holds an obstacle is free (false_free_cells) and none inside the close
// range is hidden from the controller (invisible_obstacle_cells). Each test
// names the bug that makes it fail; each was seen failing with it put in.

namespace vigil::pipeline {
namespace {

class AuditTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new robot::Model(robot::LoadRobot(VIGIL_DEFAULT_ROBOT));
    rig_ = new perception::SensorRig(
        perception::LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", *model_));
  }
  static void TearDownTestSuite() {
    delete rig_;
    delete model_;
  }
  perception::World World(const std::string& objects) {
    return perception::LoadWorld(dir_.Write("world.yaml", "objects:\n  - {name: floor, plane: {normal: [0, 0, 1]}}\n" +
                                                              objects));
  }
  // A sensor's pose with the robot at home.
  Eigen::Isometry3d SensorAtHome(const std::string& name) const {
    robot::Data data(*model_);
    robot::ForwardKinematics(*model_, data, model_->home);
    return perception::SensorPose(rig_->sensors[rig_->Find(name)], data);
  }
  AuditResult Audit(const perception::World& world, AuditOptions options) const {
    if (options.monitor.floor_z_m == 0.0) options.monitor.floor_z_m = 0.1;  // as vigil sim
    const AuditResult r = RunAudit(*model_, *rig_, world, options);
    for (const Eigen::Vector3d& p : r.failures_W) ADD_FAILURE() << "failing cell at " << p.transpose();
    return r;
  }
  static std::string Xyz(const Eigen::Vector3d& p) {
    char text[96];
    std::snprintf(text, sizeof text, "[%.4f, %.4f, %.4f]", p.x(), p.y(), p.z());
    return text;
  }

  inline static robot::Model* model_ = nullptr;
  inline static perception::SensorRig* rig_ = nullptr;
  testing::TempDir dir_;
};

// A person in the camera's view, 1.5 m ahead and to the left of the robot.
constexpr const char* kPerson = "  - {name: person, human: {path: [{t: 0, xy: [1.6, 0.9]}]}}\n";

// (a) A covered camera proves nothing. kinect_left sees the person; covered
// (every ray without a return) or half covered, the person's cells must not
// be fused free by what the camera no longer sees, and stay visible to the
// controller. Catches: rays without a return freeing space to max_range
// (the landed code fused 156 of the person's 286 cells FREE).
TEST_F(AuditTest, ACoveredOrHalfCoveredCameraFreesNothingItCannotSee) {
  const perception::World world = World(kPerson);
  for (const double fraction : {1.0, 0.5, 0.3}) {
    SCOPED_TRACE("covered fraction " + std::to_string(fraction));
    AuditOptions options;
    options.steps = 3;
    options.blind["kinect_left"] = fraction;
    const AuditResult r = Audit(world, options);
    EXPECT_GT(r.true_obstacle_cells, 50);
    EXPECT_EQ(r.false_free_cells, 0);
    EXPECT_EQ(r.invisible_obstacle_cells, 0);
    // Covered whole or half, it is blinded; at 0.3 it still frees what it sees.
    const bool blinded =
        std::find(r.blinded_sensors.begin(), r.blinded_sensors.end(), "kinect_left") != r.blinded_sensors.end();
    EXPECT_EQ(blinded, fraction >= 0.5);
  }
}

// (b) A 0.25 m ball 0.33 m in front of kinect_left, inside its 0.4 m min
// range: the camera reports readings nearer than min_range. They block the
// ray: nothing behind the ball is free for that camera, and the ball's own
// cells are obstacles (occluded by the reading at the lens), even in a map
// that gives the controller only obstacle evidence. Catches: near readings
// treated as no return and freeing (the landed code: 11 of the ball's cells
// FREE), and dropping the min-range rule (a blocked ray as a plain no
// return: the ball is then only unknown, invisible to the evidence map).
TEST_F(AuditTest, AnObjectInsideAMinRangeBlocksTheRay) {
  const Eigen::Isometry3d X_WS = SensorAtHome("kinect_left");
  const Eigen::Vector3d ball = X_WS * Eigen::Vector3d(0, 0, 0.33);
  const perception::World world =
      World(std::string(kPerson) + "  - {name: ball, sphere: {radius: 0.125}, xyz: " + Xyz(ball) + "}\n");
  {
    AuditOptions options;
    options.steps = 3;
    const AuditResult r = Audit(world, options);
    EXPECT_GT(r.true_obstacle_cells, 50);
    EXPECT_EQ(r.false_free_cells, 0);
    EXPECT_EQ(r.invisible_obstacle_cells, 0);
  }
  // The ball alone, for a map of obstacle evidence only: its every cell must
  // carry some (the blocked readings occlude it from the lens on).
  AuditOptions options;
  options.steps = 3;
  options.monitor.fusion.spheres = fusion::ObstacleSpheres::kEvidence;
  const AuditResult r =
      Audit(World("  - {name: ball, sphere: {radius: 0.125}, xyz: " + Xyz(ball) + "}\n"), options);
  EXPECT_GT(r.true_obstacle_cells, 5);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// (c) A 0.5 × 0.5 × 0.13 m box under laser_front's scan plane (z = 0.176 m)
// beside the platform. Catches: a planar beam freeing whole 10 cm cells
// (the landed code fused 36 of the box's 72 cells FREE).
TEST_F(AuditTest, ALowBoxUnderALaserPlaneIsNeverFree) {
  // Walls all round return the beams that pass over the box (a scanner
  // with most beams silent would be blinded and free nothing anyway).
  const perception::World world = World(
      "  - {name: box, box: {size: [0.5, 0.5, 0.13]}, xyz: [1.0, 0.9, 0.065]}\n"
      "  - {name: front, box: {size: [0.1, 5.4, 1.0]}, xyz: [2.6, 0.0, 0.5]}\n"
      "  - {name: back, box: {size: [0.1, 5.4, 1.0]}, xyz: [-2.6, 0.0, 0.5]}\n"
      "  - {name: left, box: {size: [5.4, 0.1, 1.0]}, xyz: [0.0, 2.6, 0.5]}\n"
      "  - {name: right, box: {size: [5.4, 0.1, 1.0]}, xyz: [0.0, -2.6, 0.5]}\n");
  AuditOptions options;
  options.steps = 3;
  const AuditResult r = Audit(world, options);
  EXPECT_GT(r.true_obstacle_cells, 10);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// (d) kinect_right stops sending at 0.45 s while a person walks at 1.6 m/s
// into the space it last saw free, seen by no other sensor. Catches: free
// space that never expires (no decay: the field not re-based to the step's
// time) and a stale frame's free space kept at face value.
TEST_F(AuditTest, ASilentSensorsFreeSpaceExpiresBeforeAPersonCanArrive) {
  const perception::World world = World(
      "  - {name: person, human: {path: [{t: 0, xy: [3.6, -2.2]}, {t: 1.5, xy: [1.5, -0.9]}]}}\n");
  AuditOptions options;
  options.steps = 20;
  options.stale_after_s["kinect_right"] = 0.45;
  const AuditResult r = Audit(world, options);
  EXPECT_GT(r.true_obstacle_cells, 50);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// (e) A person standing in front of the arm, in the arm's shadow from both
// mast cameras. Catches: robot-occluded space taken as free (the landed
// fusion made it "unknown" and gave the controller no sphere for it).
TEST_F(AuditTest, APersonInTheRobotsShadowIsVisible) {
  const perception::World world = World("  - {name: person, human: {path: [{t: 0, xy: [1.05, 0.0]}]}}\n");
  AuditOptions options;
  options.steps = 3;
  const AuditResult r = Audit(world, options);
  EXPECT_GT(r.true_obstacle_cells, 50);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// (f) The platform drives at 1 m/s and turns at 1 rad/s; every frame is
// 40 ms older than the joint state, and is placed with the joint state at
// its stamp. (Placed with the step's joint state instead, this world shows
// no false-free cell either: an old frame's free space is eroded by
// v_h·age, which covers the platform's own motion. The stamp rule's
// mutation check is MonitorTest.FramesAreFilteredAtTheirOwnJointState.)
TEST_F(AuditTest, FramesArePlacedWithTheJointStateAtTheirStamp) {
  const perception::World world = World(
      std::string(kPerson) + "  - {name: crate, box: {size: [0.4, 0.4, 1.0]}, xyz: [2.4, -0.6, 0.5]}\n"
                             "  - {name: pillar, capsule: {p0: [0, 0, 0], p1: [0, 0, 2.0], radius: 0.1}, "
                             "xyz: [1.2, 2.0, 0]}\n");
  AuditOptions options;
  options.steps = 12;
  options.base_velocity_mps << 1.0, 0.0;
  options.base_yaw_rate_rps = 1.0;
  options.latency_s = 0.04;
  const AuditResult r = Audit(world, options);
  EXPECT_GT(r.true_obstacle_cells, 50);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// (g) Only the floor: its returns, noisy upwards, are floor, not obstacles
// (the landed code filled the grid's bottom layer: 1 788 obstacle cells in
// a world of floor and a ball). The grid starts at the floor here, so the
// bottom layer holds the floor's returns. Catches: dropping the rig's
// floor plane or its noise margin.
TEST_F(AuditTest, AWorldOfOnlyTheFloorHasNoObstacleCells) {
  AuditOptions options;
  options.steps = 3;
  options.monitor.floor_z_m = 1e-9;  // the grid's lowest face on the floor
  const AuditResult r = Audit(World(""), options);
  EXPECT_EQ(r.reported_obstacle_cells, 0);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// (h) A person walking in from outside the 6 × 6 m grid at 1.6 m/s.
// (A field whose grid sides are no source of obstacles fails the fusion
// tests' ArrivalTimeIsTheWalkFromTheNearestUnprovenCell; here the cameras
// keep the person in view as it enters.)
TEST_F(AuditTest, APersonWalkingInFromOutsideTheGrid) {
  const perception::World world =
      World("  - {name: person, human: {path: [{t: 0, xy: [4.5, 1.2]}, {t: 2.0, xy: [1.3, 1.2]}]}}\n");
  AuditOptions options;
  options.steps = 20;
  const AuditResult r = Audit(world, options);
  EXPECT_GT(r.true_obstacle_cells, 50);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_EQ(r.invisible_obstacle_cells, 0);
}

// The map without unknown space (ObstacleSpheres::kEvidence, the paper's
// Fig. 1 map) does hide the shadowed person: what the audit is for.
TEST_F(AuditTest, TheEvidenceOnlyMapHidesTheShadowedPerson) {
  const perception::World world = World("  - {name: person, human: {path: [{t: 0, xy: [1.05, 0.0]}]}}\n");
  AuditOptions options;
  options.steps = 2;
  options.monitor.fusion.spheres = fusion::ObstacleSpheres::kEvidence;
  options.monitor.floor_z_m = 0.1;
  const AuditResult r = RunAudit(*model_, *rig_, world, options);
  EXPECT_EQ(r.false_free_cells, 0);
  EXPECT_GT(r.invisible_obstacle_cells, 0);
}

// A sparse, very noisy scanner (0.5° beams, σ = 10 cm, a beam footprint
// covering 10 cm cells in height, silence meaning free) facing a wall 4 m
// away: a cell holding the wall's surface spans five beams, whose noisy
// returns can all lie beyond it. The noise margin (3 σ) keeps such cells
// occupied. Catches: dropping the noise margin (every other test passes
// without it: for the shipped rig a cell's footprint spans tens of pixels
// and its bounding cube reaches 3.7 cm past it, so the nearest return of
// the footprint never lies beyond a surface the cell holds).
TEST_F(AuditTest, ANoisySparseScannerNeverFreesTheSurfaceItMeasures) {
  const perception::SensorRig rig = perception::LoadSensorRig(
      dir_.Write("noisy.yaml", "floor: {z: 0}\nsensors:\n  - {name: sparse, type: laser_scanner, mount: world, "
                               "xyz: [-0.5, 0.0, 1.25], rpy: [0, 0, 0], angle_min: -0.5, angle_max: 0.5, "
                               "angle_increment: 0.008727, min_range: 0.05, max_range: 10.0, "
                               "no_return: free_to_max_range, beam_divergence: 0.2, "
                               "noise: {sigma_base: 0.1, dropout: 0}}\n"),
      *model_);
  const perception::World world = World("  - {name: wall, box: {size: [0.3, 6.0, 2.5]}, xyz: [3.65, 0.0, 1.25]}\n");
  AuditOptions options;
  options.steps = 40;
  options.monitor.floor_z_m = 0.1;
  options.monitor.size_m << 9, 9, 2.5;  // the wall inside the grid
  options.monitor.fusion.close_range_s = 3.0;  // and monitored (the base's reach bound puts it 1.4 s away)
  const AuditResult r = RunAudit(*model_, rig, world, options);
  EXPECT_GT(r.true_obstacle_cells, 100);
  EXPECT_EQ(r.false_free_cells, 0);
}

TEST_F(AuditTest, UnknownSensorsAreErrors) {
  AuditOptions options;
  options.blind["kinect_middle"] = 1.0;
  try {
    RunAudit(*model_, *rig_, World(""), options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kinect_middle"), std::string::npos);
  }
}

}  // namespace
}  // namespace vigil::pipeline
