#include "pipeline/pipeline.h"

#include <chrono>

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
  out.emplace_back("total", total);
  return out;
}

Pipeline::Pipeline(const robot::Model& model, const perception::SensorRig& rig,
                   const control::ControllerConfig& controller, const PipelineOptions& options)
    : model_(model), rig_(rig) {
  robot_scene_ = std::make_unique<raycast::RobotScene>(device_, model);
  monitor_ = std::make_unique<fusion::Monitor>(model, rig, *robot_scene_, options.monitor);
  controller_ = control::MakeController(model, controller);
}

Pipeline::~Pipeline() = default;

const StepOutput& Pipeline::Step(const std::vector<perception::DepthFrame>& frames, const Eigen::VectorXd& q,
                                 const Eigen::VectorXd& v, double t_s,
                                 const std::vector<Eigen::Matrix<double, 7, 1>>& y_ref) {
  const auto start = Clock::now();
  VIGIL_DEMAND(q.size() == model_.num_dofs() && v.size() == model_.num_dofs(), "q and v sized as the model");
  // A non-finite joint state cannot place the robot's meshes: the monitor
  // is skipped (the map stays the last one), and the controller brakes.
  if (q.allFinite()) {
    monitor_->Step(frames, q, t_s, out_.monitor);
  }
  out_.timings.monitoring = out_.monitor.timings;
  const auto control_start = Clock::now();
  control::ControllerInput input;
  input.time_s = t_s;
  input.q = q;
  input.v = v;
  input.y_ref = y_ref;
  input.obstacles = out_.monitor.nearest.get();
  out_.command = controller_->Step(input);
  out_.timings.control = MsSince(control_start);
  out_.timings.total = MsSince(start);
  return out_;
}

}  // namespace vigil::pipeline
