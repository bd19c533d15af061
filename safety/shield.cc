#include "safety/shield.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "robot/errors.h"

namespace vigil::safety {

namespace {

using Clock = std::chrono::steady_clock;

// Slack of the limit checks: the guard meets them to rounding.
constexpr double kLimitTolerance = 1e-9;


std::string JointLimitWhy(const robot::Dof& dof, int step, const char* what, double value, double limit) {
  std::ostringstream s;
  s << "joint " << dof.name << " at step " << step << ": " << what << " " << value << " beyond " << limit;
  return s.str();
}

// Added to every swept bound: rounding in the kinematics, with room.
constexpr double kSweptSlack = 1e-9;
// What a sphere inside the margin may lose to that rounding and slack: a
// motion straight away from a wall it touches still verifies (at most
// 10 nm a step: 1 µm in 10 s).
constexpr double kInsideTolerance = 1e-8;

// Rule (c)'s relaxed bound for a sphere whose start clearance is c0 (to a
// cell, or to the cells occupied now): max(c0 − step, min(c0, d_s/2)),
// and d_s from d_s on (safety/shield.h).
double RelaxedBound(double c0, const ShieldOptions& options) {
  if (c0 >= options.margin_m) return options.margin_m;
  return std::max(c0 - options.inside_margin_step_m, std::min(c0, 0.5 * options.margin_m));
}

// A bound on the length of the path of sphere s over a sub-step of joint
// motion dq (a, b: its centre at the two ends; axis/origin_prev: the joint
// axes at the start, data at the end): the translation of the prismatic
// joints that no moving revolute joint precedes, which is a straight line,
// plus Σ|Δq_i|·ρ_i over the rest (ρ_i the sphere's distance to joint i's
// axis, the larger at the two ends, plus the chord for the change in
// between; 1 for a prismatic joint).
double PathLengthBound(const robot::Model& model, int s, const Eigen::VectorXd& dq, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& b, const Eigen::Matrix3Xd& axis_prev, const Eigen::Matrix3Xd& origin_prev,
                       const robot::Data& data) {
  const double c = (b - a).norm();
  Eigen::Vector3d straight = Eigen::Vector3d::Zero();
  double length = 0.0;
  bool rotated = false;
  for (int i : model.links[model.spheres[s].link].support) {
    if (dq[i] == 0.0) continue;
    if (model.dofs[i].type == robot::DofType::kRevolute) {
      rotated = true;
      const double rho = std::max(axis_prev.col(i).cross(a - origin_prev.col(i)).norm(),
                                  data.axis_W.col(i).cross(b - data.origin_W.col(i)).norm()) + c;
      length += std::abs(dq[i]) * rho;
    } else if (!rotated) {
      straight += dq[i] * data.axis_W.col(i);
    } else {
      length += std::abs(dq[i]);
    }
  }
  return length + straight.norm();
}

}  // namespace

// A bound on how far sphere s's path over a sub-step of joint motion dq
// strays from its chord, from the path's curvature (file comment of
// shield.h, "the chord"). With the joints moving linearly, q(τ) = q_a +
// τ·dq, τ ∈ [0, 1], the centre's second derivative is
//   p'' = Σ_i dq_i·J_i',  J_i' = Ω_i × (a_i × r_i) + a_i × w_i  (revolute),
//                          J_i' = Ω_i × a_i                    (prismatic),
// with Ω_i the angular velocity of joint i's parent (the revolute joints
// before i: |Ω_i| ≤ W_<i), r_i = p − o_i (|a_i × r_i| = ρ_i, the distance
// to the axis) and w_i the centre's velocity from joints i and after
// (|w_i| ≤ W_≥i·ρ̂ + P_≥i, W the revolute and P the prismatic |dq| sums).
// Each ρ_k changes by at most |w_k|, so by Grönwall every ρ_k(τ) ≤ ρ̂ =
// (max_k ρ_k(0) + P_≥first revolute)·e^W. Hence |p''| ≤ M =
// Σ_revolute |dq_i|(W·ρ̂ + P_≥i) + Σ_prismatic |dq_i|·W_<i, and a C² path
// with |p''| ≤ M lies within M·τ(1 − τ)/2 ≤ M/8 of a + τ(b − a): of the
// chord. Pure translation is the chord itself (M = 0). A base that drives
// and turns 0.03 rad is within 0.05 mm of its chord, where the ellipsoid
// bound from the path's length gave 6.5 mm (the random set's run 8, whose
// every plan the shield refused for it).
double CurvatureDeviationBound(const robot::Model& model, int s, const Eigen::VectorXd& dq, const Eigen::Vector3d& a,
                               const Eigen::Matrix3Xd& axis_prev, const Eigen::Matrix3Xd& origin_prev) {
  const std::vector<int>& support = model.links[model.spheres[s].link].support;
  double W = 0.0, P = 0.0, P_after_revolute = 0.0, rho0 = 0.0;
  for (int i : support) {
    if (dq[i] == 0.0) continue;
    if (model.dofs[i].type == robot::DofType::kRevolute) {
      W += std::abs(dq[i]);
      rho0 = std::max(rho0, axis_prev.col(i).cross(a - origin_prev.col(i)).norm());
    } else {
      P += std::abs(dq[i]);
      if (W > 0.0) P_after_revolute += std::abs(dq[i]);
    }
  }
  if (W == 0.0) return 0.0;
  const double rho_hat = (rho0 + P_after_revolute) * std::exp(W);
  double M = 0.0, W_before = 0.0, P_before = 0.0;
  for (int i : support) {
    if (dq[i] == 0.0) continue;
    if (model.dofs[i].type == robot::DofType::kRevolute) {
      M += std::abs(dq[i]) * (W * rho_hat + (P - P_before));
      W_before += std::abs(dq[i]);
    } else {
      M += std::abs(dq[i]) * W_before;
      P_before += std::abs(dq[i]);
    }
  }
  // Non-finite (exp(W) overflows for a joint motion of hundreds of
  // radians): no bound from the curvature.
  return std::isfinite(M) ? M / 8.0 : std::numeric_limits<double>::infinity();
}

namespace {

// Sphere s's path over the sub-step, of length at most L from a to b (c
// apart), lies within √(L² − c²)/2 of the segment ab (the ellipsoid with
// foci a, b and major axis L), and within CurvatureDeviationBound of it:
// the smaller of the two.
double ChordDeviation(const robot::Model& model, int s, const Eigen::VectorXd& dq, const Eigen::Vector3d& a, double c,
                      double length, const Eigen::Matrix3Xd& axis_prev, const Eigen::Matrix3Xd& origin_prev) {
  return std::min(0.5 * std::sqrt(std::max(0.0, length * length - c * c)),
                  CurvatureDeviationBound(model, s, dq, a, axis_prev, origin_prev));
}

}  // namespace

double SubStepDeviation(const robot::Model& model, int s, const Eigen::VectorXd& dq, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b, const Eigen::Matrix3Xd& axis_prev, const Eigen::Matrix3Xd& origin_prev,
                        const robot::Data& data) {
  const double c = (b - a).norm();
  const double length = std::max(c, PathLengthBound(model, s, dq, a, b, axis_prev, origin_prev, data));
  return ChordDeviation(model, s, dq, a, c, length, axis_prev, origin_prev);
}

const char* ToString(Source source) {
  switch (source) {
    case Source::kController: return "controller";
    case Source::kFailsafe: return "failsafe";
  }
  return "unknown";
}

int StopSteps(const robot::Model& model, const Eigen::VectorXd& v, double Ts) {
  VIGIL_DEMAND(v.size() == model.num_dofs() && Ts > 0, "StopSteps: v sized as the model, Ts > 0");
  if (!v.allFinite() || v.isZero(0.0)) return 0;
  // m: the fewest whole steps that keep every joint within a_max·Ts.
  double steps = 1.0;
  for (int i = 0; i < v.size(); ++i) steps = std::max(steps, std::abs(v[i]) / (model.dofs[i].a_max * Ts));
  return static_cast<int>(std::ceil(steps - 1e-9));
}

namespace {

// The stop along the path from v in m = StopSteps steps, into out[first] …
// out[first + m − 1] (out holds them already).
void WriteStop(const Eigen::VectorXd& v, int m, VelocitySequence& out, size_t first) {
  for (int j = 1; j <= m; ++j) out[first + j - 1] = v * StopScale(j, m);
  if (m > 0) out[first + m - 1].setZero();
}

}  // namespace

VelocitySequence StopAlongPath(const robot::Model& model, const Eigen::VectorXd& v, double Ts) {
  const int m = StopSteps(model, v, Ts);
  VelocitySequence stop(m);
  WriteStop(v, m, stop, 0);
  return stop;
}

Verification VerifyMotion(const robot::Model& model, robot::Data& data, const ShieldOptions& options,
                          const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev, const VelocitySequence& velocities,
                          const fusion::NearestObstacles* obstacles, VerifyWorkspace* workspace) {
  const int n = model.num_dofs();
  VerifyWorkspace local;
  VerifyWorkspace& w = workspace ? *workspace : local;
  VIGIL_DEMAND(q.size() == n && v_prev.size() == n, "VerifyMotion: q and v_prev sized as the model");
  const double Ts = options.Ts;
  Verification out;
  const auto fail = [&](std::string why) {
    out.ok = false;
    out.why = std::move(why);
    return out;
  };
  if (!q.allFinite()) return fail("non-finite joint state");
  Eigen::VectorXd& start_v = w.start_v;
  if (v_prev.allFinite()) {
    start_v = v_prev;
  } else {
    start_v.setZero(n);
  }
  if (velocities.empty()) {
    if (!start_v.isZero(0.0)) return fail("does not end at rest");
    out.ok = true;
    return out;
  }
  if (!velocities.back().isZero(0.0)) return fail("does not end at rest");
  const bool have_obstacles = obstacles && !obstacles->obstacles().empty();
  const double r_O = have_obstacles ? obstacles->radius_m() : 0.0;
  if (obstacles && static_cast<double>(velocities.size() - 1) * Ts > obstacles->horizon_s()) {
    return fail("the stop outlasts the obstacle field's horizon");
  }

  // Self-collision pairs already closer than their bound at q may not come
  // closer (the robot cannot undo where it is).
  const int num_spheres = model.num_spheres();
  robot::ForwardKinematics(model, data, q);
  robot::ComputeSphereCentres(model, data);
  std::vector<double>& self_bound = w.self_bound;
  self_bound.clear();
  for (const robot::SelfCollisionPair& pair : model.self_collision_pairs) {
    self_bound.push_back(std::min(pair.min_distance, (data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm()));
  }
  // Rule (c) for a sphere that starts closer than d_s to a cell that can
  // hold an obstacle before the motion ends ("inside"; safety/shield.h):
  // a cell it overlaps at the start may not be entered deeper; every other
  // cell is held at bound_s = max(c0 − step, min(c0, d_s/2)), c0 its start
  // clearance to the cells it does not overlap that can be occupied now
  // (d_s when that is no less): never into contact, and never below
  // min(c0, d_s/2) however many steps it takes.
  std::vector<char>& inside = w.inside;
  inside.assign(num_spheres, 0);
  std::vector<double>& bound = w.bound;
  bound.assign(num_spheres, options.margin_m);
  w.p_start = data.p_WS;
  const Eigen::Matrix3Xd& p_start = w.p_start;
  if (have_obstacles) {
    const double t_end = static_cast<double>(velocities.size()) * Ts;
    for (int s = 0; s < num_spheres; ++s) {
      const double r_s = model.spheres[s].radius + r_O;
      double c0 = std::numeric_limits<double>::infinity();
      obstacles->ForEachArrivedNearSegment(p_start.col(s), p_start.col(s), t_end, r_s + options.margin_m,
                                           [&](const fusion::ObstacleSphere& o, double d) {
                                             inside[s] = 1;
                                             // NaN arrival: may be there now.
                                             if (d >= r_s && !(o.t_arrive_s > 0)) c0 = std::min(c0, d - r_s);
                                           });
      if (inside[s] && c0 < options.margin_m) {
        bound[s] = RelaxedBound(c0, options) - kInsideTolerance;
      }
    }
  }
  Eigen::Matrix3Xd& p_prev = w.p_prev;  // sphere centres at the last checked position
  Eigen::Matrix3Xd &axis_prev = w.axis_prev, &origin_prev = w.origin_prev;  // its joint axes
  p_prev = data.p_WS;
  axis_prev = data.axis_W;
  origin_prev = data.origin_W;
  Eigen::VectorXd &q_j = w.q_j, &v_before = w.v_before;
  q_j = q;
  v_before = start_v;
  for (int j = 0; j < static_cast<int>(velocities.size()); ++j) {
    const Eigen::VectorXd& v = velocities[j];
    if (v.size() != n || !v.allFinite()) return fail("non-finite velocity at step " + std::to_string(j));
    Eigen::VectorXd& q_next = w.q_next;
    q_next = q_j + Ts * v;
    for (int i = 0; i < n; ++i) {  // rule (a)
      const robot::Dof& dof = model.dofs[i];
      if (std::abs(v[i]) > dof.v_max + kLimitTolerance) {
        return fail(JointLimitWhy(dof, j, "speed", v[i], dof.v_max));
      }
      if (std::abs(v[i] - v_before[i]) > dof.a_max * Ts + kLimitTolerance) {
        return fail(JointLimitWhy(dof, j, "velocity change", v[i] - v_before[i], dof.a_max * Ts));
      }
      // Outside a limit is allowed only while moving back towards it.
      if (q_next[i] > dof.q_max + kLimitTolerance && q_next[i] > q_j[i]) {
        return fail(JointLimitWhy(dof, j, "position", q_next[i], dof.q_max));
      }
      if (q_next[i] < dof.q_min - kLimitTolerance && q_next[i] < q_j[i]) {
        return fail(JointLimitWhy(dof, j, "position", q_next[i], dof.q_min));
      }
    }
    if (v.isZero(0.0)) {  // at rest: nothing to check (nothing moves into anything)
      v_before = v;
      continue;
    }
    // Sub-steps: from the chord of the whole step, so that no sphere moves
    // more than max_step_m between checks (an estimate; the growth below
    // uses the sub-steps' own chords, so it never needs to be exact).
    robot::ForwardKinematics(model, data, q_next);
    robot::ComputeSphereCentres(model, data);
    const double chord = (data.p_WS - p_prev).colwise().norm().maxCoeff();
    const int sub = std::max(1, static_cast<int>(std::ceil(chord / options.max_step_m)));
    Eigen::VectorXd& dq_sub = w.dq_sub;
    dq_sub = (q_next - q_j) / sub;
    const double t_by = (j + 1) * Ts;  // the interval's end: every arrival by then
    for (int l = 1; l <= sub; ++l) {
      if (l < sub) {
        w.q_sub = q_j + (static_cast<double>(l) / sub) * (q_next - q_j);
        robot::ForwardKinematics(model, data, w.q_sub);
        robot::ComputeSphereCentres(model, data);
      } else if (sub > 1) {
        robot::ForwardKinematics(model, data, q_next);
        robot::ComputeSphereCentres(model, data);
      }
      ++out.positions;
      for (size_t p = 0; p < model.self_collision_pairs.size(); ++p) {  // rule (b)
        const robot::SelfCollisionPair& pair = model.self_collision_pairs[p];
        if ((data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm() < self_bound[p] - 1e-6) {
          return fail("self-collision at step " + std::to_string(j) + " between spheres " + std::to_string(pair.a) +
                      " and " + std::to_string(pair.b));
        }
      }
      if (have_obstacles) {  // rule (c)
        for (int s = 0; s < num_spheres; ++s) {
          const Eigen::Vector3d a = p_prev.col(s), b = data.p_WS.col(s);
          const double c = (b - a).norm();
          const double r_s = model.spheres[s].radius + r_O;
          const double length = std::max(c, PathLengthBound(model, s, dq_sub, a, b, axis_prev, origin_prev, data));
          // Any point of a path of length L from a to b lies within L/2 of
          // their midpoint, and within SubStepDeviation of the segment ab.
          // The first is one point query; the second, near an obstacle
          // only (computed there only), is exact for a straight path.
          const auto chord_deviation = [&] {
            return ChordDeviation(model, s, dq_sub, a, c, length, axis_prev, origin_prev) + kSweptSlack;
          };
          const auto refuse = [&](double clearance, double need) {
            std::ostringstream why;
            why << "sphere " << s << " (link " << model.links[model.spheres[s].link].name << ") comes within "
                << std::max(0.0, clearance) << " m of an obstacle (needs " << std::max(0.0, need) << ") at step " << j
                << " (t = " << t_by << " s)";
            return fail(why.str());
          };
          if (inside[s]) {
            // Cell by cell, each against its own bound, on the chord (the
            // checked positions are on it, exact): the curved path between
            // them may dip below the bound by its deviation from the chord,
            // but never into a cell it did not start in.
            const double deviation = chord_deviation();
            double worst = std::numeric_limits<double>::infinity(), worst_need = 0.0;
            bool touches = false;
            obstacles->ForEachArrivedNearSegment(
                a, b, t_by, r_s + deviation + options.margin_m + 0.1, [&](const fusion::ObstacleSphere& o, double d) {
                  const double chord = d - r_s;
                  const double start = (p_start.col(s) - o.p_W).norm() - r_s;
                  double need = start - kInsideTolerance;  // overlapped at the start: no deeper
                  if (start >= 0) {
                    // Its own bound (a cell that arrives later and is near
                    // lowers only its own), never above the sphere's.
                    need = std::min(bound[s], RelaxedBound(start, options) - kInsideTolerance);
                    touches = touches || chord - deviation < 0;
                  }
                  out.clearance_m = std::min(out.clearance_m, chord - deviation);
                  if (chord - need < worst - worst_need) {
                    worst = chord;
                    worst_need = need;
                  }
                });
            if (worst < worst_need) return refuse(worst, worst_need);
            if (touches) return refuse(0.0, 0.0);
            continue;
          }
          const double need = options.margin_m;
          const double grow = 0.5 * length + kSweptSlack;
          double clearance = obstacles->NearestArrivedBy(0.5 * (a + b), t_by, r_s + grow + need + 0.1) - r_s - grow;
          if (clearance < need + 0.02) {
            const double deviation = chord_deviation();
            clearance = std::max(clearance, obstacles->NearestToSegmentArrivedBy(a, b, t_by,
                                                                               r_s + deviation + need + 0.1) -
                                                r_s - deviation);
          }
          out.clearance_m = std::min(out.clearance_m, clearance);
          if (clearance < need) return refuse(clearance, need);
        }
      }
      p_prev = data.p_WS;
      axis_prev = data.axis_W;
      origin_prev = data.origin_W;
    }
    q_j = q_next;
    v_before = v;
  }
  out.ok = true;
  return out;
}

Shield::Shield(const robot::Model& model, const ShieldOptions& options)
    : model_(model), options_(options), data_(model), last_command_(Eigen::VectorXd::Zero(model.num_dofs())) {
  for (const robot::Dof& dof : model.dofs) {
    if (!(std::isfinite(dof.a_max) && dof.a_max > 0)) {
      throw InputError("joint " + dof.name +
                       ": no finite acceleration limit (a bare URDF has none); the safety shield needs one for "
                       "every joint: give it in the robot YAML (vigil robot init writes one to edit)");
    }
  }
  VIGIL_DEMAND(options.Ts > 0 && options.margin_m >= 0 && options.max_step_m > 0 && options.inside_margin_step_m >= 0,
               "shield needs Ts > 0, margin_m >= 0, max_step_m > 0 and inside_margin_step_m >= 0");
}

void Shield::Reset() {
  Resize(failsafe_, 0);  // its vectors kept for the next steps
  last_command_.setZero();
  velocity_known_ = false;
  has_predicted_q_ = false;  // its storage kept
}

double Shield::MaxFailsafeDuration() const {
  // The stop from every joint at v_max is the longest; one step before it.
  return static_cast<double>(StopAlongPath(model_, model_.v_max(), options_.Ts).size() + 1) * options_.Ts;
}

void Shield::Resize(VelocitySequence& seq, size_t length) {
  while (seq.size() > length) {
    spare_.push_back(std::move(seq.back()));
    seq.pop_back();
  }
  while (seq.size() < length) {
    if (spare_.empty()) {
      seq.emplace_back();
    } else {
      seq.push_back(std::move(spare_.back()));
      spare_.pop_back();
    }
  }
}

void Shield::Motion(const Eigen::VectorXd& command, VelocitySequence& out) {
  const int m = StopSteps(model_, command, options_.Ts);
  Resize(out, static_cast<size_t>(m) + 1);
  out[0] = command;
  WriteStop(command, m, out, 1);
}

Eigen::VectorXd Shield::Step(const Eigen::VectorXd& q, const Eigen::VectorXd& v_measured, const Eigen::VectorXd& proposed,
                             const fusion::NearestObstacles* obstacles, ShieldReport* report) {
  Eigen::VectorXd command;
  Step(q, v_measured, proposed, obstacles, command, report);
  return command;
}

void Shield::Step(const Eigen::VectorXd& q, const Eigen::VectorXd& v_measured, const Eigen::VectorXd& proposed,
                  const fusion::NearestObstacles* obstacles, Eigen::VectorXd& command_out, ShieldReport* report) {
  const auto start = Clock::now();
  VIGIL_DEMAND(&command_out != &proposed, "Shield::Step into its own proposal");
  const int n = model_.num_dofs();
  VIGIL_DEMAND(q.size() == n && v_measured.size() == n && proposed.size() == n,
               "shield input sized as the model");
  ShieldReport local;
  ShieldReport& r = report ? *report : local;
  r = ShieldReport{};
  // The command in force: the measured velocity, or the last command when
  // the measurement is unusable.
  if (v_measured.allFinite()) {
    v_prev_ = v_measured;
  } else {
    v_prev_ = last_command_;
  }
  const Eigen::VectorXd& v_prev = v_prev_;

  const auto finish = [&](const Eigen::VectorXd& command, const VelocitySequence& held, const Verification& check) {
    // failsafe_ = held after its first step. held may not be failsafe_
    // itself (Resize would move its tail away while it is read): each path
    // passes a copy of it.
    VIGIL_DEMAND(&held != &failsafe_, "the shield's failsafe refilled from itself");
    Resize(failsafe_, held.size() - 1);
    for (size_t j = 1; j < held.size(); ++j) failsafe_[j - 1] = held[j];
    last_command_ = command;
    velocity_known_ = true;
    // Where the robot will be: from the measured q, or on from the last
    // prediction when q is not finite.
    const Eigen::VectorXd& from = q.allFinite() ? q : predicted_q();
    if (from.size() == n) {
      predicted_q_ = from + options_.Ts * command;  // from may be predicted_q_: coefficient-wise, no aliasing
      has_predicted_q_ = true;
    }
    r.failsafe_steps = static_cast<int>(failsafe_.size());
    r.clearance_m = check.clearance_m;
    r.verify_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    command_out = command;
  };

  // 1. The proposal, as the guard lets it through, and its stop. Not when
  // the robot's velocity is unknown (no measurement, nothing commanded
  // since the reset): no rollout can start from it.
  const bool velocity_unknown = !v_measured.allFinite() && !velocity_known_;
  if (!velocity_unknown) {
    GuardReport& guard = r.guard;  // the executed command's, if it verifies (reset below if not)
    SafeVelocity(model_, q, v_prev, proposed, options_.Ts, command_, &guard);
    Motion(command_, proposal_);
    const Verification check = VerifyMotion(model_, data_, options_, q, v_prev, proposal_, obstacles, &workspace_);
    r.positions += check.positions;
    if (check.ok) {
      r.source = Source::kController;
      return finish(command_, proposal_, check);
    }
    r.guard = GuardReport{};
    r.reason = "proposal refused: " + check.why;
  } else {
    r.reason = "proposal refused: the robot's velocity is unknown";
  }
  r.source = Source::kFailsafe;

  if (velocity_unknown) {
    // Taken as rest: the best guess, and no claim.
    r.verified = false;
    r.reason += " (no measurement, no command since the reset): commanding rest, unverified";
    return finish(Eigen::VectorXd::Zero(n), VelocitySequence{Eigen::VectorXd::Zero(n)}, Verification{});
  }
  // The stop along the path from the measured velocity (at rest: rest).
  VelocitySequence stop = StopAlongPath(model_, v_prev, options_.Ts);
  if (stop.empty()) stop.push_back(Eigen::VectorXd::Zero(n));
  if (!q.allFinite()) {
    // Without a joint state neither the guard nor the check can place the
    // robot: the held failsafe continues as it was verified (from where the
    // robot was predicted to be), while its next step is within the
    // acceleration limit of the command in force; else the stop from the
    // command in force.
    r.verified = false;
    r.reason += "; non-finite joint state: the failsafe continues unverified against this map";
    const VelocitySequence held = !failsafe_.empty() && WithinAcceleration(failsafe_.front(), v_prev) ? failsafe_ : stop;
    return finish(held.front(), held, Verification{});
  }
  // 2. Candidates, in order, each through the guard and verified from the
  // measured state; the first that verifies is executed. Neither
  // accelerates:
  //  a. the held failsafe, as it was verified, only while the guard lets
  //     its next step through unchanged (the robot is where it was
  //     predicted; else it is skipped, not restarted from here);
  //  b. the stop along the path, where the guard changes its first step
  //     (beyond 1e-9) the stop from the guarded command instead.
  std::vector<VelocitySequence> candidates;
  if (!failsafe_.empty()) candidates.push_back(failsafe_);
  candidates.push_back(stop);
  const VelocitySequence* first_tried = nullptr;
  GuardReport first_guard;
  Verification again;
  for (size_t c = 0; c < candidates.size(); ++c) {
    VelocitySequence& candidate = candidates[c];
    const bool held = c + 1 < candidates.size();
    GuardReport guard;
    const Eigen::VectorXd first = SafeVelocity(model_, q, v_prev, candidate.front(), options_.Ts, &guard);
    if (guard.clamped && held) continue;
    if (guard.clamped) {
      Motion(first, candidate);
    } else {
      candidate.front() = first;
    }
    if (!candidate.back().isZero(0.0)) candidate.push_back(Eigen::VectorXd::Zero(n));
    if (!first_tried) {
      first_tried = &candidate;
      first_guard = guard;
    }
    again = VerifyMotion(model_, data_, options_, q, v_prev, candidate, obstacles);
    r.positions += again.positions;
    if (again.ok) {
      r.guard = guard;
      return finish(candidate.front(), candidate, again);
    }
  }
  // 3. An assumption broke: still the stop along the path (the first
  // candidate tried: the verified failsafe when the guard let it through).
  r.verified = false;
  r.reason += "; failsafe no longer verifies: " + again.why;
  r.guard = first_guard;
  return finish(first_tried->front(), *first_tried, again);
}

bool Shield::WithinAcceleration(const Eigen::VectorXd& v, const Eigen::VectorXd& v_prev) const {
  for (int i = 0; i < v.size(); ++i) {
    if (!(std::abs(v[i] - v_prev[i]) <= model_.dofs[i].a_max * options_.Ts + kLimitTolerance)) return false;
  }
  return true;
}

}  // namespace vigil::safety
