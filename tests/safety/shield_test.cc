#include "safety/shield.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/default_robot.h"
#include "tests/robot/toy_robot.h"
#include "tests/test_utils.h"

namespace vigil::safety {
namespace {

constexpr double kTs = 0.1;
constexpr double kCell = 0.1;
const double kRadiusO = 0.5 * std::sqrt(3.0) * kCell;

ShieldOptions Options() {
  ShieldOptions options;
  options.Ts = kTs;
  return options;
}

fusion::NearestObstacles Spheres(const std::vector<Eigen::Vector3d>& centres, const std::vector<float>& arrive = {},
                                 double horizon_s = std::numeric_limits<double>::infinity()) {
  std::vector<fusion::ObstacleSphere> spheres;
  for (size_t i = 0; i < centres.size(); ++i) {
    spheres.push_back({centres[i], 0.0f, arrive.empty() ? 0.0f : arrive[i]});
  }
  return fusion::NearestObstacles(spheres, kRadiusO, 0.3, horizon_s);
}

// The independent truth for rule (c): the motion sampled densely (every
// `dense` of a step, far finer than the shield's sub-steps), each sphere
// against every obstacle that can be there by the end of the step
// interval, brute force; steps at rest are not motion (the rule's
// exception). Returns the smallest clearance less the bound of its
// (sphere, obstacle) pair, plus the margin: below `margin` means the rule
// is broken. The bound (safety/shield.h, rule (c)): d_s; for a sphere that
// starts within d_s of an obstacle that can arrive during the motion
// ("inside"), at the end of every step an obstacle it overlaps at the start
// may not be entered deeper and every other one is held at
// min(bound_s, own), bound_s = max(c0 − step, min(c0, d_s/2)) with c0 its
// start clearance to the obstacles it does not overlap that can be there
// now, own the same of that obstacle's own start clearance (d_s from d_s
// on); between step ends it may not touch one it did not start in.
double DenseClearance(const robot::Model& model, const Eigen::VectorXd& q0, const VelocitySequence& velocities,
                      const std::vector<Eigen::Vector3d>& centres, const std::vector<float>& arrive, int dense = 60,
                      double margin = 0.05, double step = 0.01) {
  robot::Data data(model);
  const int S = model.num_spheres();
  robot::ForwardKinematics(model, data, q0);
  robot::ComputeSphereCentres(model, data);
  const Eigen::Matrix3Xd p0 = data.p_WS;
  const auto clearance0 = [&](int s, size_t o) {
    return (p0.col(s) - centres[o]).norm() - model.spheres[s].radius - kRadiusO;
  };
  std::vector<double> bound(S, margin);
  std::vector<char> inside(S, 0);
  const auto relaxed = [&](double c) { return c >= margin ? margin : std::max(c - step, std::min(c, 0.5 * margin)); };
  for (int s = 0; s < S; ++s) {
    double c0 = std::numeric_limits<double>::infinity();
    for (size_t o = 0; o < centres.size(); ++o) {
      if (arrive[o] > velocities.size() * kTs) continue;
      inside[s] |= clearance0(s, o) < margin;
      if (arrive[o] <= 0 && clearance0(s, o) >= 0) c0 = std::min(c0, clearance0(s, o));
    }
    if (inside[s]) bound[s] = relaxed(c0);
  }
  double worst = std::numeric_limits<double>::infinity();
  Eigen::VectorXd q = q0;
  for (size_t j = 0; j < velocities.size(); ++j) {
    const double t_by = (j + 1) * kTs;
    for (int l = 1; l <= dense && !velocities[j].isZero(0.0); ++l) {
      robot::ForwardKinematics(model, data, q + (kTs * l / dense) * velocities[j]);
      robot::ComputeSphereCentres(model, data);
      for (int s = 0; s < S; ++s) {
        for (size_t o = 0; o < centres.size(); ++o) {
          if (arrive[o] > t_by) continue;
          const double clearance = (data.p_WS.col(s) - centres[o]).norm() - model.spheres[s].radius - kRadiusO;
          if (!inside[s]) {
            worst = std::min(worst, clearance);
            continue;
          }
          const double c = clearance0(s, o);
          if (c >= 0) worst = std::min(worst, clearance + margin);  // never touches
          if (l == dense) {  // a step's end
            const double need = c < 0 ? c : std::min(bound[s], relaxed(c));
            worst = std::min(worst, clearance - need + margin);
          }
        }
      }
    }
    q += kTs * velocities[j];
  }
  return worst;
}

Eigen::VectorXd BaseVelocity(const robot::Model& model, double vx, double vy) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(model.num_dofs());
  v[0] = vx;
  v[1] = vy;
  return v;
}

// The given steps, then the stop along the path from the last of them.
VelocitySequence ThenStop(const robot::Model& model, VelocitySequence steps) {
  const VelocitySequence stop = StopAlongPath(model, steps.back(), kTs);
  steps.insert(steps.end(), stop.begin(), stop.end());
  return steps;
}

// The stop scales every joint by one factor: the base stops on its line.
// Catches: braking each joint at its own a_max (the landed fallback, which
// bent the base's path by 6 cm here), a stop one step shorter than the
// acceleration limit allows, one that does not end at rest.
TEST(StopAlongPathTest, OneTimeScalingForEveryJoint) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  Eigen::VectorXd v = BaseVelocity(model, 1.0, 0.4);
  v[5] = -0.8;  // an arm joint too
  const VelocitySequence stop = StopAlongPath(model, v, kTs);
  ASSERT_EQ(stop.size(), 10u);  // the base's 1 m/s at 1 m/s² over steps of 0.1 s
  Eigen::VectorXd before = v;
  Eigen::Vector2d base(0, 0);
  for (const Eigen::VectorXd& s : stop) {
    for (int i = 0; i < model.num_dofs(); ++i) {
      ASSERT_LE(std::abs(s[i] - before[i]), model.dofs[i].a_max * kTs + 1e-12) << model.dofs[i].name;
    }
    // Parallel to v: one factor for every joint.
    const double factor = s.dot(v) / v.squaredNorm();
    EXPECT_LT((s - factor * v).norm(), 1e-12);
    base += kTs * s.head<2>();
    before = s;
  }
  EXPECT_TRUE(stop.back().isZero(0.0));
  // The base's stop point lies on its line of motion.
  EXPECT_LT(std::abs(base.x() * 0.4 - base.y() * 1.0), 1e-12);

  // Each joint at its own a_max: y stops first and the path bends.
  Eigen::VectorXd w = v, q = model.home;
  Eigen::Vector2d bent(0, 0);
  while (!w.isZero(0.0)) {
    w = BrakingVelocity(model, q, w, kTs);
    bent += kTs * w.head<2>();
  }
  const double off_line = std::abs(bent.x() * 0.4 - bent.y() * 1.0) / std::hypot(1.0, 0.4);
  EXPECT_GT(off_line, 0.05);
  std::printf("per-joint braking leaves the line by %.3f m\n", off_line);
  EXPECT_TRUE(StopAlongPath(model, Eigen::VectorXd::Zero(model.num_dofs()), kTs).empty());
}

// Rule (c) against the dense brute force, over random motions, obstacles
// and arrival times: the shield never accepts a motion that comes closer
// than d_s to an obstacle that can be there (soundness), and accepts
// every motion that stays 4 cm clearer than that (it is not blind).
// Catches: ignoring arrival times (it then refuses clear motions), the
// time filter on the wrong side or at the interval's start, no sub-steps
// (fast motions pass between checks), no growth for the sub-step chord.
TEST(VerifyMotionTest, AgreesWithDenseBruteForce) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  const ShieldOptions options = Options();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1), t(0, 1.2);
  int refused = 0, accepted = 0, clear = 0, unsafe = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // A command within every limit from rest-or-moving, and its stop.
    Eigen::VectorXd v(model.num_dofs());
    for (int i = 0; i < model.num_dofs(); ++i) v[i] = 0.9 * u(rng) * std::min(model.dofs[i].v_max, 1.0);
    const VelocitySequence motion = ThenStop(model, {v});
    // Obstacles around where the end-effector goes.
    robot::ForwardKinematics(model, data, model.home + 0.5 * kTs * motion.size() * v);
    robot::ComputeSphereCentres(model, data);
    const Eigen::Vector3d around = data.p_WS.col(model.num_spheres() - 1);
    std::vector<Eigen::Vector3d> centres;
    std::vector<float> arrive;
    for (int o = 0; o < 4; ++o) {
      centres.push_back(around + 0.8 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
      arrive.push_back(static_cast<float>(o % 3 == 0 ? 0.0 : t(rng)));
    }
    const fusion::NearestObstacles spheres = Spheres(centres, arrive);
    const Verification check = VerifyMotion(model, data, options, model.home, v, motion, &spheres);
    const double truth = DenseClearance(model, model.home, motion, centres, arrive);
    if (truth < options.margin_m) {
      ++unsafe;
      EXPECT_FALSE(check.ok) << "trial " << trial << ": accepted at a true clearance of " << truth;
    }
    if (truth > options.margin_m + 0.04) {
      ++clear;
      EXPECT_TRUE(check.ok) << "trial " << trial << ": refused at a true clearance of " << truth << ": " << check.why;
    }
    (check.ok ? accepted : refused) += 1;
  }
  // Both verdicts occur, on both kinds of motion.
  EXPECT_GT(unsafe, 20);
  EXPECT_GT(clear, 20);
  std::printf("%d accepted, %d refused; %d truly unsafe, %d clear by 4 cm\n", accepted, refused, unsafe, clear);
}

// The truth for the capsule's growth: each sphere's largest distance from
// its chord (start to end centre) over the joint motion q + τ·dq, the path
// sampled at 400 points.
std::vector<double> DenseChordDeviations(const robot::Model& model, const Eigen::VectorXd& q,
                                         const Eigen::VectorXd& dq) {
  robot::Data start(model), end(model), at(model);
  robot::ForwardKinematics(model, start, q);
  robot::ComputeSphereCentres(model, start);
  robot::ForwardKinematics(model, end, q + dq);
  robot::ComputeSphereCentres(model, end);
  std::vector<double> truth(model.num_spheres(), 0.0);
  for (int k = 1; k < 400; ++k) {
    robot::ForwardKinematics(model, at, q + (k / 400.0) * dq);
    robot::ComputeSphereCentres(model, at);
    for (int s = 0; s < model.num_spheres(); ++s) {
      const Eigen::Vector3d a = start.p_WS.col(s), ab = end.p_WS.col(s) - a, p = at.p_WS.col(s);
      const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
      truth[s] = std::max(truth[s], (p - (a + t * ab)).norm());
    }
  }
  return truth;
}

// The capsule's growth (SubStepDeviation) against the truth: random
// configurations and sub-step motions, from a base that drives and turns
// a little to every joint at once by up to 0.3 rad, every sphere's path
// sampled at 400 points; its largest distance from the chord is never
// above the bound. And the bound is tight where it matters: a base that
// drives 2 cm and turns 0.03 rad (the random set's run 8) strays 0.05 mm
// at most, where the ellipsoid bound alone gave 6.5 mm and the shield
// refused every plan that passed a cell at d_s. Catches (each tried):
// the curvature bound without Ω_i's term (W·ρ̂ → W_≥i·ρ̂), and M/8 →
// M/16. Not caught: ρ̂ without Grönwall's growth (max ρ(0)); the proof
// needs it, these paths do not.
TEST(VerifyMotionTest, TheChordDeviationBoundHoldsOnDensePaths) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model), end(model);
  const int n = model.num_dofs(), S = model.num_spheres();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  double tightest = 0.0;  // the largest truth / bound
  int checked = 0;
  for (int trial = 0; trial < 120; ++trial) {
    Eigen::VectorXd q = model.home, dq(n);
    for (int i = 3; i < n; ++i) {
      q[i] = std::clamp(q[i] + u(rng), model.dofs[i].q_min, model.dofs[i].q_max);
    }
    const double scale = trial < 40 ? 0.0 : std::pow(10.0, -2.0 + 2.0 * (0.5 + 0.5 * u(rng)));
    dq << 0.06 * u(rng), 0.06 * u(rng), 0.06 * u(rng), Eigen::VectorXd::NullaryExpr(n - 3, [&] { return 0.3 * scale * u(rng); });
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    robot::ForwardKinematics(model, end, q + dq);
    robot::ComputeSphereCentres(model, end);
    const std::vector<double> truth = DenseChordDeviations(model, q, dq);
    for (int s = 0; s < S; ++s) {
      const Eigen::Vector3d a = data.p_WS.col(s), b = end.p_WS.col(s);
      const double bound = SubStepDeviation(model, s, dq, a, b, data.axis_W, data.origin_W, end);
      ASSERT_LE(truth[s], bound + 1e-12) << "trial " << trial << " sphere " << s;
      if (bound > 1e-9) tightest = std::max(tightest, truth[s] / bound);
      ++checked;
    }
  }
  // The base of run 8: 2 cm along x and y, 0.03 rad of yaw, the arm still.
  Eigen::VectorXd dq = Eigen::VectorXd::Zero(n);
  dq.head<3>() << 0.015, 0.014, 0.03;
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  robot::ForwardKinematics(model, end, model.home + dq);
  robot::ComputeSphereCentres(model, end);
  double base_worst = 0.0;
  for (int s = 0; s < S; ++s) {
    base_worst = std::max(base_worst, SubStepDeviation(model, s, dq, data.p_WS.col(s), end.p_WS.col(s), data.axis_W,
                                                       data.origin_W, end));
  }
  EXPECT_LT(base_worst, 1e-4);
  std::printf("%d sphere paths, truth at most %.2f of the bound; a turning base: at most %.2g m\n", checked, tightest,
              base_worst);
}

// The same on a chain the default robot lacks: an omni base, then
// revolute-z, revolute-y and a prismatic joint after them (the toy URDF of
// tests/robot), so the prismatic terms of the curvature bound (P_≥i, the
// axis that rotates, Grönwall's P) are in play; spheres on every moving
// link, large and small motions, and 100 motions of j1 turning while the
// prismatic joint extends (the Coriolis term 2·Ω × v). Checked against the
// curvature bound alone: the ellipsoid's would hide its errors. Catches
// (each tried): the prismatic joint without its Ω_i × a_i term
// (|dq_i|·W_<i dropped), P_≥i dropped from the revolute terms. Not caught:
// ρ̂ without Grönwall's growth (as above).
TEST(VerifyMotionTest, TheChordDeviationBoundHoldsWithAPrismaticJointAfterRevoluteOnes) {
  testing::TempDir dir;
  robot::UrdfRobotOptions load;
  load.end_effector = "ee";
  load.base = robot::BaseType::kOmni;
  robot::Model model = robot::LoadUrdfRobot(dir.Write("toy.urdf", testing::ToyUrdf()), load);
  const auto link = [&](const std::string& name) {
    for (int l = 0; l < static_cast<int>(model.links.size()); ++l) {
      if (model.links[l].name == name) return l;
    }
    ADD_FAILURE() << "no link " << name;
    return 0;
  };
  model.spheres.push_back({link("l1"), Eigen::Vector3d(0.5, 0.1, 0.0), 0.1});
  model.spheres.push_back({link("l2"), Eigen::Vector3d(0.25, 0.0, 0.2), 0.05});
  model.spheres.push_back({link("l3"), Eigen::Vector3d(0.1, -0.2, 0.3), 0.05});
  model.spheres.push_back({link("ee"), Eigen::Vector3d(0.0, 0.0, 0.0), 0.05});
  robot::Data data(model);
  const int n = model.num_dofs();
  ASSERT_EQ(n, 6);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  double tightest = 0.0;
  for (int trial = 0; trial < 400; ++trial) {
    Eigen::VectorXd q(n), dq(n);
    for (int i = 0; i < n; ++i) q[i] = 0.8 * u(rng);
    const double scale = std::pow(10.0, -2.0 + 2.0 * (0.5 + 0.5 * u(rng)));
    for (int i = 0; i < n; ++i) dq[i] = scale * u(rng);
    if (trial < 100) {  // j1 turns while the prismatic joint extends: Coriolis
      dq.setZero();
      dq[3] = 0.3 * u(rng);
      dq[5] = 0.8 * u(rng);
    }
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    const std::vector<double> truth = DenseChordDeviations(model, q, dq);
    for (int s = 0; s < model.num_spheres(); ++s) {
      // The curvature bound alone (the ellipsoid's would hide its errors).
      const double bound = CurvatureDeviationBound(model, s, dq, data.p_WS.col(s), data.axis_W, data.origin_W);
      ASSERT_LE(truth[s], bound + 1e-12) << "trial " << trial << " sphere " << s;
      if (bound > 1e-9) tightest = std::max(tightest, truth[s] / bound);
    }
  }
  std::printf("toy chain: truth at most %.2f of the bound\n", tightest);
}

// A fast base motion whose sphere passes through a small obstacle between
// two step positions: caught by the sub-steps. Catches: checking only the
// step-end positions (the landed PlanStillClear and braking checks did).
TEST(VerifyMotionTest, ObstaclesBetweenStepPositionsAreSeen) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  // Backwards: every other sphere is behind the tip and moves away from it.
  const Eigen::VectorXd v = BaseVelocity(model, -1.0, 0.0);
  const VelocitySequence motion = ThenStop(model, {v});
  // The end-effector sphere's position halfway through step 0; an obstacle
  // below it that overlaps it there by 5 mm, while at both step ends
  // (5 cm along x) the spheres are 2 mm apart. Margin 0: contact alone.
  robot::ForwardKinematics(model, data, model.home + 0.5 * kTs * v);
  robot::ComputeSphereCentres(model, data);
  const int tip = model.num_spheres() - 1;
  const Eigen::Vector3d mid = data.p_WS.col(tip);
  const double R = model.spheres[tip].radius + kRadiusO;
  const Eigen::Vector3d centre = mid - Eigen::Vector3d(0, 0, R - 0.005);
  ASSERT_GT(std::hypot(0.05, R - 0.005) - R, 0.0);
  const fusion::NearestObstacles spheres = Spheres({centre}, {0.0f});
  ShieldOptions options = Options();
  options.margin_m = 0.0;
  const Verification check = VerifyMotion(model, data, options, model.home, v, motion, &spheres);
  EXPECT_FALSE(check.ok);
  EXPECT_NE(check.why.find("obstacle"), std::string::npos) << check.why;
}

// A wall of cells 3 cm beside the base (inside d_s = 5 cm): driving along
// it is accepted, into it by more than the inside-margin step is not, and
// a motion that starts touching it may not go deeper. Catches: holding a
// sphere that starts inside d_s at d_s (every motion refused: the corridor
// lock, 80 of 80 steps failsafe in tests/control's corridor), no bound at
// all for it (the 2 cm approach accepted), and the midpoint check alone
// (along the wall its growth of half the chord, 1.5 cm, refuses the
// motion; the capsule around the chord does not).
TEST(VerifyMotionTest, ASphereInsideTheMarginMovesButComesNoCloser) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  double y_edge = 0.0, z = 0.0;
  for (int s = 0; s < model.num_spheres(); ++s) {
    if (model.links[model.spheres[s].link].name != "base_link") continue;
    y_edge = std::max(y_edge, data.p_WS(1, s) + model.spheres[s].radius);
    z = data.p_WS(2, s);
  }
  const auto wall = [&](double gap) {
    std::vector<Eigen::Vector3d> cells;
    for (double x = -1.5; x <= 2.5; x += kCell) cells.emplace_back(x, y_edge + kRadiusO + gap, z);
    return Spheres(cells);
  };
  const auto motion = [&](double vx, double vy) { return ThenStop(model, {BaseVelocity(model, vx, vy)}); };
  // Each motion is already under way (v_prev = its first step).
  const auto verify = [&](double vx, double vy, const fusion::NearestObstacles& cells) {
    return VerifyMotion(model, data, Options(), model.home, BaseVelocity(model, vx, vy), motion(vx, vy), &cells);
  };
  const fusion::NearestObstacles near = wall(0.03);
  const Verification along = verify(0.2, 0.0, near);
  EXPECT_TRUE(along.ok) << along.why;
  EXPECT_GT(along.clearance_m, 0.02);
  // 0.2 m/s towards it: 2 cm in the step, 1 cm more in its stop.
  EXPECT_FALSE(verify(0.0, 0.2, near).ok);
  // 0.05 m/s: 5 mm in the step and none in its stop, within the 1 cm step.
  EXPECT_TRUE(verify(0.0, 0.05, near).ok);
  const Verification away = verify(0.0, -0.2, near);
  EXPECT_TRUE(away.ok) << away.why;
  // Touching (−1 mm): away is allowed, no deeper.
  const fusion::NearestObstacles touching = wall(-0.001);
  EXPECT_TRUE(verify(0.0, -0.2, touching).ok);
  EXPECT_FALSE(verify(0.0, 0.02, touching).ok);
  // Outside the margin, the margin holds as before: from 6 cm, 3 cm towards it.
  const fusion::NearestObstacles outside = wall(0.06);
  EXPECT_FALSE(verify(0.0, 0.2, outside).ok);
  EXPECT_TRUE(verify(0.2, 0.0, outside).ok);
}

// The hostile review of the relaxed rule (c), as regressions. (1) A cell
// that can arrive only late in the motion, sitting on a base sphere, made
// the sphere's start clearance negative and so its bound: the shield then
// accepted driving that sphere 3 cm (up to 38 cm) into a cell occupied
// now. (2) "1 cm closer per motion" let a controller that always takes the
// fastest motion that verifies reach contact in five steps and then creep
// 9 µm a step deeper. Catches: the bound from cells that arrive later, a
// bound per sphere applied to cells it overlaps, no floor at min(c0, d_s/2).
TEST(VerifyMotionTest, TheRelaxedRuleNeitherLeaksNorRatchets) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  const int sphere = 2;  // base_link, +y side
  const auto motion = [&](double vy) { return ThenStop(model, {BaseVelocity(model, 0.0, vy)}); };
  const auto centre_after = [&](const Eigen::VectorXd& q) {
    robot::ForwardKinematics(model, data, q);
    robot::ComputeSphereCentres(model, data);
    return Eigen::Vector3d(data.p_WS.col(sphere));
  };
  const double R = model.spheres[sphere].radius + kRadiusO;
  {
    const VelocitySequence m = motion(0.5);
    Eigen::VectorXd q_end = model.home;
    for (const Eigen::VectorXd& v : m) q_end += kTs * v;
    const Eigen::Vector3d start = centre_after(model.home), end = centre_after(q_end);
    const Eigen::Vector3d y_cell = end + Eigen::Vector3d(0, R - 0.03, 0);  // ends 3 cm into it
    const float late = static_cast<float>(m.size() * kTs - 0.05);
    const fusion::NearestObstacles now_only = Spheres({y_cell}, {0.0f});
    const fusion::NearestObstacles with_late = Spheres({y_cell, start}, {0.0f, late});
    const Eigen::VectorXd v0 = BaseVelocity(model, 0.0, 0.5);
    EXPECT_FALSE(VerifyMotion(model, data, Options(), model.home, v0, m, &now_only).ok);
    const Verification leak = VerifyMotion(model, data, Options(), model.home, v0, m, &with_late);
    EXPECT_FALSE(leak.ok) << "a late cell on the sphere let it drive 3 cm into a cell occupied now";
    EXPECT_LT(leak.clearance_m, Options().margin_m) << leak.why;  // reported where it broke, not +inf
  }
  {
    // One static cell 4.9 cm beside the sphere; each step the fastest
    // motion towards it (from rest, 5 mm/s steps) that verifies.
    const Eigen::Vector3d cell = centre_after(model.home) + Eigen::Vector3d(0, R + 0.049, 0);
    const fusion::NearestObstacles spheres = Spheres({cell}, {0.0f});
    Eigen::VectorXd q = model.home;
    double closest = std::numeric_limits<double>::infinity();
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(model.num_dofs());
    for (int step = 0; step < 40; ++step) {
      double best = 0.0;
      for (double vy = 0.1; vy > 0; vy -= 0.005) {
        if (VerifyMotion(model, data, Options(), q, rest, motion(vy), &spheres).ok) {
          best = vy;
          break;
        }
      }
      q += kTs * BaseVelocity(model, 0.0, best);
      closest = std::min(closest, (centre_after(q) - cell).norm() - R);
    }
    std::printf("greedy approach from 4.9 cm: closest %.5f m\n", closest);
    EXPECT_GE(closest, 0.025 - 1e-6);
  }
}

// The second hostile review's locks, as regressions: a sphere 1 cm from a
// cell (inside d_s/2) turning straight away on an arm joint was refused
// (the capsule's growth for a curved path, millimetres, against a bound of
// its start clearance), and a sphere within d_s only of a cell that can
// arrive in 50 ms could not back away (held at d_s). Catches: the relaxed
// bound checked on the grown capsule instead of the chord, late cells held
// at the sphere's bound alone.
TEST(VerifyMotionTest, ASphereInsideTheMarginCanTurnOrBackAway) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(model.num_dofs());
  const auto stop_after = [&](const Eigen::VectorXd& v) { return ThenStop(model, {v}); };
  {
    const int tip = model.num_spheres() - 1, joint = 6;  // iiwa_joint_4
    Eigen::VectorXd v = rest;
    v[joint] = 0.9 * model.dofs[joint].a_max * kTs;
    robot::ForwardKinematics(model, data, model.home);
    robot::ComputeSphereCentres(model, data);
    const Eigen::Vector3d p0 = data.p_WS.col(tip);
    robot::ForwardKinematics(model, data, model.home + 1e-4 * v);
    robot::ComputeSphereCentres(model, data);
    const Eigen::Vector3d ahead = (data.p_WS.col(tip) - p0).normalized();
    const double R = model.spheres[tip].radius + kRadiusO;
    const fusion::NearestObstacles behind = Spheres({p0 - (R + 0.01) * ahead}, {0.0f});
    const Verification turn = VerifyMotion(model, data, Options(), model.home, rest, stop_after(v), &behind);
    EXPECT_TRUE(turn.ok) << turn.why;
    const fusion::NearestObstacles in_front = Spheres({p0 + (R + 0.01) * ahead}, {0.0f});
    EXPECT_FALSE(VerifyMotion(model, data, Options(), model.home, rest, stop_after(v), &in_front).ok);
  }
  {
    const int sphere = 2;  // base_link, +y side
    robot::ForwardKinematics(model, data, model.home);
    robot::ComputeSphereCentres(model, data);
    const double R = model.spheres[sphere].radius + kRadiusO;
    const fusion::NearestObstacles late = Spheres({data.p_WS.col(sphere) + Eigen::Vector3d(0, R + 0.03, 0)}, {0.05f});
    const Verification away =
        VerifyMotion(model, data, Options(), model.home, rest, stop_after(BaseVelocity(model, 0.0, -0.05)), &late);
    EXPECT_TRUE(away.ok) << away.why;
  }
}

// An obstacle sphere on the path that can arrive only after the robot has
// passed is no obstacle to it; the same sphere arriving earlier is.
// Catches: ignoring T_A (every sphere "now"), or checking a step against
// the arrivals by its start instead of its end.
TEST(VerifyMotionTest, TimeIndexedArrival) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  const Eigen::VectorXd v = BaseVelocity(model, 0.0, 1.0);  // sideways: spheres do not trail each other
  const VelocitySequence motion = ThenStop(model, {v, v, v});
  // The obstacle sits on the path of the robot's widest sphere on +y, where
  // that sphere is at the end of step 1 (t = 0.2 s).
  Eigen::VectorXd q = model.home + 2 * kTs * v;
  robot::ForwardKinematics(model, data, q);
  robot::ComputeSphereCentres(model, data);
  int widest = 0;
  for (int s = 0; s < model.num_spheres(); ++s) {
    if (data.p_WS(1, s) + model.spheres[s].radius > data.p_WS(1, widest) + model.spheres[widest].radius) widest = s;
  }
  const Eigen::Vector3d p = data.p_WS.col(widest);
  // Above the widest sphere by its radius and r_O: on the path of the
  // sphere at every time (the robot moves along y, the obstacle is fixed).
  const Eigen::Vector3d centre = p + Eigen::Vector3d(0, 0, model.spheres[widest].radius + kRadiusO + 0.01);
  const ShieldOptions options = Options();
  for (const auto& [arrive, ok] : std::vector<std::pair<float, bool>>{{0.0f, false}, {0.15f, false}, {5.0f, true}}) {
    const fusion::NearestObstacles spheres = Spheres({centre}, {arrive});
    const Verification check = VerifyMotion(model, data, options, model.home, v, motion, &spheres);
    EXPECT_EQ(check.ok, ok) << "arrival " << arrive << ": " << check.why;
    const double truth = DenseClearance(model, model.home, motion, {centre}, {arrive});
    EXPECT_EQ(truth >= options.margin_m, ok) << "the truth at arrival " << arrive << ": " << truth;
  }
  // A field that covers arrivals only 0.3 s ahead cannot verify a 1 s stop.
  const fusion::NearestObstacles short_field = Spheres({centre}, {5.0f}, 0.3);
  const Verification check = VerifyMotion(model, data, options, model.home, v, motion, &short_field);
  EXPECT_FALSE(check.ok);
  EXPECT_NE(check.why.find("horizon"), std::string::npos) << check.why;
}

// The limits of rule (a): speed, acceleration, position and ending at rest.
// Catches: any of those checks missing.
TEST(VerifyMotionTest, LimitsAndRest) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  robot::Data data(model);
  const ShieldOptions options = Options();
  const int n = model.num_dofs();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  const auto verify = [&](const Eigen::VectorXd& q, const VelocitySequence& m) {
    return VerifyMotion(model, data, options, q, zero, m, nullptr);
  };
  Eigen::VectorXd fast = zero;
  fast[4] = 0.1 * model.dofs[4].a_max + 1e-6;  // one step's acceleration, and a bit
  EXPECT_FALSE(verify(model.home, {fast, zero}).ok);
  Eigen::VectorXd ok = zero;
  ok[4] = 0.1 * model.dofs[4].a_max;
  EXPECT_TRUE(verify(model.home, {ok, zero}).ok);
  EXPECT_FALSE(verify(model.home, {ok}).ok);  // does not end at rest
  Eigen::VectorXd at_limit = model.home;
  at_limit[4] = model.dofs[4].q_max - 1e-4;
  EXPECT_FALSE(verify(at_limit, {ok, zero}).ok);  // runs past q_max
  EXPECT_TRUE(verify(model.home, {}).ok);         // at rest, staying there
}

// The shield's decision when the proposal's stop would hit an obstacle: it
// refuses, runs its held failsafe, and whatever it executes from then on
// (the failsafe, or proposals whose own stop verifies as the robot slows)
// keeps d_s at every instant, down to rest (dense truth over the executed
// motion and the last held stop). Catches: braking that is never checked
// (the landed fallback), accepting the proposal when the clearance is
// above zero but below d_s, a failsafe that is re-planned instead of
// continued.
TEST(ShieldTest, ARefusedProposalStopsOnTheVerifiedFailsafe) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const ShieldOptions options = Options();
  Shield shield(model, options);
  const int n = model.num_dofs();
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd cruise = BaseVelocity(model, 1.0, 0.0);
  for (int step = 0; step < 12; ++step) {  // up to 1 m/s with nothing near
    ShieldReport report;
    v = shield.Step(q, v, cruise, nullptr, &report);
    ASSERT_EQ(report.source, Source::kController);
    q += kTs * v;
  }
  ASSERT_NEAR(v[0], 1.0, 1e-12);
  // A wall just beyond where the held failsafe stops: its foremost sphere
  // surface plus d_s, r_O and 3 cm.
  robot::Data data(model);
  Eigen::VectorXd q_f = q;
  double front = -std::numeric_limits<double>::infinity();
  for (const Eigen::VectorXd& f : shield.failsafe()) {
    q_f += kTs * f;
    robot::ForwardKinematics(model, data, q_f);
    robot::ComputeSphereCentres(model, data);
    for (int s = 0; s < model.num_spheres(); ++s) front = std::max(front, data.p_WS(0, s) + model.spheres[s].radius);
  }
  std::vector<Eigen::Vector3d> wall;
  for (double y = -1.0; y <= 1.0; y += kCell) {
    for (double z = 0.05; z <= 1.6; z += kCell) wall.emplace_back(front + options.margin_m + kRadiusO + 0.03, y, z);
  }
  const std::vector<float> now(wall.size(), 0.0f);
  const fusion::NearestObstacles spheres = Spheres(wall, now);
  const VelocitySequence held = shield.failsafe();
  VelocitySequence executed;
  const Eigen::VectorXd q_start = q;
  int refused = 0;
  for (int step = 0; step < 60; ++step) {
    ShieldReport report;
    const Eigen::VectorXd command = shield.Step(q, v, cruise, &spheres, &report);
    if (step == 0) {
      EXPECT_EQ(report.source, Source::kFailsafe);
      EXPECT_NE(report.reason.find("proposal refused"), std::string::npos) << report.reason;
      EXPECT_LT((command - held.front()).norm(), 1e-12);
    }
    EXPECT_TRUE(report.verified) << report.reason;
    refused += report.source == Source::kFailsafe;
    executed.push_back(command);
    v = command;
    q += kTs * v;
  }
  EXPECT_GT(refused, 5);
  // The executed motion, then the stop the shield holds now.
  VelocitySequence whole = executed;
  whole.insert(whole.end(), shield.failsafe().begin(), shield.failsafe().end());
  const double truth = DenseClearance(model, q_start, whole, wall, now);
  EXPECT_GE(truth, options.margin_m - 1e-9);
  EXPECT_LT(v[0], 0.1);  // it crept up to the wall, slowly
  std::printf("%d of 60 steps refused; closest %.3f m to the wall's spheres (d_s %.2f), v %.3f m/s\n", refused,
              truth, options.margin_m, v[0]);
}

// The verification rolls out what the guard lets through, not the request:
// a request far beyond the acceleration limit towards a wall is judged by
// the one step of a_max the robot will execute. Catches: verifying the raw
// request (the landed code checked the plan's poses while the robot
// executed the guard's clamped velocities, 8.9 cm apart).
TEST(ShieldTest, TheCheckedMotionIsTheGuardsOutput) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const ShieldOptions options = Options();
  Shield shield(model, options);
  const int n = model.num_dofs();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd request = BaseVelocity(model, 1.0, 0.0);  // from rest: 10× a_max·Ts
  // The guard's command is 0.1 m/s; its stop goes 1 cm. The raw request's
  // stop would go about 0.55 m. A wall 20 cm ahead of the foremost sphere.
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  double front = -std::numeric_limits<double>::infinity();
  for (int s = 0; s < model.num_spheres(); ++s) front = std::max(front, data.p_WS(0, s) + model.spheres[s].radius);
  std::vector<Eigen::Vector3d> wall;
  for (double y = -1.0; y <= 1.0; y += kCell) {
    for (double z = 0.05; z <= 1.6; z += kCell) wall.emplace_back(front + 0.2 + kRadiusO, y, z);
  }
  const fusion::NearestObstacles spheres = Spheres(wall);
  ShieldReport report;
  const Eigen::VectorXd command = shield.Step(model.home, zero, request, &spheres, &report);
  EXPECT_EQ(report.source, Source::kController) << report.reason;
  EXPECT_TRUE(report.guard.clamped);
  EXPECT_NEAR(command[0], 0.1, 1e-12);
  // The raw request and its stop would not verify.
  const VelocitySequence raw = ThenStop(model, {request});
  robot::Data scratch(model);
  EXPECT_FALSE(VerifyMotion(model, scratch, options, model.home, request, raw, &spheres).ok);
}

// Assumption broken: an obstacle appears inside the held failsafe's path
// (where the field said none could be). The shield still runs the stop
// along the path, reports it unverified, and says why. Catches: silently
// reporting the failsafe as verified, or abandoning the stop.
TEST(ShieldTest, AnObstacleInsideTheFailsafeIsReportedNotIgnored) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  Shield shield(model, Options());
  const int n = model.num_dofs();
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd cruise = BaseVelocity(model, 1.0, 0.0);
  for (int step = 0; step < 12; ++step) {
    v = shield.Step(q, v, cruise, nullptr);
    q += kTs * v;
  }
  robot::Data data(model);
  robot::ForwardKinematics(model, data, q);
  robot::ComputeSphereCentres(model, data);
  const int tip = model.num_spheres() - 1;
  const fusion::NearestObstacles spheres = Spheres({data.p_WS.col(tip) + Eigen::Vector3d(0.15, 0, 0)});
  const VelocitySequence held = shield.failsafe();
  ShieldReport report;
  const Eigen::VectorXd command = shield.Step(q, v, cruise, &spheres, &report);
  EXPECT_EQ(report.source, Source::kFailsafe);
  EXPECT_FALSE(report.verified);
  EXPECT_NE(report.reason.find("failsafe no longer verifies"), std::string::npos) << report.reason;
  EXPECT_LT((command - held.front()).norm(), 1e-12);
}

// A non-finite joint state (an encoder dropout): the held failsafe runs on
// as verified, never NaN, reported unverified against this map. At rest
// without a failsafe, a refused proposal keeps the robot at rest.
// Catches: commanding NaN, braking each joint on its own, claiming a
// verification that could not be made.
TEST(ShieldTest, NonFiniteStateContinuesTheHeldFailsafe) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  Shield shield(model, Options());
  const int n = model.num_dofs();
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd cruise = BaseVelocity(model, 0.6, 0.3);
  for (int step = 0; step < 8; ++step) {
    v = shield.Step(q, v, cruise, nullptr);
    q += kTs * v;
  }
  VelocitySequence held = shield.failsafe();
  Eigen::VectorXd broken = q;
  broken[6] = std::numeric_limits<double>::quiet_NaN();
  for (size_t j = 0; j < held.size(); ++j) {
    ShieldReport report;
    const Eigen::VectorXd command = shield.Step(broken, v, cruise, nullptr, &report);
    ASSERT_TRUE(command.allFinite());
    EXPECT_EQ(report.source, Source::kFailsafe);
    EXPECT_FALSE(report.verified);
    EXPECT_LT((command - held[j]).norm(), 1e-12) << "step " << j;
    v = command;
  }
  EXPECT_TRUE(v.isZero(0.0));

  // At rest, nothing held, the proposal refused (a wall in contact): rest.
  Shield fresh(model, Options());
  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  robot::ComputeSphereCentres(model, data);
  const fusion::NearestObstacles touching = Spheres({data.p_WS.col(model.num_spheres() - 1)});
  ShieldReport report;
  const Eigen::VectorXd command = fresh.Step(model.home, Eigen::VectorXd::Zero(n), cruise, &touching, &report);
  EXPECT_EQ(report.source, Source::kFailsafe);
  EXPECT_TRUE(report.verified) << report.reason;
  EXPECT_TRUE(command.isZero(0.0));
}

// The review's counterexample to a chord-based growth: a motion whose
// spheres turn back within a sub-step (the chord far shorter than the
// path), accepted by the shield while its dense truth came 0.25 mm inside
// d_s, and 39 jittered copies of its obstacle. Whatever the shield
// executes, the command and its held stop must keep d_s at 400 samples a
// step (the path-length bound refuses all 40 here; the chord growth
// accepted some that fail). Catches: growing by the chord instead of a
// bound on the path's length.
TEST(ShieldTest, AcceptedMotionsKeepTheMarginAtDenseSamples) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const ShieldOptions options = Options();
  Eigen::VectorXd q(10), v(10);
  q << -0.9103, -2.5928, -1.1943, -1.4082, -0.1814, 1.5629, 1.1206, 1.9405, -0.3048, 0.0799;
  v << -0.0107, -0.0035, 0.0029, 0.6688, 0.5515, -1.7453, -0.0506, -0.0052, -1.2685, 0;
  const std::vector<Eigen::Vector3d> near = {Eigen::Vector3d(-1.1227, -2.0207, 1.2009)};
  std::mt19937_64 rng(21);
  std::normal_distribution<double> jitter(0, 0.02);
  int accepted = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<Eigen::Vector3d> centres = near;
    if (trial > 0) centres[0] += Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
    const std::vector<float> now(1, 0.0f);
    const fusion::NearestObstacles spheres = Spheres(centres, now);
    Shield shield(model, options);
    ShieldReport report;
    const Eigen::VectorXd command = shield.Step(q, v, v, &spheres, &report);  // cruising at v
    if (report.source != Source::kController) continue;
    ++accepted;
    VelocitySequence executed{command};
    executed.insert(executed.end(), shield.failsafe().begin(), shield.failsafe().end());
    EXPECT_GE(DenseClearance(model, q, executed, centres, now, 400), options.margin_m - 1e-9) << "trial " << trial;
  }
  std::printf("%d of 40 accepted\n", accepted);
}

// A robot stopped from outside (measured v = 0 while the held failsafe
// expects it moving) next to a wall it could not approach: the shield
// keeps it at rest, verified, rather than resuming the failsafe from
// rest. Catches: the first commit's order (the stale failsafe through the
// guard and nothing else: it started the robot towards the wall,
// unverified).
TEST(ShieldTest, AStoppedRobotIsNotStartedByAStaleFailsafe) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const ShieldOptions options = Options();
  Shield shield(model, options);
  const int n = model.num_dofs();
  Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd cruise = BaseVelocity(model, 1.0, 0.0);
  for (int step = 0; step < 12; ++step) {
    v = shield.Step(q, v, cruise, nullptr);
    q += kTs * v;
  }
  robot::Data data(model);
  robot::ForwardKinematics(model, data, q);
  robot::ComputeSphereCentres(model, data);
  double front = -std::numeric_limits<double>::infinity();
  for (int s = 0; s < model.num_spheres(); ++s) front = std::max(front, data.p_WS(0, s) + model.spheres[s].radius);
  std::vector<Eigen::Vector3d> wall;
  for (double y = -1.0; y <= 1.0; y += kCell) {
    for (double z = 0.05; z <= 1.6; z += kCell) wall.emplace_back(front + options.margin_m + kRadiusO + 0.005, y, z);
  }
  const fusion::NearestObstacles spheres = Spheres(wall);
  ShieldReport report;
  const Eigen::VectorXd command = shield.Step(q, Eigen::VectorXd::Zero(n), cruise, &spheres, &report);
  EXPECT_EQ(report.source, Source::kFailsafe);
  EXPECT_TRUE(report.verified) << report.reason;
  EXPECT_TRUE(command.isZero(0.0)) << command.transpose();
}

// Nothing known about the velocity (a NaN measurement right after a reset):
// no proposal is verified from a guess; rest is commanded and reported
// unverified. A field covering 0.3 s cannot verify a 1 s stop even when it
// holds no sphere. Catches: taking the unknown velocity for rest and
// verifying from it; skipping the horizon check for an empty set.
TEST(ShieldTest, UnknownVelocityAndShortFields) {
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const int n = model.num_dofs();
  Shield shield(model, Options());
  ShieldReport report;
  const Eigen::VectorXd nan = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  const Eigen::VectorXd command = shield.Step(model.home, nan, BaseVelocity(model, 0.1, 0.0), nullptr, &report);
  EXPECT_EQ(report.source, Source::kFailsafe);
  EXPECT_FALSE(report.verified);
  EXPECT_TRUE(command.isZero(0.0));

  robot::Data data(model);
  const fusion::NearestObstacles empty = Spheres({}, {}, 0.3);
  const Eigen::VectorXd v = BaseVelocity(model, 1.0, 0.0);
  const VelocitySequence motion = ThenStop(model, {v});
  const Verification check = VerifyMotion(model, data, Options(), model.home, v, motion, &empty);
  EXPECT_FALSE(check.ok);
}

}  // namespace
}  // namespace vigil::safety
