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

std::string_view ToString(ProposalKind kind) {
  switch (kind) {
    case ProposalKind::kSolve: return "solve";
    case ProposalKind::kPreviousPlan: return "previous_plan";
    case ProposalKind::kBraking: return "braking";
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

namespace {
// Eq. (24) at `yaw`; zero without a planar base or a finite yaw.
safety::PlatformVelocity PlatformOf(const robot::Model& model, double yaw, const Eigen::VectorXd& v) {
  if (!robot::HasPlanarBase(model.base) || !std::isfinite(yaw)) return {};
  return safety::PlatformCommand(yaw, v[0], v[1], v[2]);
}
}  // namespace

void FinishCommand(const robot::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                   const Eigen::Ref<const Eigen::VectorXd>& requested, double Ts, ControlCommand& command) {
  safety::SafeVelocity(model, q, v_prev, requested, Ts, command.v, &command.guard);
  if (robot::HasPlanarBase(model.base)) command.platform = PlatformOf(model, std::isfinite(q[2]) ? q[2] : 0.0, command.v);
}

void ApplyShield(safety::Shield& shield, const robot::Model& model, const ControllerInput& input,
                 ControlCommand& command) {
  // The yaw for eq. (24): measured, else where the shield predicted the
  // robot to be now; without either, the platform command is zero (no yaw
  // to turn the world-frame command with).
  double yaw = std::numeric_limits<double>::quiet_NaN();
  if (robot::HasPlanarBase(model.base)) {
    const Eigen::VectorXd& predicted = shield.predicted_q();
    yaw = std::isfinite(input.q[2]) ? input.q[2] : predicted.size() == input.q.size() ? predicted[2] : yaw;
  }
  command.proposed = command.v;
  shield.Step(input.q, input.v, command.proposed, input.obstacles, command.v, &command.shield);
  command.platform = PlatformOf(model, yaw, command.v);
}

safety::ShieldOptions ShieldOptionsFor(const Controller& controller) {
  safety::ShieldOptions options;
  options.Ts = controller.Ts();
  return options;
}

NmpcController::NmpcController(const robot::Model& model, const NmpcControllerOptions& options)
    : model_(model),
      options_(options),
      problem_(model, options.nmpc),
      solver_(options.ipopt),
      sqp_(options.sqp),
      data_(model),
      check_data_(model),
      last_command_(Eigen::VectorXd::Zero(model.num_dofs())),
      zero_(Eigen::VectorXd::Zero(model.num_dofs())) {
  VIGIL_DEMAND(options.max_solves >= 1, "NMPC needs max_solves >= 1");
  if (options_.solver == NmpcSolver::kAuto) {
    options_.solver = model.base == robot::BaseType::kDifferential ? NmpcSolver::kIpopt : NmpcSolver::kSqp;
  }
  if (options_.solver == NmpcSolver::kSqp && model.base == robot::BaseType::kDifferential) {
    throw InputError("nmpc solver sqp: differential-drive bases are not supported (their non-holonomic rows are "
                     "equalities; use solver: ipopt)");
  }
}

void NmpcController::Reset() {
  plan_.resize(0);
  resume_.resize(0);
  plan_age_ = 0;
  last_command_.setZero();
  carried_.clear();
}

bool NmpcController::HoldsPair(const NmpcInput& nlp, const ObstaclePair& pair) {
  return std::any_of(nlp.obstacles.begin(), nlp.obstacles.end(), [&](const ObstaclePair& p) {
    return p.robot_sphere == pair.robot_sphere && p.p_O == pair.p_O;
  });
}

int NmpcController::AddCarriedPairs(const fusion::NearestObstacles& obstacles, NmpcInput& nlp) const {
  int added = 0;
  for (const auto& [i, p] : carried_) {
    const int o = obstacles.NearestWithin(p, 0.0).first;
    if (o < 0) continue;  // the obstacle sphere is gone
    const ObstaclePair pair = PairWith(options_.selection, obstacles, i, o);
    if (HoldsPair(nlp, pair)) continue;
    nlp.obstacles.push_back(pair);
    ++added;
  }
  return added;
}

void NmpcController::CarryPairs(const NmpcInput& nlp, size_t first) {
  carried_.clear();
  for (size_t e = first; e < nlp.obstacles.size(); ++e) {
    if (near_[e - first]) carried_.push_back({nlp.obstacles[e].robot_sphere, nlp.obstacles[e].p_O});
  }
}

int NmpcController::AddUnselectedPairs(const fusion::NearestObstacles& obstacles,
                                       const std::vector<fusion::SpherePair>& nearest, const Eigen::VectorXd& x,
                                       size_t first, NmpcInput& nlp) {
  const int n = model_.num_dofs();
  const NmpcSettings& s = options_.nmpc;
  const double r_O = obstacles.radius_m();
  // Where a pair's cost (and its row) can act: within the cost's range of
  // d_s (NmpcProblem::PairInCostRange), or d_s itself without one.
  const double reach = s.d_safety + std::max(s.obstacle_cost_range_m, 0.0);
  const size_t held = nlp.obstacles.size();
  near_.assign(held > first ? held - first : 0, 0);
  int added = 0;
  for (int k = 1; k <= s.Np; ++k) {
    robot::ForwardKinematics(model_, check_data_, x.segment(problem_.q_index(k), n));
    robot::ComputeSphereCentres(model_, check_data_);
    for (size_t e = first; e < held; ++e) {
      const ObstaclePair& pair = nlp.obstacles[e];
      const double d = (check_data_.p_WS.col(pair.robot_sphere) - pair.p_O).norm() -
                       model_.spheres[pair.robot_sphere].radius - pair.r_O;
      if (d < reach) near_[e - first] = 1;
    }
    for (int i = 0; i < model_.num_spheres(); ++i) {
      // No obstacle comes nearer to the sphere at q(k) than its nearest at
      // q0 (data_) less how far the sphere moved.
      const double moved = (check_data_.p_WS.col(i) - data_.p_WS.col(i)).norm();
      if (nearest[i].distance_m - moved >= s.d_safety) continue;
      const auto [o, d] = obstacles.Nearest(check_data_.p_WS.col(i));
      if (o < 0 || d - model_.spheres[i].radius - r_O >= s.d_safety - 1e-4) continue;
      const ObstaclePair pair = PairWith(options_.selection, obstacles, i, o);
      if (!ObstacleRowActive(pair.t_reach_s, pair.t_arrive_s, k, s)) continue;
      if (HoldsPair(nlp, pair)) continue;
      nlp.obstacles.push_back(pair);
      ++added;
    }
  }
  return added;
}

void NmpcController::Fallback(const ControllerInput& input, const Eigen::VectorXd& v_prev,
                              std::string_view reason, ControlCommand& command) {
  command.reason.assign(reason);  // within its kept capacity: no allocation
  const int n = model_.num_dofs();
  const int next = plan_age_ + 1;  // the plan's v(next) is this step's command
  if (plan_.size() && next < options_.nmpc.Np && input.q.allFinite()) {
    command.proposal = ProposalKind::kPreviousPlan;
    FinishCommand(model_, input.q, v_prev, plan_.segment(problem_.v_index(next), n), Ts(), command);
    plan_age_ = next;
  } else {
    command.proposal = ProposalKind::kBraking;
    FinishCommand(model_, input.q, v_prev, zero_, Ts(), command);
    plan_.resize(0);
  }
}

ControlCommand NmpcController::Step(const ControllerInput& input) {
  ControlCommand command;
  Step(input, command);
  return command;
}

void NmpcController::Step(const ControllerInput& input, ControlCommand& command) {
  const auto start = Clock::now();
  const int n = model_.num_dofs();
  const int Np = options_.nmpc.Np;
  {
    // A fresh command that keeps its vectors' and strings' storage.
    ControlCommand fresh;
    fresh.v.swap(command.v);  // overwritten below on every path
    fresh.proposed.swap(command.proposed);  // likewise (finish: the proposal)
    fresh.reason.swap(command.reason);
    fresh.reason.clear();
    fresh.guard.what.swap(command.guard.what);
    fresh.guard.what.clear();
    fresh.shield.reason.swap(command.shield.reason);
    fresh.shield.reason.clear();
    fresh.shield.guard.what.swap(command.shield.guard.what);
    fresh.shield.guard.what.clear();
    command = std::move(fresh);
  }
  VIGIL_DEMAND(input.q.size() == n && input.v.size() == n, "controller input sized as the model");
  // The command in force: the measured velocity, or the last command when
  // the measurement is unusable.
  v_prev_ = input.v.allFinite() ? input.v : last_command_;
  const Eigen::VectorXd& v_prev = v_prev_;
  const auto finish = [&]() {
    last_command_ = command.v;
    // The proposal, into the kept storage: never a stale one from another
    // step, and ApplyShield's copy of it then allocates nothing.
    command.proposed = command.v;
    command.step_ms = 1e3 * Seconds(start);
  };

  if (!input.q.allFinite()) {
    Fallback(input, v_prev, "non-finite joint state", command);
    finish();
    return;
  }
  if (!ReferenceUsable(input.y_ref)) {
    Fallback(input, v_prev, "missing or non-finite reference", command);
    finish();
    return;
  }

  robot::ForwardKinematics(model_, data_, input.q);
  robot::ComputeSphereCentres(model_, data_);
  NmpcInput& nlp = nlp_;
  nlp.q0 = input.q;
  nlp.v0 = v_prev;
  nlp.y_ref.resize(Np);
  for (int k = 0; k < Np; ++k) {
    nlp.y_ref[k] = input.y_ref[std::min<size_t>(k, input.y_ref.size() - 1)];
    nlp.y_ref[k].tail<4>().normalize();
  }
  // Each sphere's nearest obstacle at q0: the selection's start, and the
  // bound that spares AddUnselectedPairs most of its queries.
  std::vector<fusion::SpherePair>& nearest = nearest_;
  nearest.clear();
  nlp.obstacles.clear();
  if (input.obstacles) {
    input.obstacles->PerSphere(model_, data_, nearest);
    SelectObstacles(options_.selection, model_, nearest, *input.obstacles, nlp.obstacles, selection_);
  }
  const size_t selected = nlp.obstacles.size();
  if (input.obstacles) AddCarriedPairs(*input.obstacles, nlp);
  problem_.SetInput(nlp, false);  // rows: activated at the start point below

  // Warm start: the last plan, one step on per step since it was made.
  // x: the trajectory [v, q]; each solve adds the slacks of its NLP.
  const int traj = problem_.num_trajectory_variables();
  Eigen::VectorXd& x = x_;
  bool warm_start = false;
  const bool fresh_plan = plan_.size() && plan_age_ == 0;  // the last step solved
  if (plan_.size()) {
    x = plan_;
    for (int s = 0; s <= plan_age_; ++s) problem_.ShiftPlan(x);
    warm_start = true;
  } else if (resume_.size() == traj) {
    x = resume_;  // the robot braked meanwhile, from rest: where the iterate left off
    warm_start = true;
  } else {
    x = problem_.InitialGuess().head(traj);
  }
  const bool resumed = resume_.size() > 0 && !plan_.size();
  resume_.resize(0);
  // The rows near the start point; and unless it is the last step's plan,
  // those near the initial guess (the stop from v0) too, where an older
  // plan or the braking robot may be headed.
  if (!fresh_plan) problem_.ActivateRows(problem_.InitialGuess());
  problem_.ActivateRows(x);
  // Without a plan (a cold start, or resuming one) the guess says little
  // about where the solution accelerates: every acceleration row.
  if (!warm_start || resumed) problem_.ActivateAllAccelerationRows();

  const double budget_s = options_.budget_fraction > 0 ? options_.budget_fraction * Ts() : 0.0;
  bool accepted = false;
  // Why the step falls back, built into storage kept between steps (a
  // message longer than the short-string buffer allocated on every step
  // that re-solved).
  std::string& failure = failure_;
  failure.clear();
  start_x_ = x;
  bool restarted = false, restarting = false;
  for (int solve = 0; solve < options_.max_solves; ++solve) {
    double left_s = -1.0;  // no budget
    if (budget_s > 0) {
      left_s = budget_s - Seconds(start);
      if (left_s <= 0) {
        failure = "out of time";
        break;
      }
    }
    // The last step's plan one step on starts near the solution. An older
    // plan, an unconverged iterate, or this step's solution that breaks the
    // rows just added is further from it; a cold start (no plan) far:
    // Ipopt's usual μ.
    // A restart begins at the step's start point again: started as the
    // first solve was.
    const bool at_start = solve == 0 || restarting;
    restarting = false;
    const IpoptSolver::Start from = at_start && fresh_plan   ? IpoptSolver::Start::kNearSolution
                                    : !at_start || warm_start ? IpoptSolver::Start::kResumed
                                                              : IpoptSolver::Start::kCold;
    const double budget = left_s > 0 ? left_s : 0.0;
    problem_.WithSlacks(x, x0_);
    if (options_.solver == NmpcSolver::kSqp) {
      sqp_.Solve(problem_, x0_, budget, result_);
    } else {
      result_ = solver_.Solve(problem_, x0_, budget, from);
    }
    const SolveResult& result = result_;
    ++command.solves;
    command.iterations += result.iterations;
    command.qp_iterations += result.qp_iterations;
    command.qp_resolves += result.qp_resolves;
    command.qp_dense_iterations += result.qp_dense_iterations;
    command.status = result.status;
    command.active_rows = problem_.num_self_collision_constraints() + problem_.num_obstacle_constraints();
    command.candidate_rows = problem_.num_candidate_rows();
    if (!result.converged) {
      // A re-solve (rows or pairs added) starts from the last solution,
      // which the new rows may make a poor point to linearise at (it can
      // lie deep inside a pair just added: an SQP's QP there failed to
      // converge in 60 iterations). Once per step, such a failure is
      // solved again from the step's own start point.
      if (solve > 0 && !result.out_of_time && !restarted) {
        restarted = restarting = true;
        x = start_x_;
        problem_.ActivateRows(x);
        if (!warm_start || resumed) problem_.ActivateAllAccelerationRows();
        --solve;
        continue;
      }
      if (result.x.size() >= traj && result.x.allFinite()) resume_ = result.x.head(traj);
      if (result.out_of_time) {
        failure = "out of time";
      } else if (options_.solver == NmpcSolver::kSqp) {
        failure.assign("SQP failed: ").append(result.message);
      } else {
        failure.assign("solver failed (Ipopt status ").append(std::to_string(result.status)).append(")");
      }
      break;
    }
    if (!result.x.allFinite()) {
      failure = "solver returned a non-finite point";
      break;
    }
    x = result.x.head(traj);
    const NmpcProblem::RowCheck check = problem_.ActivateRows(x);
    command.violated_rows = check.violated;
    if (check.violated == 0) {
      const int added = input.obstacles ? AddUnselectedPairs(*input.obstacles, nearest, x, selected, nlp) : 0;
      if (added == 0) {
        accepted = true;
        break;
      }
      command.added_pairs += added;
      failure.assign("solution comes closer than d_s to ")
          .append(std::to_string(added))
          .append(" unselected obstacle pairs");
      problem_.SetInput(nlp);  // with the rows near the initial guess
      problem_.ActivateRows(x);
      continue;
    }
    failure.assign("solution violates ")
        .append(std::to_string(check.violated - check.acceleration_violated))
        .append(" distance rows (by up to ")
        .append(std::to_string(check.worst_m))
        .append(" m) and ")
        .append(std::to_string(check.acceleration_violated))
        .append(" acceleration rows (by up to ")
        .append(std::to_string(check.worst_acceleration))
        .append(")");
    if (check.added == 0) break;  // an active row itself is violated: no re-solve helps
  }
  if (accepted) {
    // The point must also meet its variable bounds (Ipopt keeps them up to
    // its tolerance; the guard below enforces them exactly).
    CapacityVector &lo = lower_, &hi = upper_;
    problem_.VariableBounds(lo, hi);
    const double slack = 1e-6;
    if (((x.array() < lo.head(traj).array() - slack) || (x.array() > hi.head(traj).array() + slack)).any()) {
      accepted = false;
      failure = "solution breaks a variable bound";
    }
  }
  if (!accepted) {
    Fallback(input, v_prev, failure, command);
    finish();
    return;
  }
  plan_ = x;
  plan_age_ = 0;
  CarryPairs(nlp, selected);
  command.proposal = ProposalKind::kSolve;
  FinishCommand(model_, input.q, v_prev, x.segment(problem_.v_index(0), n), Ts(), command);
  finish();
}

}  // namespace vigil::control
