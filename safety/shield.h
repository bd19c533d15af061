#pragma once
/// @file
/// The safety shield: the one place where Vigil decides whether a command
/// may be executed. Every controller (the NMPC, the potential field,
/// separation monitoring) only proposes; the shield disposes (the Simplex
/// pattern, as sara-shield verifies its failsafe trajectories).
///
/// THE INVARIANT. After every executed command, the robot holds a verified
/// failsafe: a stop from the state the command leads to, ending at rest,
/// that
///  (a) keeps every joint within its position, velocity and acceleration
///      limits (|v| ≤ v_max, |Δv| ≤ a_max·Ts per step, q_min ≤ q ≤ q_max);
///  (b) keeps every self-collision pair apart (|p_a − p_b| ≥ r_a + r_b);
///  (c) keeps every robot sphere at least margin_m (d_s) from every obstacle
///      sphere whose obstacle can be in its cell by the time the robot
///      sphere passes it: time-indexed, a sphere during [t_j, t_j+1] against
///      the cells with T_A − t ≤ t_j+1 (fusion/fuse.h's arrival-time field).
///      A sphere that starts within d_s of a cell that can hold an obstacle
///      before the motion ends (the map grew next to it, the robot was
///      placed there, a corridor narrower than the robot plus 2·d_s) may
///      move, with d_s soft for it, as in the NLP: a cell it overlaps at
///      the start may not be entered deeper; every other cell is held at
///      max(c0 − inside_margin_step_m, min(c0, d_s/2)), c0 its start
///      clearance to the cells it does not overlap that can be occupied
///      now (a cell that can only arrive later, and starts nearer, is held
///      at the same of its own start clearance instead). These bounds hold
///      at every checked position (on the chord of each sub-step, exact);
///      between them the path may dip below them by its deviation from the
///      chord, but never into a cell it did not start in. So it never
///      touches a cell it did not touch, and its clearance never falls
///      below min(c0, d_s/2) however many steps it takes, up to a rounding
///      allowance of 10 nm a step (a margin it already lacked held the
///      robot still for ever; the step allows for the bumps of a wall of
///      cell spheres along the path). Relaxed is per sphere: a robot whose
///      spheres are all outside d_s still cannot drive into a corridor
///      narrower than the robot plus 2·d_s.
/// A robot at rest moves into nothing: steps of zero velocity are not
/// checked against obstacles (a person who walks into a robot at rest is
/// outside what a controller can prevent).
/// The verification rolls out what the robot executes: the command guard's
/// output from the measured state (safety/command_guard.h), not a plan's
/// poses. Between samples each sphere is checked at sub-steps no more than
/// about max_step_m apart. A bound L on the length of its path over a
/// sub-step (the straight translation of the leading prismatic joints plus
/// Σ|Δq_i|·ρ_i, ρ_i its distance to joint i's axis) places every point of
/// the path within L/2 of the midpoint of its ends: the sphere is grown by
/// that. Near an obstacle it is checked as a capsule around the chord,
/// grown by the path's deviation from the chord: the smaller of
/// √(L² − c²)/2 (the ellipsoid with the ends as foci, c the chord's length)
/// and M/8, M a bound on the path's curvature |d²p/dτ²| from the joint
/// motion (SubStepDeviation; its derivation in shield.cc). The first is
/// millimetres for a base that drives and turns, the second hundredths of
/// one; both are 0 for a straight path.
///
/// THE STOP. The failsafe scales every joint by one common time scaling,
/// v(t_j) = v·(1 − j/m), m whole steps, the fewest that keep every joint
/// within a_max·Ts per step: the robot stops on the line in joint space it
/// was moving along, not each joint on its own (a base that braked alone
/// at its a_max would leave the path that was checked).
///
/// THE DECISION, each step:
///  1. the proposal through the guard, then its stop: verified → executed
///     (source kController), and this stop becomes the held failsafe;
///  2. else (source kFailsafe; the reason says why the proposal was
///     refused) the first of these that verifies against the new map, from
///     the measured state — neither accelerates:
///     a. the held failsafe, as verified, while the guard lets its next step
///        through unchanged (the robot is where it was predicted);
///     b. the stop along the path from the measured velocity (a robot at
///        rest stays at rest);
///  3. if neither verifies, an assumption has broken (an obstacle is where
///     the field said none could be): the first candidate is still
///     executed (it is the stop along the path) and reported unverified.
/// Without a finite joint state the held failsafe continues as verified
/// (reported unverified); with neither a velocity measurement nor a
/// command since the reset, the stop is from rest, reported unverified.
///
/// THE ASSUMPTIONS (the README's "Why Vigil does not drive into an
/// obstacle" says what happens when each breaks):
///  - no obstacle moves faster than v_h (the field's obstacle speed);
///  - every obstacle is covered: the sensors see it, or the space it is in
///    is unknown (never proven free) — the monitoring's claim;
///  - the map is no older than its spheres allow (Pipeline ages them);
///  - the robot executes each command within one step (kinematic control:
///    the measured velocity is the command in force);
///  - the sphere model contains the robot, and the obstacle spheres their
///    cells;
///  - the obstacle spheres cover arrivals over the failsafe's duration
///    (NearestObstacles::horizon_s; a longer stop is not verified).

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fusion/nearest_obstacles.h"
#include "robot/kinematics.h"
#include "robot/model.h"
#include "safety/command_guard.h"

namespace vigil::safety {

struct ShieldOptions {
  double Ts = 0.1;         ///< Control period [s].
  double margin_m = 0.05;  ///< d_s: the clearance kept to every obstacle sphere [m].
  /// Sub-steps of the check: no sphere moves more than this between two
  /// checked positions [m].
  double max_step_m = 0.03;
  /// How much closer than it started a sphere that is already inside
  /// margin_m may come in one checked motion (rule (c)) [m].
  double inside_margin_step_m = 0.01;
};

/// Joint velocities, one per control period, starting now.
using VelocitySequence = std::vector<Eigen::VectorXd>;

/// The stop along the path from velocity v (common time scaling; file
/// comment): v·(1 − j/m), j = 1 … m, the last one zero. Empty when v is
/// zero; a non-finite v gives an empty stop (the guard never lets one
/// through).
VelocitySequence StopAlongPath(const robot::Model& model, const Eigen::VectorXd& v, double Ts);
/// Its length m: the fewest whole steps that keep every joint within
/// a_max·Ts (0 for a zero or non-finite v); step j is v·StopScale(j, m).
int StopSteps(const robot::Model& model, const Eigen::VectorXd& v, double Ts);
/// 1 − j/m: the stop's step j of m as a fraction of v (the last one, j = m,
/// is zero; StopAlongPath sets it exactly to +0).
inline double StopScale(int j, int m) { return 1.0 - static_cast<double>(j) / m; }

/// A bound on how far sphere s's centre strays from the chord ab over one
/// sub-step of joint motion dq, linear in the joints (a, axis_prev,
/// origin_prev: the centre and the joint axes at its start; b, data: at
/// its end, after ComputeSphereCentres): the smaller of the ellipsoid
/// bound from the path's length and the curvature bound (shield.cc). What
/// VerifyMotion grows the capsule around the chord by; exposed for its test.
double SubStepDeviation(const robot::Model& model, int s, const Eigen::VectorXd& dq, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b, const Eigen::Matrix3Xd& axis_prev, const Eigen::Matrix3Xd& origin_prev,
                        const robot::Data& data);

/// The curvature bound alone (M/8, shield.cc), the second of the two that
/// SubStepDeviation takes the smaller of; exposed for its test.
double CurvatureDeviationBound(const robot::Model& model, int s, const Eigen::VectorXd& dq, const Eigen::Vector3d& a,
                               const Eigen::Matrix3Xd& axis_prev, const Eigen::Matrix3Xd& origin_prev);

/// The result of checking one motion.
struct Verification {
  bool ok = false;
  std::string why;  ///< The first rule it breaks (empty when ok).
  /// The smallest obstacle clearance along it, less the sub-step growth [m]
  /// (+inf with no obstacle sphere within reach).
  double clearance_m = std::numeric_limits<double>::infinity();
  int positions = 0;  ///< Sphere-model positions checked.
};

/// VerifyMotion's buffers, kept by a caller between calls (the shield keeps
/// one: a verification allocates nothing once they are sized, unless it
/// fails and says why).
struct VerifyWorkspace {
  std::vector<double> self_bound, bound;
  std::vector<char> inside;
  Eigen::Matrix3Xd p_start, p_prev, axis_prev, origin_prev;
  Eigen::VectorXd start_v, q_j, v_before, q_next, dq_sub, q_sub;
};

/// Checks the motion that starts at (q, v_prev) and executes `velocities`
/// one per Ts against rules (a)–(c) of the invariant, ending at rest.
/// `obstacles` may be null (none). `data` is scratch, and so is
/// `workspace` (null: its own).
Verification VerifyMotion(const robot::Model& model, robot::Data& data, const ShieldOptions& options,
                          const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev,
                          const VelocitySequence& velocities, const fusion::NearestObstacles* obstacles,
                          VerifyWorkspace* workspace = nullptr);

enum class Source {
  kController,  ///< The proposal, verified.
  kFailsafe,    ///< The held failsafe: the proposal did not verify.
};
const char* ToString(Source source);

struct ShieldReport {
  Source source = Source::kController;
  /// The executed command's failsafe verified against this step's map
  /// (false only when an assumption broke: file comment, step 3).
  bool verified = true;
  std::string reason;  ///< Why the proposal was refused (empty when executed).
  GuardReport guard;   ///< What the guard changed in the executed command.
  int failsafe_steps = 0;  ///< Steps to rest of the failsafe now held.
  double clearance_m = std::numeric_limits<double>::infinity();  ///< Of the executed motion.
  int positions = 0;        ///< Sphere-model positions checked this step.
  double verify_ms = 0.0;   ///< Wall time of the step's verification.
};

class Shield {
 public:
  /// The model must outlive the shield.
  Shield(const robot::Model& model, const ShieldOptions& options);

  /// The command to execute for the next Ts, given the measured state, the
  /// controller's proposal and the current obstacle spheres (null: none).
  /// Always finite and within every joint limit the guard enforces.
  Eigen::VectorXd Step(const Eigen::VectorXd& q, const Eigen::VectorXd& v_measured, const Eigen::VectorXd& proposed,
                       const fusion::NearestObstacles* obstacles, ShieldReport* report = nullptr);
  /// The same into `command` (not `proposed`): a step whose proposal
  /// verifies allocates nothing once the shield's storage is sized
  /// (tests/control/allocation_test.cc).
  void Step(const Eigen::VectorXd& q, const Eigen::VectorXd& v_measured, const Eigen::VectorXd& proposed,
            const fusion::NearestObstacles* obstacles, Eigen::VectorXd& command, ShieldReport* report = nullptr);

  /// Forgets the held failsafe and the last command (a new run, at rest).
  void Reset();

  /// The held failsafe: the velocities after the last executed command.
  const VelocitySequence& failsafe() const { return failsafe_; }
  /// Where the last command leads: the measured q (or, without one, the
  /// previous prediction) plus Ts times the command; empty before the first.
  const Eigen::VectorXd& predicted_q() const { return has_predicted_q_ ? predicted_q_ : empty_; }
  const ShieldOptions& options() const { return options_; }
  /// The longest stop from any velocity within v_max, plus one step [s]:
  /// the obstacle horizon the field must cover.
  double MaxFailsafeDuration() const;

 private:
  const robot::Model& model_;
  ShieldOptions options_;
  robot::Data data_;
  bool WithinAcceleration(const Eigen::VectorXd& v, const Eigen::VectorXd& v_prev) const;
  // `out` = the command, then its stop along the path (StopAlongPath), in
  // place.
  void Motion(const Eigen::VectorXd& command, VelocitySequence& out);
  // Sets seq's length, its elements moved to and from spare_ (no
  // allocation once both have held as many).
  void Resize(VelocitySequence& seq, size_t length);

  VelocitySequence failsafe_;
  Eigen::VectorXd last_command_;
  bool velocity_known_ = false;  // a command was executed since the reset
  Eigen::VectorXd predicted_q_;
  bool has_predicted_q_ = false;
  const Eigen::VectorXd empty_;
  // Step's storage, kept between steps.
  Eigen::VectorXd v_prev_, command_;
  VelocitySequence proposal_, spare_;
  VerifyWorkspace workspace_;
};

}  // namespace vigil::safety
