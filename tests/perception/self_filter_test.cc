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
  // The ray labels on their own; with the edge test (below) the same frames
  // give up to 0.5% of obstacle returns as robot, all inside the spheres.
  SelfFilterOptions rays_only;
  rays_only.edge_margin_px = 0;
  const SelfFilter filter(*model_, *rig_, rays_only);
  const SelfFilter with_edges(*model_, *rig_);
  long obstacle_as_robot_with_edges = 0;
  LabelledFrame edges;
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
      with_edges.Apply(sim.frame, X_WS, robot_, data_, edges);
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
          obstacle_as_robot_with_edges += edges.labels[i] == PixelLabel::kRobot;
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
  EXPECT_LT(static_cast<double>(obstacle_as_robot_with_edges) / obstacle_pixels, 0.005)
      << obstacle_as_robot_with_edges << " of " << obstacle_pixels;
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
  SelfFilterOptions rays_only;  // the shadow rule alone (the edge test would
  rays_only.edge_margin_px = 0;  // take background returns inside the spheres)
  const SelfFilter filter(*model_, *rig_, rays_only);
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

// The robot's sphere model at data_: is p inside it?
bool InsideSpheres(const robot::Model& model, const robot::Data& data, const Eigen::Vector3f& p) {
  for (const robot::Sphere& s : model.spheres) {
    const Eigen::Vector3d c = data.p_WL[s.link] + data.R_WL[s.link] * s.p_LC;
    if ((p.cast<double>() - c).norm() < s.radius) return true;
  }
  return false;
}

Eigen::Vector3f ReturnPoint(const Sensor& sensor, const Eigen::Isometry3d& X_WS, int i, float value) {
  return (X_WS * (value * sensor.RayDirection(i))).cast<float>();
}

// Real edges: mixed pixels (a blend of the robot's depth and the background
// behind it, as stereo and time-of-flight cameras give at a silhouette's
// edge) are robot where they lie inside the sphere model; every other
// label is as without the edge test. Fails if the edge test is off (the
// mixed returns stay obstacles inside the robot's spheres), if it ignored
// the sphere model (returns outside it would change), or if it reached
// further than edge_margin_px.
TEST_F(SelfFilterTest, MixedEdgePixelsInsideTheSpheresAreRobot) {
  SetState(model_->home, 0.0);
  const int s = 0;
  const Sensor& sensor = rig_->sensors[s];
  const Eigen::Isometry3d X_WS = SensorPose(sensor, data_);
  SimulationOptions noiseless;
  noiseless.noise = false;
  SimulatedFrame sim = SimulateFrame(*rig_, s, X_WS, scene_, robot_, 0.0, 0, noiseless);
  const int w = sim.frame.width, h = sim.frame.height;
  // Background pixels within 2 px of a robot pixel take the mean of their
  // depth and that robot pixel's.
  int mixed = 0;
  std::vector<float> values = sim.frame.values;
  std::vector<bool> is_mixed(values.size(), false);
  for (int v = 2; v < h - 2; ++v) {
    for (int u = 2; u < w - 2; ++u) {
      const int i = v * w + u;
      if (sim.truth[i] == kTruthRobot || !sensor.IsReturn(sim.frame.values[i])) continue;
      for (int dv = -2; dv <= 2; ++dv) {
        for (int du = -2; du <= 2; ++du) {
          const int j = (v + dv) * w + u + du;
          if (values[i] != sim.frame.values[i] || sim.truth[j] != kTruthRobot) continue;
          if (!sensor.IsReturn(sim.frame.values[j]) || sim.frame.values[j] >= sim.frame.values[i]) continue;
          values[i] = 0.5f * (sim.frame.values[i] + sim.frame.values[j]);
          is_mixed[i] = true;
          ++mixed;
        }
      }
    }
  }
  sim.frame.values = values;
  ASSERT_GT(mixed, 300);
  SelfFilterOptions off;
  off.edge_margin_px = 0;
  LabelledFrame without, with;
  SelfFilter(*model_, *rig_, off).Apply(sim.frame, X_WS, robot_, data_, without);
  const SelfFilter filter(*model_, *rig_);
  filter.Apply(sim.frame, X_WS, robot_, data_, with);
  int inside_without = 0, inside_with = 0, changed = 0;
  for (int i = 0; i < sim.frame.num_rays(); ++i) {
    const bool inside = sensor.IsReturn(values[i]) && InsideSpheres(*model_, data_, ReturnPoint(sensor, X_WS, i, values[i]));
    inside_without += is_mixed[i] && inside && without.labels[i] == PixelLabel::kObstacle;
    inside_with += is_mixed[i] && inside && with.labels[i] == PixelLabel::kObstacle;
    if (with.labels[i] != without.labels[i]) {
      ++changed;
      EXPECT_TRUE(inside) << "ray " << i << " changed outside the sphere model";
      EXPECT_EQ(with.labels[i], PixelLabel::kRobot);
    }
  }
  EXPECT_GT(inside_without, 100);  // the case is real: mixed returns inside the spheres
  EXPECT_EQ(inside_with, 0);       // ... all taken for the robot
  EXPECT_EQ(changed, with.num_edge_rays);
}

// A box standing against the arm, beside it as the camera sees it, is still
// seen: the edge test takes none of its returns outside the sphere model,
// and most of it stays obstacle. Fails if the edge test ignored the sphere
// model (the box's first edge_margin_px columns would be taken for the
// robot), or if it were off (none of the box's returns inside the spheres
// taken). (Dropping the edge_front_m bound passes: nothing here is in front.)
TEST_F(SelfFilterTest, ABoxTouchingTheArmIsStillSeen) {
  robot::ForwardKinematics(*model_, data_, model_->home);
  const int s = 0;
  const Sensor& sensor = rig_->sensors[s];
  const Eigen::Isometry3d X_WS = SensorPose(sensor, data_);
  // Beside iiwa_link_4, across the camera's view: the box's face touches
  // the link's outermost mesh point in that direction.
  const int link = model_->FindLink("iiwa_link_4");
  ASSERT_GE(link, 0);
  ASSERT_FALSE(model_->links[link].meshes.empty());
  const Eigen::Vector3d view = (data_.p_WL[link] - X_WS.translation()).normalized();
  const Eigen::Vector3d side = view.cross(Eigen::Vector3d::UnitZ()).normalized();
  // The side of the link the camera sees the box on (the other may be
  // hidden behind the arm or out of view).
  int box_pixels = 0, box_obstacle = 0, outside_not_obstacle = 0, edge_rays = 0;
  for (const double sign : {1.0, -1.0}) {
    World world = *world_;
    WorldObject box;
    box.name = "box_against_the_arm";
    box.kind = WorldObject::Kind::kBox;
    box.size = Eigen::Vector3d(0.2, 0.2, 0.2);
    const Eigen::Vector3d n = sign * side;
    double reach = -1e9;
    for (const robot::CollisionMesh& mesh : model_->links[link].meshes) {
      for (int k = 0; k < mesh.vertices_L.cols(); ++k) {
        const Eigen::Vector3d p = data_.p_WL[link] + data_.R_WL[link] * mesh.vertices_L.col(k).cast<double>();
        reach = std::max(reach, n.dot(p - data_.p_WL[link]));
      }
    }
    box.X_WO.linear() =
        (Eigen::Matrix3d() << n, Eigen::Vector3d::UnitZ().cross(n), Eigen::Vector3d::UnitZ()).finished();
    box.X_WO.translation() = data_.p_WL[link] + (reach + 0.1) * n;
    world.objects.push_back(box);
    const int box_index = static_cast<int>(world.objects.size()) - 1;
    WorldScene scene(device_, world);
    SetState(model_->home, 0.0);
    SimulationOptions noiseless;
    noiseless.noise = false;
    const SimulatedFrame sim = SimulateFrame(*rig_, s, X_WS, scene, robot_, 0.0, 0, noiseless);
    LabelledFrame out, rays_only;
    SelfFilter(*model_, *rig_).Apply(sim.frame, X_WS, robot_, data_, out);
    SelfFilterOptions off;
    off.edge_margin_px = 0;
    SelfFilter(*model_, *rig_, off).Apply(sim.frame, X_WS, robot_, data_, rays_only);
    int pixels = 0, obstacle = 0, outside = 0;
    for (int i = 0; i < sim.frame.num_rays(); ++i) {
      if (sim.truth[i] != box_index || !sensor.IsReturn(sim.frame.values[i])) continue;
      ++pixels;
      obstacle += out.labels[i] == PixelLabel::kObstacle;
      // (The ray rule takes the box's returns within the padding of the
      // mesh where the mesh pokes out of this robot's spheres: not the
      // edge test's doing.)
      const bool inside = InsideSpheres(*model_, data_, ReturnPoint(sensor, X_WS, i, sim.frame.values[i]));
      outside += !inside && rays_only.labels[i] == PixelLabel::kObstacle && out.labels[i] != PixelLabel::kObstacle;
    }
    if (pixels > box_pixels) {
      box_pixels = pixels, box_obstacle = obstacle, outside_not_obstacle = outside, edge_rays = out.num_edge_rays;
    }
  }
  ASSERT_GT(box_pixels, 1000);
  EXPECT_EQ(outside_not_obstacle, 0);
  EXPECT_GT(box_obstacle, 0.8 * box_pixels) << box_obstacle << " of " << box_pixels;
  EXPECT_GT(edge_rays, 0);  // the box's returns inside the spheres were taken
}

// A culling sphere almost tangent to the camera's side plane projects to a
// finite interval far beyond int. Found by a review: the cast to int
// overflowed and the tile mask was written 2.7e8 entries before its start
// (a crash). Fails, under the sanitizers or by crashing, if the interval
// is cast before it is clamped.
TEST_F(SelfFilterTest, ASphereTangentToTheFieldOfViewIsCulledSafely) {
  const SelfFilter filter(*model_, *rig_);
  SetState(model_->home, 0.0);
  int link = -1;
  raycast::LinkBound bound;
  for (int l = 0; l < model_->num_links() && link < 0; ++l) {
    for (const raycast::LinkBound& b : robot_.cull_spheres()[l]) {
      if (b.radius > 0) {
        link = l, bound = b;
        break;
      }
    }
  }
  ASSERT_GE(link, 0);
  const Eigen::Vector3d c_W = data_.p_WL[link] + data_.R_WL[link] * bound.centre_L;
  const double r = bound.radius + 1e-3;  // RobotTiles' widening
  for (const double eps : {1e-3, 1e-6, 1e-8, 1e-10}) {
    Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
    X_WS.translation() = c_W - Eigen::Vector3d(1.0, 0.0, -(r - eps));  // centre at (1, 0, −(r − ε)) in S
    const std::vector<std::uint8_t> tiles = filter.RobotTiles(0, X_WS, robot_, data_);
    EXPECT_EQ(tiles.size(), static_cast<size_t>(RayTiles(rig_->sensors[0]).num_tiles()));
  }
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
