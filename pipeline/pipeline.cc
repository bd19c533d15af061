#include "pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <memory>

#include <tbb/task_group.h>

#include "control/obstacle_selection.h"
#include "robot/errors.h"

namespace vigil::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}
}  // namespace

std::vector<std::pair<std::string, double>> StageTimings::Named() const {
  std::vector<std::pair<std::string, double>> out;
  for (const auto& [name, ms] : monitoring.Named()) {
    out.emplace_back(std::string(name) == "total" ? "monitoring" : name, ms);
  }
  out.emplace_back("control", control);
  out.emplace_back("shield", shield);
  out.emplace_back("total", total);
  return out;
}

namespace {

// Obstacle spheres `age_s` old, made safe for it: radius + speed·age (an
// obstacle moves no faster), T_O − age (the robot may be that much closer).
std::shared_ptr<const fusion::NearestObstacles> Aged(const fusion::NearestObstacles& map, double age_s,
                                                     double speed_mps, double bucket_m) {
  std::vector<fusion::ObstacleSphere> spheres = map.obstacles();
  for (fusion::ObstacleSphere& s : spheres) {
    s.t_reach_s = std::max(0.0f, s.t_reach_s - static_cast<float>(age_s));
    s.t_arrive_s = std::max(0.0f, s.t_arrive_s - static_cast<float>(age_s));
  }
  return std::make_shared<const fusion::NearestObstacles>(std::move(spheres), map.radius_m() + speed_mps * age_s,
                                                          bucket_m, map.horizon_s() - age_s);
}

}  // namespace

Pipeline::Pipeline(const robot::Model& model, const perception::SensorRig& rig,
                   const control::ControllerConfig& controller, const PipelineOptions& options)
    : model_(model),
      rig_(rig),
      controller_(control::MakeController(model, controller)),
      progress_(controller_->Ts()),
      data_(model),
      options_(options) {
  VIGIL_DEMAND(options.obstacle_speed_mps > 0, "obstacle_speed_mps must be > 0");
  robot_scene_ = std::make_unique<raycast::RobotScene>(device_, model);
  safety::ShieldOptions shield = control::ShieldOptionsFor(*controller_);
  shield.margin_m = options.shield_margin_m;
  shield_ = std::make_unique<safety::Shield>(model, shield);
  // One obstacle speed for the field and the aged spheres; spheres over the
  // controller's whole horizon (plus T_safety's default 0.2 s) and the
  // shield's longest failsafe, with a step of map age to spare.
  fusion::MonitorOptions monitor = options.monitor;
  monitor.fusion.obstacle_speed_mps = options.obstacle_speed_mps;
  monitor.fusion.sphere_horizon_s =
      std::max({monitor.fusion.sphere_horizon_s, controller_->horizon() * controller_->Ts() + 0.2,
                shield_->MaxFailsafeDuration() + controller_->Ts()});
  monitor_ = std::make_unique<fusion::Monitor>(model, rig, *robot_scene_, monitor);
}

Pipeline::~Pipeline() = default;

const StepOutput& Pipeline::Step(const std::vector<perception::DepthFrame>& frames, const Eigen::VectorXd& q,
                                 const Eigen::VectorXd& v, double t_s,
                                 const std::vector<Eigen::Matrix<double, 7, 1>>& y_ref) {
  const auto start = Clock::now();
  VIGIL_DEMAND(q.size() == model_.num_dofs() && v.size() == model_.num_dofs(), "q and v sized as the model");
  control::ControllerInput input;
  input.time_s = t_s;
  input.q = q;
  input.v = v;
  input.y_ref = y_ref;
  const double age_s = t_s - map_t_s_;
  const bool overlap = options_.overlap && out_.monitor.nearest && q.allFinite() && age_s >= 0;
  std::shared_ptr<const fusion::NearestObstacles> aged;
  tbb::task_group monitoring;
  if (overlap) {
    // The controller on the previous map, aged (file comment of the header),
    // while the monitor processes this step's frames.
    aged = Aged(*out_.monitor.nearest, age_s, options_.obstacle_speed_mps, 4 * options_.monitor.resolution_m);
    input.obstacles = aged.get();
    monitoring.run([&] { monitor_->Step(frames, q, t_s, next_); });
  } else {
    // A non-finite joint state cannot place the robot's meshes: the monitor
    // is skipped (the map stays the last one), and the controller brakes.
    if (q.allFinite()) {
      monitor_->Step(frames, q, t_s, out_.monitor);
      map_t_s_ = t_s;
    }
    input.obstacles = out_.monitor.nearest.get();
  }
  const auto control_start = Clock::now();
  try {
    controller_->Step(input, out_.command);  // its storage kept from step to step
  } catch (...) {
    monitoring.wait();  // the monitor task still uses frames and q
    throw;
  }
  out_.timings.control = MsSince(control_start);
  // The shield decides what is executed (safety/shield.h).
  control::ApplyShield(*shield_, model_, input, out_.command);
  out_.timings.shield = out_.command.shield.verify_ms;
  // Progress: against the reference one step ahead (no joint state: no
  // end-effector, which counts as still). On the first step the reference
  // before it is extrapolated from the next two.
  if (!y_ref.empty()) {
    Eigen::Vector3d ee = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    double clearance = std::numeric_limits<double>::infinity();
    if (q.allFinite()) {
      robot::ForwardKinematics(model_, data_, q);
      robot::ComputeSphereCentres(model_, data_);
      ee = robot::EndEffectorPose(model_, data_).p;
      if (input.obstacles && !input.obstacles->obstacles().empty()) {
        clearance = control::MinimumClearance(model_, data_, *input.obstacles);
      }
    }
    const Eigen::Vector3d before =
        y_ref.size() >= 2 ? Eigen::Vector3d(2 * y_ref[0].head<3>() - y_ref[1].head<3>()) : y_ref[0].head<3>();
    out_.progress = progress_.Update(y_ref[0].head<3>(), ee, out_.command, clearance, &before);
  }
  if (overlap) {
    monitoring.wait();
    std::swap(out_.monitor, next_);
    map_t_s_ = t_s;
  }
  out_.timings.monitoring = out_.monitor.timings;
  out_.timings.total = MsSince(start);
  return out_;
}

}  // namespace vigil::pipeline
