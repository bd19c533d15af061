#include "fusion/fuse.h"

#include <array>
#include <random>

#include <gtest/gtest.h>

#include "perception/world_truth.h"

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

TEST_F(FuseTest, RobotOcclusionNeverClears) {
  using C = CellClass;
  const std::vector<SensorVolume> volumes = {
      Volume(0, 1.0, {C::kOccludedByObstacle, C::kOccludedByRobot, C::kOccludedByRobot, C::kUnseen}),
      Volume(1, 1.0, {C::kOccludedByRobot, C::kUnseen, C::kFree, C::kUnseen})};
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 1.0, FusionOptions{}, map);
  // Cell 0: robot occlusion by sensor 1 does not clear sensor 0's occlusion.
  EXPECT_EQ(map.states[0], CellState::kObstacle);
  // Cell 1: robot-occluded alone proves nothing: unknown, an obstacle may
  // be there now (it gets an obstacle sphere).
  EXPECT_EQ(map.states[1], CellState::kUnknown);
  EXPECT_EQ(map.arrival_s[1], 0.0f);
  EXPECT_EQ(map.states[2], CellState::kFree);
  EXPECT_EQ(map.states[3], CellState::kUnknown);
}

// Stale free space never wins: sensor 0 saw the cells free at 0.0 s,
// sensor 1 sees an obstacle or occlusion at 0.45 s (a person covers 0.72 m
// in between). Catches: a free bit that overrides obstacle evidence from a
// newer frame (the landed fusion let any fresh free cell win).
TEST_F(FuseTest, FreeSpaceOverridesOnlyEvidenceThatIsNoNewer) {
  using C = CellClass;
  const std::vector<SensorVolume> volumes = {
      Volume(0, 0.0, {C::kFree, C::kFree, C::kFree, C::kUnseen}),
      Volume(1, 0.45, {C::kOccupied, C::kOccludedByObstacle, C::kUnseen, C::kUnseen})};
  FusionOptions options;
  options.max_age_s = 0.5;
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 0.45, options, map);
  EXPECT_EQ(map.states[0], CellState::kObstacle);
  EXPECT_EQ(map.states[1], CellState::kObstacle);
  EXPECT_EQ(map.occupied, (std::vector<std::uint8_t>{1, 0, 0, 0}));
  // Equal stamps: the free view wins (another sensor sees past the obstacle).
  const std::vector<SensorVolume> same = {Volume(0, 0.45, {C::kFree, C::kFree, C::kUnseen, C::kUnseen}),
                                          Volume(1, 0.45, {C::kOccupied, C::kOccludedByObstacle, C::kUnseen, C::kUnseen})};
  Fuse(same, reach_, model_, data_, 0.45, options, map);
  EXPECT_EQ(map.states[0], CellState::kFree);
  EXPECT_EQ(map.states[1], CellState::kFree);
}

TEST_F(FuseTest, FramesOlderThanMaxAgeAreDroppedAndCounted) {
  using C = CellClass;
  const std::vector<SensorVolume> volumes = {
      Volume(0, 2.0, {C::kOccludedByObstacle, C::kUnseen, C::kUnseen, C::kUnseen}),
      Volume(1, 1.0, {C::kFree, C::kOccupied, C::kFree, C::kUnseen})};  // 1 s old at t = 2
  FusionOptions options;
  options.max_age_s = 0.5;
  ObstacleMap map;
  Fuse(volumes, reach_, model_, data_, 2.0, options, map);
  EXPECT_EQ(map.stale_sensors, std::vector<int>{1});
  EXPECT_EQ(map.states[0], CellState::kObstacle);
  EXPECT_EQ(map.states[1], CellState::kUnknown);  // dropped, not free: unknown
  EXPECT_EQ(map.states[2], CellState::kUnknown);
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


// A robot 10 m away and a 21 × 21 × 9 grid of 10 cm cells that its fast
// joint reaches in no time: every cell is monitored.
class ArrivalFieldTest : public FuseTest {
 protected:
  ArrivalFieldTest()
      : grid_(kernels::VoxelGrid::Centred({0, 0, 0.5}, {2.1, 2.1, 0.9}, 0.1)), reach_(model_, grid_) {
    reach_.Update(data_);
  }
  // One sensor at `stamp` seeing every cell free but those listed unseen.
  SensorVolume AllFreeBut(double stamp, const std::vector<std::array<int, 3>>& unseen) const {
    SensorVolume v{0, stamp, std::vector<CellClass>(grid_.num_cells(), CellClass::kFree)};
    for (const auto& c : unseen) v.cells[grid_.Index(c[0], c[1], c[2])] = CellClass::kUnseen;
    return v;
  }
  // The truth from the boxes themselves: the distance from cell c's box to
  // the nearest box of a cell not free in `states`, or to the grid's sides
  // and top (not its floor), over v_h.
  double BruteForceArrival(const ObstacleMap& map, std::int64_t c, double v_h) const {
    const perception::Aabb box = perception::CellBox(grid_, c);
    const Eigen::Vector3d lo = grid_.origin_W, hi = lo + grid_.resolution_m * Eigen::Vector3d(grid_.dims[0], grid_.dims[1], grid_.dims[2]);
    double d = std::min({box.lo.x() - lo.x(), hi.x() - box.hi.x(), box.lo.y() - lo.y(), hi.y() - box.hi.y(),
                         hi.z() - box.hi.z()});
    for (std::int64_t o = 0; o < grid_.num_cells(); ++o) {
      if (map.states[o] == CellState::kFree) continue;
      const perception::Aabb other = perception::CellBox(grid_, o);
      const Eigen::Vector3d gap = (other.lo - box.hi).cwiseMax(box.lo - other.hi).cwiseMax(0.0);
      d = std::min(d, gap.norm());
    }
    return std::max(0.0, d) / v_h;
  }
  kernels::VoxelGrid grid_;
  ReachabilityGrid reach_;
};

// T_A is the walk from the nearest cell nobody proves free, at v_h, checked
// against box distances computed cell by cell. Catches: centre instead of
// box distances (T_A too late by up to one cell diagonal / v_h), a missing
// side of the grid (a person walking in from outside), or a wrong speed.
TEST_F(ArrivalFieldTest, ArrivalTimeIsTheWalkFromTheNearestUnprovenCell) {
  FusionOptions options;
  ObstacleMap map;
  const std::vector<SensorVolume> volumes = {AllFreeBut(1.0, {{10, 10, 4}, {3, 15, 2}, {16, 4, 6}})};
  Fuse(volumes, reach_, model_, data_, 1.0, options, map);
  EXPECT_EQ(map.states[grid_.Index(10, 10, 4)], CellState::kUnknown);
  long checked = 0, positive = 0;
  for (std::int64_t c = 0; c < grid_.num_cells(); ++c) {
    if (map.states[c] != CellState::kFree) continue;
    ++checked;
    positive += map.arrival_s[c] > 0;
    ASSERT_NEAR(map.arrival_s[c], BruteForceArrival(map, c, options.obstacle_speed_mps), 1e-5) << "cell " << c;
  }
  EXPECT_GT(checked, 3500);
  EXPECT_GT(positive, 1000);
  // Two cells from the unseen one (one cell between): 0.1 m at 1.6 m/s.
  EXPECT_NEAR(map.arrival_s[grid_.Index(12, 10, 4)], 0.1 / 1.6, 1e-6);
}

// Free space decays: proven free at 0 s, with no frame since, a cell is
// free only while no obstacle could have walked in. The centre cell is
// 0.4 m (box distance) from the grid's sides and top: T_A = 0.25 s.
// Catches: a field that is not re-based to the step's time (free space
// that never expires: a person walks into a stale sensor's view unseen).
TEST_F(ArrivalFieldTest, FreeSpaceExpiresAtTheWalkingSpeed) {
  FusionOptions options;
  ArrivalField field;
  ObstacleMap map;
  Fuse({AllFreeBut(0.0, {})}, reach_, model_, data_, 0.0, options, field, map);
  const ObstacleMap at_zero = map;
  const std::int64_t centre = grid_.Index(10, 10, 4);
  EXPECT_NEAR(map.arrival_s[centre], 0.25, 1e-6);
  Fuse({}, reach_, model_, data_, 0.2, options, field, map);  // no frame
  EXPECT_EQ(map.states[centre], CellState::kFree);
  EXPECT_NEAR(map.arrival_s[centre], 0.05, 1e-6);
  EXPECT_EQ(map.states[grid_.Index(2, 10, 4)], CellState::kUnknown);  // 0.2 m from a side
  Fuse({}, reach_, model_, data_, 0.3, options, field, map);
  EXPECT_EQ(map.states[centre], CellState::kUnknown);
  // Every cell: free exactly while its walk from t = 0 lasts (cells near
  // the floor last longest: nothing comes up through it).
  long still_free = 0;
  for (std::int64_t c = 0; c < grid_.num_cells(); ++c) {
    const double expected = BruteForceArrival(at_zero, c, options.obstacle_speed_mps) - 0.3;
    ASSERT_EQ(map.states[c] == CellState::kFree, expected > 1e-6) << "cell " << c;
    if (expected > 1e-6) {
      ASSERT_NEAR(map.arrival_s[c], expected, 1e-5);
    }
    still_free += expected > 1e-6;
  }
  EXPECT_GT(still_free, 100);
  // Time going backwards resets the field: nothing is known.
  Fuse({AllFreeBut(0.5, {})}, reach_, model_, data_, 0.5, options, field, map);
  Fuse({}, reach_, model_, data_, 0.4, options, field, map);
  EXPECT_EQ(map.Count(CellState::kFree), 0);
}

// A frame 0.1 s old frees only cells deeper than v_h·0.1 = 0.16 m inside
// its free region (two whole cells here); a fresh one frees them all.
// Catches: free space from an old frame taken at face value.
TEST_F(ArrivalFieldTest, AnOldFrameFreesOnlyWhatNobodyCouldHaveReachedSince) {
  FusionOptions options;
  ObstacleMap map;
  Fuse({AllFreeBut(0.9, {{10, 10, 4}})}, reach_, model_, data_, 1.0, options, map);
  EXPECT_EQ(map.states[grid_.Index(12, 10, 4)], CellState::kUnknown);  // 2 cells away
  EXPECT_EQ(map.states[grid_.Index(13, 10, 4)], CellState::kFree);     // 3 cells away
  EXPECT_EQ(map.states[grid_.Index(1, 10, 4)], CellState::kUnknown);   // 0.1 m from the side
  EXPECT_EQ(map.states[grid_.Index(2, 10, 4)], CellState::kFree);      // 0.2 m from it
  Fuse({AllFreeBut(1.0, {{10, 10, 4}})}, reach_, model_, data_, 1.0, options, map);
  EXPECT_EQ(map.states[grid_.Index(11, 10, 4)], CellState::kFree);
}

// The distance transform against brute force over random seeds: a grid
// narrower than a batch of lanes, and one of three batches (the last one
// partial) with seeds so sparse that most lines hold none.
TEST(BoxDistanceTest, MatchesBruteForce) {
  struct Case {
    Eigen::Vector3d size;
    unsigned one_in;
  };
  for (const Case& test : {Case{{1.3, 0.9, 0.7}, 40}, Case{{3.7, 1.1, 0.9}, 300}}) {
    const kernels::VoxelGrid grid = kernels::VoxelGrid::Centred({0, 0, 0}, test.size, 0.1);
    std::mt19937 rng(7);
    std::vector<std::uint8_t> seeds(grid.num_cells());
    for (auto& s : seeds) s = rng() % test.one_in == 0;
    for (const bool open : {false, true}) {
      std::vector<float> d;
      BoxDistanceToSeeds(grid, seeds, open, d);
      for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
        const auto a = grid.Cell(c);
        double best = open ? 0.1 * std::min({a[0], grid.dims[0] - 1 - a[0], a[1], grid.dims[1] - 1 - a[1],
                                             grid.dims[2] - 1 - a[2]})
                           : std::numeric_limits<double>::infinity();
        for (std::int64_t o = 0; o < grid.num_cells(); ++o) {
          if (!seeds[o]) continue;
          const auto b = grid.Cell(o);
          double sq = 0;
          for (int k = 0; k < 3; ++k) sq += std::pow(std::max(0, std::abs(a[k] - b[k]) - 1), 2);
          best = std::min(best, 0.1 * std::sqrt(sq));
        }
        ASSERT_NEAR(d[c], best, 1e-5) << "cell " << c << (open ? " open" : " closed") << ", grid "
                                      << grid.dims[0] << " × " << grid.dims[1] << " × " << grid.dims[2];
      }
    }
  }
}

}  // namespace
}  // namespace vigil::fusion
