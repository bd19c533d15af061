#pragma once
/// @file
/// One interface for every controller Vigil can run in the loop: the NMPC
/// of the paper and the two baselines it is compared with
/// (control/baselines.h). Each step takes the measured joint state, the
/// reference poses of the next Np steps and the current obstacle spheres,
/// and proposes the joint velocities for the next Ts, already within the
/// command guard's limits (safety/command_guard.h). A proposal is only a
/// proposal: the safety shield (safety/shield.h, applied by ApplyShield
/// below and by the pipeline) decides what is executed.
///
/// The NMPC's real-time guard: Ipopt gets a wall-clock budget (default
/// 0.8·Ts). When it fails, runs out of time, or returns a point that breaks
/// a constraint of the full problem, the NMPC proposes the rest of its
/// previous plan while one is left, or else braking. Whether either is
/// safe is the shield's question, not the controller's.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "safety/command_guard.h"
#include "safety/shield.h"
#include "control/ipopt_solver.h"
#include "control/nmpc_problem.h"
#include "control/obstacle_selection.h"
#include "control/sqp_solver.h"
#include "fusion/nearest_obstacles.h"
#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::control {

struct ControllerInput {
  double time_s = 0.0;
  Eigen::VectorXd q;  ///< Measured joint positions (base: world x, y, yaw).
  Eigen::VectorXd v;  ///< Measured joint velocities (the command in force).
  /// y_t(k), k = 1 … Np: (p, quat w x y z) of the end-effector reference at
  /// time_s + k·Ts. Fewer entries: the last one is held.
  std::vector<Eigen::Matrix<double, 7, 1>> y_ref;
  /// The current obstacle spheres with their T_O; null or empty: none.
  const fusion::NearestObstacles* obstacles = nullptr;
};

/// What a controller proposed.
enum class ProposalKind {
  kSolve,         ///< The controller's own result (an NMPC solve, a baseline law).
  kPreviousPlan,  ///< NMPC fallback: the next step of the last good plan.
  kBraking,       ///< Fallback: every joint slows down at a_max.
};
std::string_view ToString(ProposalKind kind);

struct ControlCommand {
  /// Joint velocities for the next Ts, every joint (a planar base's first
  /// three: world-frame v1, v2 and the yaw rate v3). Within every limit.
  /// After ApplyShield: what the shield executes; before: the proposal.
  Eigen::VectorXd v;
  /// The controller's proposal (through the guard): NmpcController sets it
  /// with v, ApplyShield keeps it while v becomes what the shield executes.
  Eigen::VectorXd proposed;
  /// The platform's command in its own frame (eq. 24) of v; zero without a base.
  safety::PlatformVelocity platform;
  ProposalKind proposal = ProposalKind::kSolve;
  std::string reason;   ///< Why the controller fell back (empty otherwise).
  safety::GuardReport guard;  ///< What the command guard changed in the proposal.
  /// The shield's decision: source (controller / failsafe), why, and
  /// whether the executed command's failsafe verified.
  safety::ShieldReport shield;
  int status = 0;       ///< The last solve's status (NMPC): Ipopt's, or SqpStatus with solver: sqp.
  int iterations = 0;   ///< Ipopt iterations (SQP: QPs), summed over this step's solves.
  int qp_iterations = 0;  ///< SQP: interior-point iterations over its QPs.
  int qp_resolves = 0;    ///< SQP: QPs solved again for a step with no descent.
  int qp_dense_iterations = 0;  ///< SQP: interior-point iterations on the dense system.
  int solves = 0;       ///< Solves this step (re-solves add rows that were violated).
  int active_rows = 0;  ///< Distance rows in the last solve.
  int candidate_rows = 0;
  int violated_rows = 0;  ///< Candidate rows the last solution broke (> 1e-4 m).
  /// Pairs added to the selection because a solution brought a robot sphere
  /// closer than d_s to an obstacle sphere the selection had not paired it with.
  int added_pairs = 0;
  double step_ms = 0.0;   ///< Wall time of the controller's step (the shield's: shield.verify_ms).

  /// The controller fell back (its proposal is no solve of its own).
  bool is_fallback() const { return proposal != ProposalKind::kSolve; }
  /// The shield refused the proposal and executed its failsafe.
  bool is_failsafe() const { return shield.source == safety::Source::kFailsafe; }
  /// The arm's joint velocities (the joints after a planar base).
  Eigen::VectorXd arm(const robot::Model& model) const;
};

/// The shield's decision on a controller's proposal: command.proposed keeps
/// the proposal, command.v and command.platform become what the shield
/// executes from the input's measured state, command.shield why.
void ApplyShield(safety::Shield& shield, const robot::Model& model, const ControllerInput& input,
                 ControlCommand& command);

/// The shield's options that follow from a controller: its Ts.
safety::ShieldOptions ShieldOptionsFor(const class Controller& controller);

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string_view name() const = 0;
  /// Steps per prediction horizon the controller reads from y_ref.
  virtual int horizon() const = 0;
  virtual double Ts() const = 0;
  virtual ControlCommand Step(const ControllerInput& input) = 0;
  /// The same into `command`, replacing it; a controller may keep its
  /// storage (NmpcController does: no allocation in its step). The
  /// pipeline and the benchmark call this one.
  virtual void Step(const ControllerInput& input, ControlCommand& command) { command = Step(input); }
  /// Forgets any plan (a new run).
  virtual void Reset() {}
};

/// Which backend solves the NLP: the SQP written for its structure
/// (control/sqp_solver.h) or Ipopt (the reference). kAuto, the default:
/// the SQP, or Ipopt for a differential-drive base (its non-holonomic rows
/// are equalities, which the SQP does not take). The controller resolves
/// it at construction (NmpcController::options()).
enum class NmpcSolver { kAuto, kIpopt, kSqp };

struct NmpcControllerOptions {
  NmpcSettings nmpc;
  NmpcSolver solver = NmpcSolver::kAuto;
  IpoptOptions ipopt;  ///< Its wall_budget_s is unused: budget_fraction rules.
  SqpOptions sqp;      ///< The same.
  ObstacleSelection selection = ObstacleSelection::kCase4;
  /// The step's wall-clock budget as a fraction of Ts (the guard's 0.8·Ts);
  /// ≤ 0: none.
  double budget_fraction = 0.8;
  /// Solves per step at most: the first, plus re-solves with the rows its
  /// solution violated.
  int max_solves = 3;
};

class NmpcController : public Controller {
 public:
  /// The model must outlive the controller.
  NmpcController(const robot::Model& model, const NmpcControllerOptions& options = {});

  std::string_view name() const override { return "nmpc"; }
  int horizon() const override { return options_.nmpc.Np; }
  double Ts() const override { return options_.nmpc.Ts; }
  ControlCommand Step(const ControllerInput& input) override;
  /// The same into `command`, whose storage it keeps: with solver sqp, a
  /// step whose problem sizes earlier steps have seen allocates nothing
  /// (tests/control/allocation_test.cc).
  void Step(const ControllerInput& input, ControlCommand& command) override;
  void Reset() override;

  const NmpcControllerOptions& options() const { return options_; }
  /// Changes the step's wall-clock budget (a fraction of Ts; ≤ 0: none).
  void set_budget_fraction(double fraction) { options_.budget_fraction = fraction; }
  /// The last accepted plan x (empty before the first).
  const CapacityVector& plan() const { return plan_; }
  const NmpcProblem& problem() const { return problem_; }

 private:
  // The fallback proposal: the previous plan's next step while one is
  // left, else braking.
  void Fallback(const ControllerInput& input, const Eigen::VectorXd& v_prev, std::string_view reason,
                ControlCommand& command);
  // The selection's pairs are the nearest at q0 (Section V-B); along the
  // plan another obstacle sphere may come closer. Adds to nlp, as new
  // pairs, every robot sphere and nearest obstacle sphere that x's poses
  // bring closer than d_s and that eq. (23) does not prune; returns how many.
  // `nearest`: each sphere's nearest obstacle at q0. In the same pass over
  // x's poses, marks in near_ which of nlp's pairs from `first` on (those
  // outside the selection: carried or added) some pose brings within the
  // obstacle cost's range of d_s, where the pair's cost acts (d_s alone
  // without a range): CarryPairs' input once x is accepted.
  int AddUnselectedPairs(const fusion::NearestObstacles& obstacles, const std::vector<fusion::SpherePair>& nearest,
                         const Eigen::VectorXd& x, size_t first, NmpcInput& nlp);
  // Adds to nlp the carried pairs whose obstacle sphere is still in
  // `obstacles` (the same centre) and that nlp does not hold, with this
  // step's T_O and T_A; returns how many.
  int AddCarriedPairs(const fusion::NearestObstacles& obstacles, NmpcInput& nlp) const;
  // The next step's carried pairs: nlp's pairs from `first` on that the
  // last AddUnselectedPairs, on the accepted plan, marked in near_.
  void CarryPairs(const NmpcInput& nlp, size_t first);
  // Whether nlp pairs the same robot sphere with the same obstacle centre.
  static bool HoldsPair(const NmpcInput& nlp, const ObstaclePair& pair);

  const robot::Model& model_;
  NmpcControllerOptions options_;
  NmpcProblem problem_;
  IpoptSolver solver_;
  SqpSolver sqp_;
  robot::Data data_;
  mutable robot::Data check_data_;
  CapacityVector plan_;    // the last accepted solution
  // The last iterate of a solve that ran out of time or iterations: never
  // commanded, only the next step's starting point when there is no plan
  // (else a hard cold start that times out would time out on every step).
  CapacityVector resume_;
  int plan_age_ = 0;       // steps since it was accepted
  // Pairs outside the selection (robot sphere, obstacle centre) that a
  // step had to add and whose cost still acts along the last accepted
  // plan: the next step starts with them. Without them its first solve,
  // blind to the pair's cost, came within d_s again and the step solved
  // twice (static case 1, SQP: 63 of 200 steps; carried, 8).
  std::vector<std::pair<int, Eigen::Vector3d>> carried_;
  std::vector<char> near_;  // AddUnselectedPairs' per-pair flags for CarryPairs
  Eigen::VectorXd last_command_;
  const Eigen::VectorXd zero_;  // braking's request
  // Step's storage, kept between steps (no allocation in a steady state).
  Eigen::VectorXd v_prev_;
  NmpcInput nlp_;
  std::vector<fusion::SpherePair> nearest_;  // each sphere's nearest obstacle at q0
  SelectionWorkspace selection_;
  Eigen::VectorXd x_, start_x_;            // the iterate's trajectory, and the step's start
  CapacityVector x0_, lower_, upper_;      // the iterate with its slacks, the variables' bounds
  SolveResult result_;
  std::string failure_;  // Step's fallback reason
};

/// True when y_ref has at least one entry and every one is finite with a
/// quaternion of usable length (> 0.5; it is normalised before use).
bool ReferenceUsable(const std::vector<Eigen::Matrix<double, 7, 1>>& y_ref);

/// Fills command.v from a requested velocity through the guard, and the
/// platform command from it (shared by every controller).
void FinishCommand(const robot::Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                   const Eigen::Ref<const Eigen::VectorXd>& requested, double Ts, ControlCommand& command);

}  // namespace vigil::control
