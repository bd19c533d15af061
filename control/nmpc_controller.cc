#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "control/controller.h"
#include "robot/errors.h"

namespace vigil::control {

namespace {
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}
}  // namespace

std::string_view ToString(CommandSource source) {
  switch (source) {
    case CommandSource::kController: return "controller";
    case CommandSource::kPreviousPlan: return "previous_plan";
    case CommandSource::kBraking: return "braking";
  }
  return "unknown";
}

Eigen::VectorXd ControlCommand::arm(const robot::Model& model) const {
  const int first = robot::HasPlanarBase(model.base) ? 3 : 0;
  return v.tail(v.size() - first);
}

bool ReferenceUsable(const std::vector<Eigen::Matrix<double, 7, 1>>& y_ref) {
  if (y_ref.empty()) return false;
  for (const auto& y : y_ref) {
    if (!y.allFinite() || !(y.tail<4>().norm() > 0.5)) return false;
  }
  return true;
}

void FinishCommand(const robot::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                   const Eigen::VectorXd& requested, double Ts, ControlCommand& command) {
  command.v = SafeVelocity(model, q, v_prev, requested, Ts, &command.guard);
  if (robot::HasPlanarBase(model.base)) {
    const double yaw = std::isfinite(q[2]) ? q[2] : 0.0;
    command.platform = PlatformCommand(yaw, command.v[0], command.v[1], command.v[2]);
  }
}

NmpcController::NmpcController(const robot::Model& model, const NmpcControllerOptions& options)
    : model_(model),
      options_(options),
      problem_(model, options.nmpc),
      solver_(options.ipopt),
      data_(model),
      check_data_(model),
      last_command_(Eigen::VectorXd::Zero(model.num_dofs())) {
  VIGIL_DEMAND(options.max_solves >= 1, "NMPC needs max_solves >= 1");
}

void NmpcController::Reset() {
  plan_.resize(0);
  resume_.resize(0);
  plan_age_ = 0;
  last_command_.setZero();
}

double NmpcController::PoseClearance(const ControllerInput& input, const Eigen::VectorXd& q) const {
  robot::ForwardKinematics(model_, check_data_, q);
  robot::ComputeSphereCentres(model_, check_data_);
  for (const robot::SelfCollisionPair& pair : model_.self_collision_pairs) {
    if ((check_data_.p_WS.col(pair.a) - check_data_.p_WS.col(pair.b)).norm() < pair.min_distance) {
      return -std::numeric_limits<double>::infinity();
    }
  }
  return input.obstacles ? MinimumClearance(model_, check_data_, *input.obstacles)
                         : std::numeric_limits<double>::infinity();
}

bool NmpcController::PlanStillClear(const ControllerInput& input, int first_pose) const {
  const int n = model_.num_dofs();
  for (int k = first_pose; k <= options_.nmpc.Np; ++k) {
    if (PoseClearance(input, plan_.segment(problem_.q_index(k), n)) <= 0.0) return false;
  }
  return true;
}

double NmpcController::BrakingClearance(const ControllerInput& input, Eigen::VectorXd q, Eigen::VectorXd v) const {
  // Braking takes at most max_i |v_i| / (a_max_i·Ts) steps (plus one for rounding).
  int steps = 1;
  for (int i = 0; i < v.size(); ++i) {
    steps = std::max(steps, 1 + static_cast<int>(std::ceil(std::abs(v[i]) / (model_.dofs[i].a_max * Ts()))));
  }
  double worst = std::numeric_limits<double>::infinity();
  for (int step = 0; step < steps && !v.isZero(); ++step) {
    v = BrakingVelocity(model_, q, v, Ts());
    q += Ts() * v;
    worst = std::min(worst, PoseClearance(input, q));
  }
  return worst;
}

int NmpcController::AddUnselectedPairs(const fusion::NearestObstacles& obstacles, const Eigen::VectorXd& x,
                                       NmpcInput& nlp) const {
  const int n = model_.num_dofs();
  const NmpcSettings& s = options_.nmpc;
  const double r_O = obstacles.radius_m();
  // Each sphere's nearest obstacle centre at q0 (data_): no obstacle is
  // nearer to it at q(k) than that distance less how far the sphere moved.
  std::vector<double> d0(model_.num_spheres());
  for (int i = 0; i < model_.num_spheres(); ++i) d0[i] = obstacles.Nearest(data_.p_WS.col(i)).second;
  int added = 0;
  for (int k = 1; k <= s.Np; ++k) {
    robot::ForwardKinematics(model_, check_data_, x.segment(problem_.q_index(k), n));
    robot::ComputeSphereCentres(model_, check_data_);
    for (int i = 0; i < model_.num_spheres(); ++i) {
      const double moved = (check_data_.p_WS.col(i) - data_.p_WS.col(i)).norm();
      if (d0[i] - moved - model_.spheres[i].radius - r_O >= s.d_safety) continue;
      const auto [o, d] = obstacles.Nearest(check_data_.p_WS.col(i));
      if (o < 0 || d - model_.spheres[i].radius - r_O >= s.d_safety - 1e-4) continue;
      const fusion::ObstacleSphere& sphere = obstacles.obstacles()[o];
      // Case 1 prunes nothing (T_O = 0); the others keep T_O for eq. (23).
      const double t_reach = options_.selection == ObstacleSelection::kCase1 ? 0.0 : sphere.t_reach_s;
      if (!ObstacleRowActive(t_reach, sphere.t_arrive_s, k, s)) continue;
      const bool known = std::any_of(nlp.obstacles.begin(), nlp.obstacles.end(), [&](const ObstaclePair& p) {
        return p.robot_sphere == i && p.p_O == sphere.p_W;
      });
      if (known) continue;
      nlp.obstacles.push_back({i, sphere.p_W, r_O, t_reach, sphere.t_arrive_s});
      ++added;
    }
  }
  return added;
}

void NmpcController::Fallback(const ControllerInput& input, const Eigen::VectorXd& v_prev,
                              std::string reason, ControlCommand& command) {
  command.reason = std::move(reason);
  const int n = model_.num_dofs();
  const int next = plan_age_ + 1;  // the plan's v(next) is this step's command
  bool follow = plan_.size() && next < options_.nmpc.Np && input.q.allFinite() &&
                PlanStillClear(input, next + 1);
  if (follow) {
    // The plan ends moving, and its horizon covers no stop: when braking
    // from its end would hit something, braking now, if it stays clearer,
    // is the safer of the two.
    const int Np = options_.nmpc.Np;
    const double after = BrakingClearance(input, plan_.segment(problem_.q_index(Np), n),
                                          plan_.segment(problem_.v_index(Np - 1), n));
    if (after <= 0.0 && BrakingClearance(input, input.q, v_prev) > after) {
      follow = false;
      command.reason += "; braking now (stopping after the previous plan would collide)";
    }
  }
  if (follow) {
    command.source = CommandSource::kPreviousPlan;
    FinishCommand(model_, input.q, v_prev, plan_.segment(problem_.v_index(next), n), Ts(), command);
    plan_age_ = next;
  } else {
    command.source = CommandSource::kBraking;
    FinishCommand(model_, input.q, v_prev, Eigen::VectorXd::Zero(n), Ts(), command);
    plan_.resize(0);
  }
}

ControlCommand NmpcController::Step(const ControllerInput& input) {
  const auto start = Clock::now();
  const int n = model_.num_dofs();
  const int Np = options_.nmpc.Np;
  ControlCommand command;
  VIGIL_DEMAND(input.q.size() == n && input.v.size() == n, "controller input sized as the model");
  // The command in force: the measured velocity, or the last command when
  // the measurement is unusable.
  const Eigen::VectorXd v_prev = input.v.allFinite() ? input.v : last_command_;
  const auto finish = [&]() {
    last_command_ = command.v;
    command.step_ms = 1e3 * Seconds(start);
    return command;
  };

  if (!input.q.allFinite()) {
    Fallback(input, v_prev, "non-finite joint state", command);
    return finish();
  }
  if (!ReferenceUsable(input.y_ref)) {
    Fallback(input, v_prev, "missing or non-finite reference", command);
    return finish();
  }

  robot::ForwardKinematics(model_, data_, input.q);
  robot::ComputeSphereCentres(model_, data_);
  NmpcInput nlp;
  nlp.q0 = input.q;
  nlp.v0 = v_prev;
  for (int k = 0; k < Np; ++k) {
    const auto& y = input.y_ref[std::min<size_t>(k, input.y_ref.size() - 1)];
    Eigen::Matrix<double, 7, 1> unit = y;
    unit.tail<4>().normalize();
    nlp.y_ref.push_back(unit);
  }
  if (input.obstacles) nlp.obstacles = SelectObstacles(options_.selection, model_, data_, *input.obstacles);
  problem_.SetInput(nlp);

  // Warm start: the last plan, one step on per step since it was made.
  Eigen::VectorXd x = problem_.InitialGuess();
  bool warm_start = false;
  if (plan_.size()) {
    x = plan_;
    for (int s = 0; s <= plan_age_; ++s) x = problem_.ShiftedPlan(x);
    warm_start = true;
  } else if (resume_.size() == x.size()) {
    x = problem_.ShiftedPlan(resume_);
    warm_start = true;
  }
  resume_.resize(0);
  problem_.ActivateRows(x);

  const double budget_s = options_.budget_fraction > 0 ? options_.budget_fraction * Ts() : 0.0;
  bool accepted = false;
  std::string failure;
  for (int solve = 0; solve < options_.max_solves; ++solve) {
    double left_s = -1.0;  // no budget
    if (budget_s > 0) {
      left_s = budget_s - Seconds(start);
      if (left_s <= 0) {
        failure = "out of time";
        break;
      }
    }
    // A cold start (no plan) is far from the solution: Ipopt's usual μ.
    const bool warm = solve > 0 || warm_start;
    const SolveResult result = solver_.Solve(problem_, x, left_s > 0 ? left_s : 0.0, warm);
    ++command.solves;
    command.iterations += result.iterations;
    command.status = result.status;
    command.active_rows = problem_.num_self_collision_constraints() + problem_.num_obstacle_constraints();
    command.candidate_rows = problem_.num_candidate_rows();
    if (!result.converged) {
      if (result.x.size() == x.size() && result.x.allFinite()) resume_ = result.x;
      failure = result.out_of_time ? "out of time" : "solver failed (Ipopt status " + std::to_string(result.status) + ")";
      break;
    }
    if (!result.x.allFinite()) {
      failure = "solver returned a non-finite point";
      break;
    }
    x = result.x;
    const NmpcProblem::RowCheck check = problem_.ActivateRows(x);
    command.violated_rows = check.violated;
    if (check.violated == 0) {
      const int added = input.obstacles ? AddUnselectedPairs(*input.obstacles, x, nlp) : 0;
      if (added == 0) {
        accepted = true;
        break;
      }
      command.added_pairs += added;
      failure = "solution comes closer than d_s to " + std::to_string(added) + " unselected obstacle pairs";
      problem_.SetInput(nlp);
      problem_.ActivateRows(x);
      continue;
    }
    failure = "solution violates " + std::to_string(check.violated) + " distance rows";
    if (check.added == 0) break;  // an active row itself is violated: no re-solve helps
  }
  if (accepted) {
    // The point must also meet its variable bounds (Ipopt keeps them up to
    // its tolerance; the guard below enforces them exactly).
    Eigen::VectorXd lo, hi;
    problem_.VariableBounds(lo, hi);
    const double slack = 1e-6;
    if (((x.array() < lo.array() - slack) || (x.array() > hi.array() + slack)).any()) {
      accepted = false;
      failure = "solution breaks a variable bound";
    }
  }
  if (!accepted) {
    Fallback(input, v_prev, failure, command);
    return finish();
  }
  plan_ = x;
  plan_age_ = 0;
  command.source = CommandSource::kController;
  FinishCommand(model_, input.q, v_prev, x.segment(problem_.v_index(0), n), Ts(), command);
  return finish();
}

}  // namespace vigil::control
