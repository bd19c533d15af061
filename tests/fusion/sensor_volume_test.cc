#include "fusion/sensor_volume.h"

#include <random>

#include <gtest/gtest.h>

#include "perception/sensor_yaml.h"
#include "perception/simulator.h"
#include "robot/loader.h"

namespace vigil::fusion {
namespace {

// The default robot and rig in the work cell, one noisy frame per sensor.
class SensorVolumeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new robot::Model(robot::LoadRobot(VIGIL_DEFAULT_ROBOT));
    rig_ = new perception::SensorRig(perception::LoadSensorRig(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml", *model_));
    world_ = new perception::World(perception::LoadWorld(VIGIL_DATA_DIR "/worlds/cell.yaml"));
  }
  static void TearDownTestSuite() {
    delete world_;
    delete rig_;
    delete model_;
  }
  SensorVolumeTest()
      : robot_(device_, *model_),
        scene_(device_, *world_),
        data_(*model_),
        grid_(kernels::VoxelGrid::Centred({0, 0, 1.25}, {6, 6, 2.5}, 0.1)),
        filter_(*model_, *rig_) {
    robot::ForwardKinematics(*model_, data_, model_->home);
    robot_.Update(data_);
    scene_.SetTime(6.0);
  }

  // Sensor s's noisy frame (seed 3) of `scene` at time t, self-filtered and
  // classified on grid_.
  struct Classified {
    perception::SimulatedFrame sim;
    perception::LabelledFrame labelled;
    SensorVolume volume;
  };
  Classified Classify(int s, const perception::WorldScene& scene, double t, const ClassifyOptions& options = {}) {
    const perception::Sensor& sensor = rig_->sensors[s];
    const Eigen::Isometry3d X_WS = perception::SensorPose(sensor, data_);
    Classified out{perception::SimulateFrame(*rig_, s, X_WS, scene, robot_, t, 3), {}, {}};
    filter_.Apply(out.sim.frame, X_WS, robot_, data_, out.labelled);
    ClassifyCells(sensor, out.sim.frame, out.labelled, grid_, nullptr, options, scratch_, out.volume);
    return out;
  }

  inline static robot::Model* model_ = nullptr;
  inline static perception::SensorRig* rig_ = nullptr;
  inline static perception::World* world_ = nullptr;
  raycast::Device device_;
  raycast::RobotScene robot_;
  perception::WorldScene scene_;
  robot::Data data_;
  kernels::VoxelGrid grid_;
  perception::SelfFilter filter_;
  ClassifyScratch scratch_;
};

// Against the rays themselves: every obstacle return lies in an obstacle
// cell, and every point sampled in a free cell (its corners, edge and face
// midpoints and centre) is seen free by the ray through it. Catches a
// camera footprint 6% narrower than the cell's projected corners (corners
// at ±0.47 r: a free cell's corner outside the image).
TEST_F(SensorVolumeTest, ConsistentWithTheRays) {
  for (int s = 0; s < static_cast<int>(rig_->sensors.size()); ++s) {
    SCOPED_TRACE(rig_->sensors[s].name);
    const perception::Sensor& sensor = rig_->sensors[s];
    const Eigen::Isometry3d X_WS = perception::SensorPose(sensor, data_);
    const auto [sim, labelled, volume] = Classify(s, scene_, 6.0);

    int checked_returns = 0;
    for (size_t k = 0; k < labelled.obstacle_points_W.size(); ++k) {
      const Eigen::Vector3d p = labelled.obstacle_points_W[k].cast<double>();
      const int i = grid_.Coordinate(p.x(), 0), j = grid_.Coordinate(p.y(), 1), l = grid_.Coordinate(p.z(), 2);
      if (!grid_.Contains(i, j, l)) continue;
      const CellClass c = volume.cells[grid_.Index(i, j, l)];
      ++checked_returns;
      ASSERT_TRUE(c == CellClass::kOccupied || c == CellClass::kOccludedByObstacle)
          << "return at " << p.transpose() << " in a cell of class " << static_cast<int>(c);
    }
    EXPECT_GT(checked_returns, 100);

    const Eigen::Isometry3d X_SW = X_WS.inverse();
    long free_cells = 0, samples = 0;
    for (std::int64_t c = 0; c < grid_.num_cells(); ++c) {
      if (volume.cells[c] != CellClass::kFree) continue;
      ++free_cells;
      const auto cell = grid_.Cell(c);
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          for (int d = 0; d < 3; ++d) {
            const Eigen::Vector3d q_W = grid_.origin_W + grid_.resolution_m * Eigen::Vector3d(
                cell[0] + 0.5 * a, cell[1] + 0.5 * b, cell[2] + 0.5 * d);
            const Eigen::Vector3d q = X_SW * q_W;
            int ray = -1;
            double value = 0;
            if (sensor.type == perception::SensorType::kDepthCamera) {
              const int u = static_cast<int>(std::lround(sensor.camera.fx * q.x() / q.z() + sensor.camera.cx));
              const int v = static_cast<int>(std::lround(sensor.camera.fy * q.y() / q.z() + sensor.camera.cy));
              ASSERT_TRUE(u >= 0 && v >= 0 && u < sensor.camera.width && v < sensor.camera.height);
              ray = v * sensor.camera.width + u;
              value = q.z();
            } else {
              if (std::abs(q.z()) > 0.01) continue;  // only the scan plane is seen
              ray = static_cast<int>(std::lround((std::atan2(q.y(), q.x()) - sensor.scan.angle_min) / sensor.scan.angle_increment));
              value = q.head<2>().norm();
            }
            ++samples;
            // A ray without a return proves nothing, unless it is a lone
            // dropout between two returns in its row: then the nearer of
            // theirs bounds it (sensor_volume.h's two-ray assumption).
            // Catches: freeing along no-return rays (the covered camera
            // fused FREE), or filling dropouts next to another dropout.
            const float m = sim.frame.values[ray];
            const int row_start = ray - ray % sensor.width();
            float limit = m;
            if (std::isnan(m)) {
              const bool lone = ray > row_start && ray + 1 < row_start + sensor.width() &&
                                !std::isnan(sim.frame.values[ray - 1]) && !std::isnan(sim.frame.values[ray + 1]);
              ASSERT_TRUE(lone) << "free cell " << c << " seen along a ray without a return";
              limit = std::min(sim.frame.values[ray - 1], sim.frame.values[ray + 1]);
            }
            ASSERT_FALSE(sensor.IsBlocked(limit)) << "free cell " << c << " seen along a blocked ray";
            ASSERT_GT(limit, value) << "free cell " << c << " sample " << q_W.transpose();
            ASSERT_FALSE(std::isfinite(labelled.robot_values[ray]) && labelled.robot_values[ray] <= value);
          }
        }
      }
    }
    if (sensor.type == perception::SensorType::kDepthCamera) {
      // Not vacuous (581 and 15 687 for kinect_right when written; before
      // no-return rays stopped freeing space, 27 000 samples).
      EXPECT_GT(free_cells, 300);
      EXPECT_GT(samples, 8000);
    } else {
      // A planar scan without beam divergence frees no 10 cm cell (a low
      // box under the plane would be fused free). Catches: dropping the
      // beam's height test in ClassifyLaserCell.
      EXPECT_EQ(free_cells, 0);
    }
  }
}

// The block shortcuts (wholly free, out of view, occluded, clear) change
// nothing: every sensor at 10 and 5 cm classifies each cell as the per-cell
// reference does, with every class present; also with ranges cut to 3 m, so
// that rays without a return bound free space inside the grid; and holes
// without a return at full range. Mutations that fail it: WholeBlockUnseen
// comparing the limit with the block's far end + 0.5 m instead of its near
// end; the lens-plane view test in ClassifyCameraCell without its −h·‖n‖
// slack. (Comparing with the far end itself, or reading the next coarser
// level, differs on no cell of these frames: not caught.)
TEST_F(SensorVolumeTest, BlocksMatchThePerCellReference) {
  perception::SensorRig short_rig = *rig_;
  for (perception::Sensor& sensor : short_rig.sensors) sensor.max_range = std::min(sensor.max_range, 3.0);
  // Safety-rated scanners whose beams diverge 0.2 rad (a 10 cm cell seen
  // whole in height from about 0.5 m) and whose silence means free, so
  // that the lasers' free paths are compared too (laser_front, half of
  // whose beams see nothing within 10 m, is blinded otherwise).
  perception::SensorRig diverging_rig = *rig_;
  for (perception::Sensor& sensor : diverging_rig.sensors) {
    sensor.beam_divergence_rad = 0.2;
    if (sensor.type == perception::SensorType::kLaserScanner) sensor.no_return = perception::NoReturn::kFreeToMaxRange;
  }
  for (const perception::SensorRig* rig : {rig_, &short_rig, &diverging_rig}) {
    const perception::SelfFilter filter(*model_, *rig);
    ClassifyScratch scratch;
    for (const double resolution : {0.1, 0.05}) {
      const kernels::VoxelGrid grid = kernels::VoxelGrid::Centred({0, 0, 1.25}, {6, 6, 2.5}, resolution);
      for (int s = 0; s < static_cast<int>(rig->sensors.size()); ++s) {
        const perception::Sensor& sensor = rig->sensors[s];
        SCOPED_TRACE(sensor.name + " at " + std::to_string(resolution) + ", range " + std::to_string(sensor.max_range));
        const Eigen::Isometry3d X_WS = perception::SensorPose(sensor, data_);
        perception::SimulatedFrame sim = perception::SimulateFrame(*rig, s, X_WS, scene_, robot_, 6.0, 5);
        if (rig == rig_) {
          // Holes without a return in the full range's frames: a patch of a
          // twentieth of the rays (a dazzled part of the image), and every
          // 61st ray, so that blocks see rays without a return beside
          // returns (the whole-block-unseen rule, WholeBlockUnseen).
          const int n = sim.frame.num_rays();
          for (int i = n / 3; i < n / 3 + n / 20; ++i) sim.frame.values[i] = std::numeric_limits<float>::quiet_NaN();
          for (int i = 0; i < n; i += 61) sim.frame.values[i] = 0.0f;
        }
        perception::LabelledFrame labelled;
        filter.Apply(sim.frame, X_WS, robot_, data_, labelled);
        ClassifyOptions options;
        options.floor_z_m = grid.origin_W.z();  // as the monitor runs it: floor returns free, never occupy
        ClassifyOptions per_cell = options;
        per_cell.blocks = false;
        SensorVolume fast, reference;
        ClassifyCells(sensor, sim.frame, labelled, grid, nullptr, options, scratch, fast);
        ClassifyCells(sensor, sim.frame, labelled, grid, nullptr, per_cell, scratch, reference);
        ASSERT_EQ(fast.cells.size(), reference.cells.size());
        long differ = 0;
        for (size_t c = 0; c < fast.cells.size(); ++c) differ += fast.cells[c] != reference.cells[c];
        EXPECT_EQ(differ, 0);
        const auto count = [&](CellClass c) { return std::count(fast.cells.begin(), fast.cells.end(), c); };
        const bool planar = sensor.type == perception::SensorType::kLaserScanner && sensor.beam_divergence_rad == 0;
        if (planar) {
          EXPECT_EQ(count(CellClass::kFree), 0);
        } else {
          EXPECT_GT(count(CellClass::kFree), 100);
        }
        EXPECT_GT(count(CellClass::kOccupied), 10);
        EXPECT_GT(count(CellClass::kOccludedByObstacle), 100);  // behind the wall, table, person
        if (sensor.type == perception::SensorType::kDepthCamera) {
          EXPECT_GT(count(CellClass::kOccludedByObstacle), 1000);
          EXPECT_GT(count(CellClass::kUnseen), 1000);
        }
      }
    }
  }
}

// A tall box 0.29 m beside the platform (random run 8's box0, where the
// base's spheres stand 0.26 m from it): the cells between the platform and
// the box's face, 0.155 m and more from it, are not taken for the box.
// Before, a camera cell's footprint was the projection of the cube around
// its bounding sphere (√3 wider than the cell) read through min-mipmap
// blocks spanning up to four per axis (overhanging by up to half the
// footprint): it took the box's face for the cell's own return, and cells
// like these on both sides walled the base in: runs 8 and 149 never moved
// (110 of 120 steps blocked). Mutations that fail it: kQuerySpan = 4 (8
// cells occupied), the footprint from the bounding cube again (7).
TEST_F(SensorVolumeTest, ABoxBesideACellIsNotTheCellsReturn) {
  perception::World world;
  perception::WorldObject floor;
  floor.kind = perception::WorldObject::Kind::kPlane;
  world.objects.push_back(floor);
  perception::WorldObject box;
  box.kind = perception::WorldObject::Kind::kBox;
  box.size = Eigen::Vector3d(0.65, 0.59, 1.14);
  box.X_WO = Eigen::Translation3d(0.08, 1.15, 0.57) * Eigen::Isometry3d::Identity();
  world.objects.push_back(box);
  const perception::WorldScene scene(device_, world);
  ClassifyOptions options;
  options.floor_plane_z_m = rig_->floor_z_m;
  // kinect_left (sensor 0): it looks over the platform's left side.
  const SensorVolume volume = Classify(0, scene, 0.0, options).volume;
  const double face_y = 1.15 - 0.5 * 0.59;
  int checked = 0, free = 0;
  for (std::int64_t c = 0; c < grid_.num_cells(); ++c) {
    const auto cell = grid_.Cell(c);
    const Eigen::Vector3d lo = grid_.origin_W + grid_.resolution_m * Eigen::Vector3d(cell[0], cell[1], cell[2]);
    const Eigen::Vector3d hi = lo + Eigen::Vector3d::Constant(grid_.resolution_m);
    if (!(lo.y() > 0.55 && hi.y() < face_y - 0.15 && lo.z() > 0.05 && hi.z() < 0.45 && lo.x() > -0.3 &&
          hi.x() < 0.45)) {
      continue;
    }
    ++checked;
    free += volume.cells[c] == CellClass::kFree;
    EXPECT_NE(volume.cells[c], CellClass::kOccupied) << "cell " << lo.transpose() << " to " << hi.transpose();
    EXPECT_NE(volume.cells[c], CellClass::kOccludedByObstacle) << "cell " << lo.transpose();
  }
  EXPECT_GE(checked, 20);
  EXPECT_GE(free, 3) << checked << " cells";  // not vacuous: the camera does see them (4 of 48)
}

TEST_F(SensorVolumeTest, TheRobotOccludesAndTheMaskRestricts) {
  const perception::Sensor& camera = rig_->sensors[0];
  const auto [sim, labelled, volume] = Classify(0, scene_, 6.0);
  EXPECT_GT(std::count(volume.cells.begin(), volume.cells.end(), CellClass::kOccludedByRobot), 50);
  EXPECT_GT(std::count(volume.cells.begin(), volume.cells.end(), CellClass::kOccupied), 100);

  std::vector<std::uint8_t> mask(grid_.num_cells(), 0);
  for (std::int64_t c = 0; c < grid_.num_cells(); c += 2) mask[c] = 1;
  SensorVolume masked;
  ClassifyCells(camera, sim.frame, labelled, grid_, &mask, {}, scratch_, masked);
  for (std::int64_t c = 0; c < grid_.num_cells(); ++c) {
    EXPECT_EQ(masked.cells[c], mask[c] ? volume.cells[c] : CellClass::kUnseen);
  }
}

}  // namespace
}  // namespace vigil::fusion
