#pragma once
/// @file
/// The monitoring stages of one control step, wired in order (paper,
/// Section II and IV-C): self-filter → per-sensor classification → fusion
/// over the close range from the reachability grid → obstacle spheres →
/// nearest pairs. Each stage is timed. The pipeline object of the closed
/// loop calls this; `vigil monitor` and `vigil bench monitoring` do too.

#include <cstdint>
#include <memory>
#include <vector>

#include "fusion/fuse.h"
#include "fusion/nearest_obstacles.h"
#include "fusion/reachability.h"
#include "fusion/sensor_volume.h"
#include "kernels/voxel_grid.h"
#include "perception/frame.h"
#include "perception/self_filter.h"
#include "perception/sensor.h"
#include "raycast/robot_scene.h"

namespace vigil::fusion {

struct MonitorOptions {
  double resolution_m = 0.1;                             ///< The paper's 10 cm; 5 cm works too.
  Eigen::Vector3d size_m = Eigen::Vector3d(6, 6, 2.5);  ///< The grid around the robot.
  double floor_z_m = 0.0;                                ///< The grid's lowest face, world z.
  FusionOptions fusion;
  ClassifyOptions classify;
  perception::SelfFilterOptions self_filter;
  /// List each frame's obstacle returns as points in MonitorResult::labelled
  /// (overrides self_filter.obstacle_points). The monitoring does not need
  /// them; perception::ListObstacleReturns lists them afterwards too.
  bool obstacle_points = false;
};

/// Per-stage wall times of one step [ms].
struct MonitorTimings {
  double self_filter = 0, classification = 0, fusion = 0, reachability = 0, spheres = 0,
         nearest_pairs = 0, total = 0;

  /// The stages in pipeline order, named as in reports ("total" last).
  std::vector<std::pair<const char*, double>> Named() const {
    return {{"self_filter", self_filter}, {"classification", classification},
            {"reachability", reachability}, {"fusion", fusion},
            {"spheres", spheres},           {"nearest_pairs", nearest_pairs},
            {"total", total}};
  }
};

struct MonitorResult {
  ObstacleMap map;
  /// The obstacle spheres, searchable (the controller's obstacle input).
  std::shared_ptr<const NearestObstacles> nearest;
  std::vector<SpherePair> pairs;         ///< Case 4: per robot sphere.
  std::vector<LinkPair> link_pairs;      ///< Cases 1–3: per link.
  std::vector<perception::LabelledFrame> labelled;  ///< Per sensor.
  std::vector<SensorVolume> volumes;     ///< Per sensor.
  MonitorTimings timings;

  /// One sphere per obstacle cell, in cell index order (pairs index it).
  const std::vector<ObstacleSphere>& obstacle_spheres() const {
    static const std::vector<ObstacleSphere> kNone;
    return nearest ? nearest->obstacles() : kNone;
  }
};

class Monitor {
 public:
  /// The robot scene must stay alive; Step() moves it to each q.
  Monitor(const robot::Model& model, const perception::SensorRig& rig, raycast::RobotScene& robot,
          const MonitorOptions& options);

  /// The grid for the robot at `data`: options.size_m centred on the base
  /// in x and y, from floor_z_m up, its origin on multiples of the
  /// resolution (cells stay put as the robot drives, and match OctoMap's).
  kernels::VoxelGrid GridAround(const robot::Data& data) const;

  /// One step: `frames` holds the latest frame of each sensor (index =
  /// sensor; frames[s].sensor == s), `q` the joint state at now_s, `now_s`
  /// the time. Sensors without a frame (values empty) contribute nothing.
  /// `frame_q` (optional, one per sensor; empty entries: q) is the joint
  /// state at each frame's stamp: the frame is filtered and placed with it
  /// (a mounted camera's frame taken 40 ms ago, while the base drove, saw
  /// the world from where the robot was then). The robot's volume, the
  /// reachability grid and the pairs use q.
  /// @throws InputError for a frame that does not match its sensor, or a
  ///   frame joint state of the wrong size.
  void Step(const std::vector<perception::DepthFrame>& frames, const Eigen::VectorXd& q,
            double now_s, MonitorResult& out, const std::vector<Eigen::VectorXd>* frame_q = nullptr);

  const robot::Data& data() const { return data_; }
  const ReachabilityGrid* reachability() const { return reach_.get(); }

 private:
  const robot::Model& model_;
  const perception::SensorRig& rig_;
  raycast::RobotScene& robot_;
  MonitorOptions options_;
  perception::SelfFilter filter_;
  robot::Data data_;
  std::unique_ptr<ReachabilityGrid> reach_;
  std::vector<std::uint8_t> close_;       // the close-range mask of the step
  std::vector<ClassifyScratch> scratch_;  // per sensor
  ArrivalField field_;                    // T_A, from step to step
  std::vector<std::vector<ObstacleSphere>> slab_spheres_;  // the spheres per z slab, kept
};

/// Obstacle cells where the robot's own sphere model is: the cells of `map`
/// in state kObstacle whose box a sphere at `data` reaches, ascending. Each
/// is an obstacle at distance zero from the robot: what the self-filter left
/// of the robot itself, unless something real touches it (`vigil monitor`
/// reports their count per frame).
std::vector<std::int64_t> ObstacleCellsInRobotSpheres(const ObstacleMap& map, const robot::Model& model,
                                                      const robot::Data& data);

}  // namespace vigil::fusion
