#pragma once
/// @file
/// The Cartesian NMPC of the paper as data (OCS2 style): the nonlinear
/// program of eqs. (3)–(23) with exact first and second derivatives, ready
/// for an interior-point solver. Only the solver adapter (a later file)
/// includes Ipopt.
///
/// Decision variables x = [v(0) … v(Np−1), q(1) … q(Np)] (eqs. 3–4), each
/// n = model.num_dofs() long. Constraints, in this order:
///  - dynamics (6): q(k+1) − q(k) − Ts·v(k) = 0, k = 0 … Np−1 (q(0) = q0);
///  - differential-drive bases only: no sideways platform motion,
///    −sin(q3(k))·v1(k) + cos(q3(k))·v2(k) = 0, k = 0 … Np−1 (paper, III-A);
///  - acceleration along the plan, −a_max·Ts ≤ v(k) − v(k−1) ≤ a_max·Ts,
///    k = 1 … Np−1 (the ramps (9)–(10) bound v(k) only against v0: plans
///    jumped by up to 4.3·a_max·Ts between steps, and the guard then
///    clamped the plan the robot was following). Active rows only (below):
///    all 90 rows cost 54% more time per step for the same iterations;
///  - the active distance rows, each one of
///    self-collision (14)–(16): |p_a − p_b|² ≥ (r_a + r_b)², or
///    obstacle (17)–(19), softened: |p_i − p_O|² + 2·d_min·σ ≥ d_min²,
///    d_min = r_i + r_O + d_s, for a pair that eq. (23) keeps at step k
///    (T_O ≤ k·Ts + T_safety).
/// Variable bounds: joints (7), velocities (8) with the acceleration ramps
/// (9)–(10) from the measured v0, and the terminal condition
/// |v(k)| ≤ (Np − k)·a_max·Ts: every plan ends at rest, so a plan is itself
/// a stop the safety shield can follow.
/// Objective: eq. (5) with F (11), E (12), the pose error (13), plus the
/// obstacle cost (20)–(22) over all pairs, pruned or not.
///
/// The safety distance d_s is soft (a robot that may not enter d_s of
/// obstacles on both sides locks up: a corridor, or a row violated at q0
/// bounded at its q0 value, made every solve converge to standing still):
/// each obstacle row is |p_i − p_O|² + 2·d_min·σ ≥ d_min², d_min = r_i + r_O +
/// d_s: to first order |p_i − p_O| + σ ≥ d_min, σ in metres (the squared
/// form took ~100 Ipopt iterations a step where the distance form took
/// ~120, on tests/control's static obstacle started inside d_s). Its slack
/// is 0 ≤ σ ≤ (d_min² − hard²)/(2·d_min), which takes the row down to
/// hard = r_i + r_O exactly (no penetration stays hard), with the penalty
/// slack_l1·σ + slack_l2·σ² in the cost. A pair that overlaps at q0 has
/// hard = its distance at q0: it may not overlap more. Whether a command is safe is decided after the solve
/// by the safety shield (safety/shield.h), never inside it.
///
/// Active rows. Every (step, pair) that the formulation constrains is a
/// candidate row; only those within `row_activation_m` of their bound at the
/// initial guess enter the NLP (ActivateRows), because most are far away
/// and each row costs Ipopt's linear solver time. The controller checks
/// every candidate at the solution and re-solves with the violated ones
/// added, so no constraint of the full problem is lost (NmpcController).
///
/// Changes to the paper's literal form (documented where they are made):
///  - The ramps (9)–(10) use (k + 1)·Ts: literally, v(0) would equal the
///    measured v0 and the robot could never change speed; so, v(0) is within
///    Ts·a_max of v0, the first step's acceleration limit.
///  - The reference quaternion of every step is flipped to the hemisphere of
///    the current end-effector quaternion when the input is set: q and −q
///    are the same orientation, but (13) is not sign-invariant.
///  - The barrier of eq. (21) is stated in distance units: c/h with
///    h = |p_i − p_O| − d_min [m], not c/s with s = d² − d_min² [m²] (whose
///    steepness depends on d_min: a base sphere and a finger sphere at the
///    same clearance were pushed unequally). c/h is singular at h = 0 and
///    has the wrong sign beyond it; below δ = barrier_delta_m (1 cm) it
///    continues as its second-order Taylor expansion at δ, a quadratic, so
///    the cost stays finite, smooth and growing into violation: the relaxed
///    barrier of OCS2's RelaxedBarrierPenalty, applied to c/h instead of
///    −μ·ln h.
///  - Summed over every pair at every distance, eq. (20) pulls the robot
///    off its task while obstacles are still far: 58 spheres × 10 steps of
///    c/s (the terminal one ×21; measured with the literal c/s and c_i
///    0.1) outweigh a centimetre of pose error, and
///    the end-effector drifted 7 cm before a block that was still 0.3 m
///    away (measured: `vigil bench control`, variant obstacle_cost_literal).
///    The cost ends at obstacle_cost_range_m beyond d_min instead, with
///    its value and slope going to zero there (ObstacleBarrier).
///  - c_i is 0.006 m (of c/h, in distance units), not the paper's 0.1 (of
///    c/s), and the cost reaches 0.4 m beyond d_min: a weak push with a
///    long reach. Where the end-effector need not move, the push moves the
///    platform and the arm's posture away (which costs only velocity),
///    while it pulls the end-effector off its pose in proportion to c_i.
///    `paper_human` (`vigil paper-table`, one seed, minimum true distance,
///    largest position error): c_i 0.1 ended at 0.1 m: 0.382 m, 0.36 cm;
///    0.003 at 0.4 m: 0.384 m, 0.36 cm; 0.006 at 0.4 m: 0.386 m, 0.56 cm;
///    0.02 at 0.4 m: 0.400 m, 2.18 cm (the potential field: 0.49 cm at
///    0.384 m). 0.006, not 0.003: `vigil bench control`'s approaching block
///    came to 0.039 m with 0.003, inside d_s (2 steps refused by the
///    shield), and stays at 0.060 m with 0.006.
///  - A self-collision row already violated at q0 would make the NLP
///    infeasible; its bound becomes the distance at q0. Obstacle rows have
///    their slack instead (above).

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "control/capacity_vector.h"

#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::control {

/// Weights and horizon; the defaults are the paper's Section V-A, except
/// the obstacle cost's c_i and range (file comment).
struct NmpcSettings {
  double Ts = 0.1;  ///< Sampling time [s].
  int Np = 10;      ///< Prediction steps.
  double Qv = 5.0;  ///< Velocity weight, every joint.
  double Qq = 0.01;       ///< Home-position weight, arm joints.
  double Qq_base = 0.0;   ///< Home-position weight, the omni base's x, y, yaw.
  double Qe_position = 200.0;
  double Qe_orientation = 150.0;
  double Re_factor = 100.0;  ///< R_e = Re_factor · Q_e.
  double Rq = 0.0;
  double c_obstacle = 0.006;  ///< c_i of eq. (21) [m] (the paper: 0.1, of c/s; file comment).
  double f_obstacle = 20.0;  ///< f_O of eq. (22).
  double d_safety = 0.05;    ///< d_s of eq. (18) [m]: a soft margin (file comment).
  /// The soft margin's penalty on its slack σ ≥ 0 [m]: slack_l1·σ +
  /// slack_l2·σ², an exact L1 penalty (above the rows' multipliers) plus a
  /// small quadratic term.
  double slack_l1 = 1e3;
  double slack_l2 = 1e4;
  double T_safety = 0.2;     ///< T_safety of eq. (23) [s].
  /// δ: below this clearance beyond d_min the barrier continues as its
  /// second-order Taylor expansion, a quadratic (the relaxed barrier) [m].
  double barrier_delta_m = 0.01;
  /// The obstacle cost acts on pairs closer than this beyond their d_min
  /// [m]; negative: every pair at any distance, the literal eq. (20).
  double obstacle_cost_range_m = 0.4;
  /// A candidate distance row enters the NLP once its clearance (distance
  /// minus the bound's distance) is below this at an iterate [m];
  /// negative: every candidate row, the literal formulation.
  double row_activation_m = 0.02;
};

/// One robot–obstacle sphere pair (from the monitoring's nearest pairs).
struct ObstaclePair {
  int robot_sphere = -1;
  Eigen::Vector3d p_O = Eigen::Vector3d::Zero();  ///< Obstacle centre, world [m].
  double r_O = 0.0;                               ///< [m]
  double t_reach_s = 0.0;                         ///< T_O for eq. (23).
  /// T_A − t: the obstacle can be in its cell no sooner [s] (fusion/fuse.h).
  double t_arrive_s = 0.0;
};

/// Whether an obstacle with reachability time T_O = t_reach_s and arrival
/// time T_A − t = t_arrive_s constrains prediction step k: eq. (23), the
/// robot can reach it by then (T_O ≤ k·Ts + T_safety), and with time in the
/// map, an obstacle can be in its cell by then (T_A − t ≤ k·Ts + T_safety).
inline bool ObstacleRowActive(double t_reach_s, double t_arrive_s, int k, const NmpcSettings& s) {
  const double by = k * s.Ts + s.T_safety;
  return !(t_reach_s > by) && !(t_arrive_s > by);  // NaN: active (the safe side)
}

/// What changes every control step.
struct NmpcInput {
  Eigen::VectorXd q0;  ///< Measured joint positions.
  Eigen::VectorXd v0;  ///< Measured joint velocities.
  /// y_t(k) for k = 1 … Np: (p_x, p_y, p_z, quat_w, quat_x, quat_y, quat_z).
  std::vector<Eigen::Matrix<double, 7, 1>> y_ref;
  std::vector<ObstaclePair> obstacles;
};

/// The barrier of eq. (21) for one pair, φ(s) = c/s, ended at s_range (its
/// value and slope reach zero there) and continued below s_min by its
/// second-order Taylor expansion; value and first two derivatives. The
/// problem calls it in distance units: s = h = |p_i − p_O| − d_min [m].
struct Barrier {
  double value, d1, d2;
};

class NmpcProblem {
 public:
  NmpcProblem(const robot::Model& model, const NmpcSettings& settings);

  /// Sets the step's input: bounds, references and the pruned constraints,
  /// with the candidate rows near the initial guess active, or none (false:
  /// for a caller that activates at its own start, ActivateRows).
  /// @pre sizes match the model and settings (VIGIL_DEMAND).
  void SetInput(const NmpcInput& input, bool activate_at_initial_guess = true);

  /// Variables: the trajectory [v, q] (num_trajectory_variables()) and one
  /// slack per active obstacle row, in row order.
  int num_variables() const { return num_trajectory_variables() + num_obstacle_constraints(); }
  int num_trajectory_variables() const { return 2 * settings_.Np * n_; }
  /// x for this NLP from a trajectory (or a full x of any earlier NLP:
  /// its trajectory is used): each slack the least that meets its row,
  /// within its bounds.
  Eigen::VectorXd WithSlacks(const Eigen::Ref<const Eigen::VectorXd>& x);
  /// The same into `full` (no allocation once it is sized). @pre full is not x.
  void WithSlacks(const Eigen::Ref<const Eigen::VectorXd>& x, CapacityVector& full);
  int num_constraints() const;
  /// Active rows of each kind.
  int num_self_collision_constraints() const;
  int num_obstacle_constraints() const;
  /// Every row the formulation would constrain (active or not).
  int num_candidate_rows() const { return static_cast<int>(candidates_.size()); }
  /// Rows of the non-holonomic constraint (differential-drive bases: Np).
  int num_nonholonomic_constraints() const;
  /// Active rows of the acceleration limit along the plan (of (Np − 1)·n
  /// candidates; a joint's rows enter once an iterate moves it faster than
  /// 0.4·a_max·Ts anywhere: slower, |v(k) − v(k−1)| ≤ a_max·Ts holds by
  /// itself; a solution that breaks an inactive row is re-solved).
  int num_acceleration_constraints() const;
  /// The first distance row: after dynamics, non-holonomic and acceleration rows.
  int distance_row_offset() const;

  struct RowCheck {
    int added = 0;     ///< Candidates that became active.
    int violated = 0;  ///< Candidates below their bound by more than the tolerance.
    double worst_m = 0;  ///< The deepest violation, as a distance [m] (≥ 0).
    int acceleration_violated = 0;  ///< Of `violated`: acceleration rows.
    double worst_acceleration = 0;  ///< Its largest excess over a_max·Ts [m/s or rad/s].
  };
  /// Checks every candidate row at x: activates those closer to their bound
  /// than row_activation_m, and counts the violated ones (active or not).
  /// Changes the NLP's size: call between solves.
  RowCheck ActivateRows(const Eigen::Ref<const Eigen::VectorXd>& x, double tolerance_m = 1e-4);
  /// Every acceleration row (a cold start: its guess, v = 0, says nothing
  /// about where the solution accelerates).
  void ActivateAllAccelerationRows();

  /// Index of v(k) (k = 0 … Np−1) and q(k) (k = 1 … Np) in x.
  int v_index(int k) const { return k * n_; }
  int q_index(int k) const { return (settings_.Np + k - 1) * n_; }

  void VariableBounds(CapacityVector& lower, CapacityVector& upper) const;
  void ConstraintBounds(CapacityVector& lower, CapacityVector& upper) const;
  /// A start without a previous plan: the stop along the path from v0
  /// (from rest: v = 0, q(k) = q0), with its slacks. Valid until the next
  /// call (the problem keeps its storage).
  const CapacityVector& InitialGuess();
  /// The warm start from the previous step's solution x: every v(k) and
  /// q(k) moved one step earlier, the last ones repeated (the trajectory
  /// only; WithSlacks adds them).
  Eigen::VectorXd ShiftedPlan(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  /// The same in place, on x's trajectory (its head).
  void ShiftPlan(Eigen::VectorXd& x) const;

  double Objective(const Eigen::Ref<const Eigen::VectorXd>& x);
  void Gradient(const Eigen::Ref<const Eigen::VectorXd>& x, CapacityVector& grad);
  void Constraints(const Eigen::Ref<const Eigen::VectorXd>& x, CapacityVector& g);

  /// The constraint Jacobian's fixed structure (row, column) and values.
  void JacobianStructure(std::vector<int>& rows, std::vector<int>& cols) const;
  void JacobianValues(const Eigen::Ref<const Eigen::VectorXd>& x, std::vector<double>& values);

  /// The Lagrangian Hessian σ∇²f + Σλ_j∇²g_j, lower triangle: fixed
  /// structure and values.
  void HessianStructure(std::vector<int>& rows, std::vector<int>& cols) const;
  void HessianValues(const Eigen::Ref<const Eigen::VectorXd>& x, double sigma,
                     const Eigen::Ref<const Eigen::VectorXd>& lambda,
                     std::vector<double>& values);

  const NmpcSettings& settings() const { return settings_; }
  const NmpcInput& input() const { return input_; }

 private:
  /// One distance row: self-collision between spheres a and b (b ≥ 0), or
  /// obstacle pair `a` of input_.obstacles (b = −1).
  struct Row {
    int k;  ///< Prediction step 1 … Np.
    int a, b;
    /// Self-collision: the bound on the squared distance [m²]. Obstacle:
    /// d_min = r_i + r_O + d_s, the soft bound on the distance [m].
    double lower;
    bool active;
    /// Obstacle rows: the slack's upper bound [m], (d_min² − hard²)/(2·d_min),
    /// which takes the row down to `hard_m` exactly.
    double slack_max = 0.0;
    /// Obstacle rows: the distance no solution may go below [m], contact
    /// r_i + r_O, or the distance at q0 where the spheres overlap already.
    double hard_m = 0.0;
  };
  Eigen::Vector3d RowDelta(const Row& row) const;  // p_a − p_b at data_[k − 1]
  struct PairCost {
    Eigen::Vector3d normal;  // (p_i − p_O)/|p_i − p_O|
    double distance;         // |p_i − p_O| [m]
    Barrier barrier;         // φ(h) and its derivatives in h = distance − d_min
  };
  PairCost PairBarrier(const robot::Data& d, const ObstaclePair& pair) const;
  // False where pair p's cost and its derivatives are 0 at d (well beyond
  // the cost's range: most pairs, most of the time), from the squared
  // distance alone.
  bool PairInCostRange(const robot::Data& d, size_t p) const {
    const ObstaclePair& pair = input_.obstacles[p];
    return (d.p_WS.col(pair.robot_sphere) - pair.p_O).squaredNorm() <= pair_reach_sq_[p];
  }
  std::vector<double> pair_reach_sq_;  // per pair: PairInCostRange's bound (SetInput)
  void RebuildActiveRows();
  void RebuildAccelerationRows();  // acc_active_ from acc_candidates_
  // The self-collision candidates, the first of candidates_: Np per pair.
  int num_self_candidates() const { return settings_.Np * static_cast<int>(model_.self_collision_pairs.size()); }

  // Fill data_[k − 1] at q(k) of x: the link poses and sphere centres
  // (Positions), and their Jacobians too (Kinematics). Each is computed
  // once per q(k): Ipopt evaluates the objective, constraints and their
  // derivatives at the same point in turn.
  void Positions(const Eigen::Ref<const Eigen::VectorXd>& x, int k);
  void Kinematics(const Eigen::Ref<const Eigen::VectorXd>& x, int k);
  // Sphere s's Jacobian at step k, computed on first use at this q(k)
  // (most spheres are far from every obstacle and in no active row).
  // @pre Positions(x, k).
  using SphereJacobianBlock = decltype(robot::SphereJacobian(std::declval<const robot::Model&>(),
                                                             std::declval<const robot::Data&>(), 0));
  SphereJacobianBlock SphereJacobian(int k, int s);
  Eigen::Matrix<double, 7, 1> PoseError(int k) const;  // e_t(k), eq. (13)
  double PoseWeight(int row, int k) const;             // Q_e, or R_e at k = Np

  const robot::Model& model_;
  NmpcSettings settings_;
  int n_;
  NmpcInput input_;
  Eigen::VectorXd home_weight_;  // diag Q_q
  Eigen::VectorXd q_min_, q_max_;  // the joint limits (7)
  CapacityVector guess_;  // InitialGuess' storage: the guess with its slacks,
  Eigen::VectorXd guess_trajectory_, guess_q_;  // its trajectory, and q along it
  std::vector<Row> candidates_;  // self-collision rows first: (k − 1)·P + p
  std::vector<int> active_;  // indices into candidates_, in row order (ascending)
  std::vector<int> newly_active_, merged_;  // ActivateRows' additions, and the merge's buffer
  // ActivateRows' broad phase for the self-collision rows: the model's
  // sphere pairs grouped by their two links A < B, and within a group by
  // their sphere on A. Every sphere centre of a link lies within its
  // link's `radius` of the link's first sphere (its anchor), so by the
  // triangle inequality a group's rows at step k are all farther apart
  // than the anchors' distance less both radii, and a sphere's rows than
  // its distance to B's anchor less B's radius.
  struct SelfGroup {
    int anchor_a, anchor_b;    // the first sphere of A and of B
    double radius_a, radius_b; // [m]
    double max_bound;          // the largest min_distance of its pairs [m]
    int begin, end;            // its spheres on A: self_spheres_[begin, end)
  };
  struct SelfSphere {
    int sphere;      // on link A
    int begin, end;  // its pairs: self_order_[begin, end)
  };
  std::vector<SelfGroup> self_groups_;
  std::vector<SelfSphere> self_spheres_;
  std::vector<int> self_order_;  // indices into model_.self_collision_pairs
  // Acceleration rows: candidate (k − 1)·n + i is |v(k)_i − v(k−1)_i| ≤
  // a_max·Ts; active ones in row order.
  std::vector<bool> acc_candidates_;
  std::vector<int> acc_active_;
  int num_active_self_ = 0;
  bool nonholonomic_ = false;
  std::vector<robot::Data> data_;  // per step k = 1 … Np
  robot::Data now_;                // at q0 (SetInput)
  std::vector<double> self_lower_;  // per self-collision pair: its rows' bound this step
  // HessianValues' workspace: the per-step blocks, two 3×n and a 7×n
  // products, the non-holonomic rows' mixed terms, and per robot sphere the
  // obstacle cost's summed 3×3 metric and point weights.
  std::vector<Eigen::MatrixXd> hessian_blocks_;
  Eigen::Matrix3Xd jacobian_, weighted_jacobian_;
  Eigen::Matrix<double, 7, Eigen::Dynamic> weighted_ee_;
  std::vector<double> hessian_cross_;
  std::vector<Eigen::Matrix3d> sphere_metric_;
  std::vector<Eigen::Vector3d> sphere_weight_;
  std::vector<bool> sphere_touched_;
  std::vector<int> touched_spheres_;
  // What data_[k − 1] holds: the q(k) it was computed at (empty: nothing
  // yet) and whether its Jacobians are filled.
  std::vector<Eigen::VectorXd> data_q_;
  std::vector<bool> data_jacobians_;                 // the end-effector's
  std::vector<std::vector<bool>> sphere_jacobians_;  // per step and sphere
};

/// What a solve of the NLP returned, from either backend (control/
/// ipopt_solver.h, control/sqp_solver.h).
struct SolveResult {
  bool converged = false;  ///< The backend's KKT test passed at x.
  bool out_of_time = false;
  int status = 0;          ///< Ipopt's ApplicationReturnStatus, or SqpStatus.
  int iterations = 0;      ///< Ipopt iterations, or QPs solved.
  int qp_iterations = 0;   ///< SQP: interior-point iterations over its QPs.
  int qp_resolves = 0;     ///< SQP: QPs solved again, tighter, for a step with no descent.
  int qp_dense_iterations = 0;  ///< SQP: interior-point iterations on the dense system (horizon_qp.h).
  double wall_ms = 0.0;
  double objective = 0.0;
  CapacityVector x;        ///< The last iterate (check converged before use).
  std::string message;
};

/// s_range: where the cost ends (+inf: the plain c/s).
Barrier ObstacleBarrier(double s, double c, double s_min,
                        double s_range = std::numeric_limits<double>::infinity());

}  // namespace vigil::control
