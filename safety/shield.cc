#include "safety/shield.h"

#include <algorithm>
#include <chrono>
#include <cmath>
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

}  // namespace

const char* ToString(Source source) {
  switch (source) {
    case Source::kController: return "controller";
    case Source::kFailsafe: return "failsafe";
  }
  return "unknown";
}

VelocitySequence StopAlongPath(const robot::Model& model, const Eigen::VectorXd& v, double Ts) {
  VIGIL_DEMAND(v.size() == model.num_dofs() && Ts > 0, "StopAlongPath: v sized as the model, Ts > 0");
  VelocitySequence stop;
  if (!v.allFinite() || v.isZero(0.0)) return stop;
  // m: the fewest whole steps that keep every joint within a_max·Ts.
  double steps = 1.0;
  for (int i = 0; i < v.size(); ++i) steps = std::max(steps, std::abs(v[i]) / (model.dofs[i].a_max * Ts));
  const int m = static_cast<int>(std::ceil(steps - 1e-9));
  for (int j = 1; j <= m; ++j) stop.push_back(v * (1.0 - static_cast<double>(j) / m));
  stop.back().setZero();
  return stop;
}

Verification VerifyMotion(const robot::Model& model, robot::Data& data, const ShieldOptions& options,
                          const Eigen::VectorXd& q, const Eigen::VectorXd& v_prev, const VelocitySequence& velocities,
                          const fusion::NearestObstacles* obstacles) {
  const int n = model.num_dofs();
  VIGIL_DEMAND(q.size() == n && v_prev.size() == n, "VerifyMotion: q and v_prev sized as the model");
  const double Ts = options.Ts;
  Verification out;
  const auto fail = [&](std::string why) {
    out.ok = false;
    out.why = std::move(why);
    return out;
  };
  if (!q.allFinite()) return fail("non-finite joint state");
  const Eigen::VectorXd start_v = v_prev.allFinite() ? v_prev : Eigen::VectorXd::Zero(n);
  if (velocities.empty()) {
    if (!start_v.isZero(0.0)) return fail("does not end at rest");
    out.ok = true;
    return out;
  }
  if (!velocities.back().isZero(0.0)) return fail("does not end at rest");
  const bool have_obstacles = obstacles && !obstacles->obstacles().empty();
  const double r_O = have_obstacles ? obstacles->radius_m() : 0.0;
  if (have_obstacles && static_cast<double>(velocities.size() - 1) * Ts > obstacles->horizon_s()) {
    return fail("the stop outlasts the obstacle field's horizon");
  }

  // Self-collision pairs already closer than their bound at q may not come
  // closer (the robot cannot undo where it is).
  const int num_spheres = model.num_spheres();
  robot::ForwardKinematics(model, data, q);
  robot::ComputeSphereCentres(model, data);
  std::vector<double> self_bound;
  for (const robot::SelfCollisionPair& pair : model.self_collision_pairs) {
    self_bound.push_back(std::min(pair.min_distance, (data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm()));
  }
  Eigen::Matrix3Xd p_prev = data.p_WS;  // sphere centres at the last checked position
  Eigen::VectorXd q_j = q, v_before = start_v;
  for (int j = 0; j < static_cast<int>(velocities.size()); ++j) {
    const Eigen::VectorXd& v = velocities[j];
    if (v.size() != n || !v.allFinite()) return fail("non-finite velocity at step " + std::to_string(j));
    const Eigen::VectorXd q_next = q_j + Ts * v;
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
    // The rotation of one sub-step, bounding each arc's bulge off its chord:
    // a chord c turned through θ bulges by about c·θ/8; twice that is taken.
    double turn = 0.0;
    for (int i = 0; i < n; ++i) turn += model.dofs[i].type == robot::DofType::kRevolute ? std::abs(v[i]) * Ts / sub : 0.0;
    const double t_by = (j + 1) * Ts;  // the interval's end: every arrival by then
    for (int l = 1; l <= sub; ++l) {
      if (l < sub) {
        robot::ForwardKinematics(model, data, q_j + (static_cast<double>(l) / sub) * (q_next - q_j));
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
          const double grow = 0.5 * c + c * turn / 4.0 + 5e-4;
          const double surface = model.spheres[s].radius + r_O + grow;
          const Eigen::Vector3d mid = 0.5 * (a + b);
          const double d = obstacles->NearestArrivedBy(mid, t_by, surface + options.margin_m + 0.1);
          out.clearance_m = std::min(out.clearance_m, d - surface);
          if (d - surface < options.margin_m) {
            std::ostringstream why;
            why << "sphere " << s << " (link " << model.links[model.spheres[s].link].name << ") comes within "
                << std::max(0.0, d - surface) << " m of an obstacle at step " << j << " (t = " << t_by << " s)";
            return fail(why.str());
          }
        }
      }
      p_prev = data.p_WS;
    }
    q_j = q_next;
    v_before = v;
  }
  out.ok = true;
  return out;
}

Shield::Shield(const robot::Model& model, const ShieldOptions& options)
    : model_(model), options_(options), data_(model), last_command_(Eigen::VectorXd::Zero(model.num_dofs())) {
  VIGIL_DEMAND(options.Ts > 0 && options.margin_m >= 0 && options.max_step_m > 0,
               "shield needs Ts > 0, margin_m >= 0 and max_step_m > 0");
}

void Shield::Reset() {
  failsafe_.clear();
  last_command_.setZero();
}

double Shield::MaxFailsafeDuration() const {
  double steps = 1.0;
  for (const robot::Dof& dof : model_.dofs) steps = std::max(steps, std::ceil(dof.v_max / (dof.a_max * options_.Ts) - 1e-9));
  return (steps + 1) * options_.Ts;
}

Eigen::VectorXd Shield::Step(const Eigen::VectorXd& q, const Eigen::VectorXd& v_measured, const Eigen::VectorXd& proposed,
                             const fusion::NearestObstacles* obstacles, ShieldReport* report) {
  const auto start = Clock::now();
  const int n = model_.num_dofs();
  VIGIL_DEMAND(q.size() == n && v_measured.size() == n && proposed.size() == n,
               "shield input sized as the model");
  ShieldReport local;
  ShieldReport& r = report ? *report : local;
  r = ShieldReport{};
  // The command in force: the measured velocity, or the last command when
  // the measurement is unusable.
  const Eigen::VectorXd v_prev = v_measured.allFinite() ? v_measured : last_command_;

  // The motion a command leads to: the command, then its stop.
  const auto motion = [&](const Eigen::VectorXd& command) {
    VelocitySequence m{command};
    const VelocitySequence stop = StopAlongPath(model_, command, options_.Ts);
    m.insert(m.end(), stop.begin(), stop.end());
    return m;
  };
  const auto finish = [&](const Eigen::VectorXd& command, const VelocitySequence& held, const Verification& check) {
    failsafe_.assign(held.begin() + 1, held.end());
    last_command_ = command;
    r.failsafe_steps = static_cast<int>(failsafe_.size());
    r.clearance_m = check.clearance_m;
    r.positions += check.positions;
    r.verify_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return command;
  };

  // 1. The proposal, as the guard lets it through, and its stop.
  GuardReport guard;
  const Eigen::VectorXd command = SafeVelocity(model_, q, v_prev, proposed, options_.Ts, &guard);
  const VelocitySequence proposal = motion(command);
  const Verification check = VerifyMotion(model_, data_, options_, q, v_prev, proposal, obstacles);
  if (check.ok) {
    r.source = Source::kController;
    r.guard = guard;
    return finish(command, proposal, check);
  }
  r.positions += check.positions;
  r.source = Source::kFailsafe;
  r.reason = "proposal refused: " + check.why;

  // 2. The held failsafe's next step from the measured state. Without one
  // (the first step, after a reset): the stop along the path from the
  // measured velocity; at rest, staying at rest.
  const VelocitySequence base = failsafe_.empty() ? StopAlongPath(model_, v_prev, options_.Ts) : failsafe_;
  const Eigen::VectorXd next = base.empty() ? Eigen::VectorXd::Zero(n) : base.front();
  if (!q.allFinite()) {
    // Without a joint state neither the guard nor the check can place the
    // robot: the held failsafe continues as it was verified (from where the
    // robot was predicted to be), while its next step is within the
    // acceleration limit of the command in force; else the guard brakes.
    r.verified = false;
    r.reason += "; the held failsafe continues unverified against this map";
    bool within = true;
    for (int i = 0; i < n; ++i) {
      within = within && std::abs(next[i] - v_prev[i]) <= model_.dofs[i].a_max * options_.Ts + kLimitTolerance;
    }
    const Eigen::VectorXd command = within ? next : SafeVelocity(model_, q, v_prev, next, options_.Ts, &r.guard);
    VelocitySequence held = within && !base.empty() ? base : StopAlongPath(model_, command, options_.Ts);
    if (held.empty() || !within) held.insert(held.begin(), command);
    return finish(command, held, Verification{});
  }
  const Eigen::VectorXd fallback = SafeVelocity(model_, q, v_prev, next, options_.Ts, &r.guard);
  VelocitySequence held;
  if (!r.guard.clamped && !base.empty()) {
    held = base;  // the failsafe as it was verified
  } else {
    held = motion(fallback);  // the robot is not where the failsafe expected: its stop from here
  }
  held.front() = fallback;
  if (!held.back().isZero(0.0)) held.push_back(Eigen::VectorXd::Zero(n));
  const Verification again = VerifyMotion(model_, data_, options_, q, v_prev, held, obstacles);
  if (!again.ok) {
    // 3. An assumption broke: still the stop along the path.
    r.verified = false;
    r.reason += "; failsafe no longer verifies: " + again.why;
  }
  return finish(fallback, held, again);
}

}  // namespace vigil::safety
