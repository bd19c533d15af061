#include "control/nmpc_problem.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <tuple>

#include "robot/errors.h"
#include "safety/shield.h"

namespace vigil::control {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// An acceleration row counts as violated beyond a_max·Ts by this much
// [m/s or rad/s]: the command guard clamps anything over 1e-9, and 1e-6
// of velocity is 1e-7 m of drift per step.
constexpr double kAccelerationTolerance = 1e-6;
// The least centre distance the obstacle cost's tangential curvature
// φ'·(I − nnᵀ)/|Δ| divides by [m]: closer, the Hessian is not exact (it
// would grow without bound as the centres meet).
constexpr double kMinCentreDistance = 1e-3;
}  // namespace

Barrier ObstacleBarrier(double s, double c, double s_min, double s_range) {
  // φ(s) = c/s − c/s_r + c(s − s_r)/s_r² below s_r, 0 beyond: c/s less
  // its first-order Taylor expansion at s_r, so it and its slope vanish
  // there (s_r = ∞ is the plain c/s).
  const bool ranged = std::isfinite(s_range);
  if (ranged && s >= s_range) return {0.0, 0.0, 0.0};
  const auto phi = [&](double x) -> Barrier {
    Barrier b{c / x, -c / (x * x), 2 * c / (x * x * x)};
    if (ranged) {
      b.value += -c / s_range + c * (x - s_range) / (s_range * s_range);
      b.d1 += c / (s_range * s_range);
    }
    return b;
  };
  if (s >= s_min) return phi(s);
  // Second-order Taylor expansion at s_min: finite and still rising as a
  // constraint is violated (the literal c/s flips sign past s = 0).
  const Barrier at = phi(s_min);
  const double ds = s - s_min;
  return {at.value + at.d1 * ds + 0.5 * at.d2 * ds * ds, at.d1 + at.d2 * ds, at.d2};
}

NmpcProblem::PairCost NmpcProblem::PairBarrier(const robot::Data& d, const ObstaclePair& pair) const {
  const double d_min = model_.spheres[pair.robot_sphere].radius + pair.r_O + settings_.d_safety;  // (18)
  const Eigen::Vector3d delta = d.p_WS.col(pair.robot_sphere) - pair.p_O;
  // Coinciding centres (an overlap at q0, or an infeasible iterate) have no
  // direction: any unit vector is a subgradient of |Δ| there.
  const double distance = delta.norm();
  const Eigen::Vector3d normal = distance > 0 ? Eigen::Vector3d(delta / distance) : Eigen::Vector3d::UnitZ();
  return {normal, distance,
          ObstacleBarrier(distance - d_min, settings_.c_obstacle, settings_.barrier_delta_m,
                          settings_.obstacle_cost_range_m < 0 ? std::numeric_limits<double>::infinity()
                                                              : settings_.obstacle_cost_range_m)};  // (21)
}

NmpcProblem::NmpcProblem(const robot::Model& model, const NmpcSettings& settings)
    : model_(model), settings_(settings), n_(model.num_dofs()), now_(model) {
  VIGIL_DEMAND(settings.Np >= 1 && settings.Ts > 0, "NMPC needs Np >= 1 and Ts > 0");
  VIGIL_DEMAND(settings.barrier_delta_m > 0 &&
                   (settings.obstacle_cost_range_m < 0 || settings.obstacle_cost_range_m > settings.barrier_delta_m),
               "the obstacle cost's range must be negative or beyond its quadratic part barrier_delta_m");
  home_weight_ = Eigen::VectorXd::Constant(n_, settings.Qq);
  q_min_ = model.q_min();
  q_max_ = model.q_max();
  if (robot::HasPlanarBase(model.base)) home_weight_.head(3).setConstant(settings.Qq_base);
  data_.assign(settings.Np, robot::Data(model));
  data_q_.assign(settings.Np, Eigen::VectorXd());
  data_jacobians_.assign(settings.Np, false);
  sphere_jacobians_.assign(settings.Np, std::vector<bool>(model.num_spheres(), false));
  // The self-collision pairs by link pair and sphere (ActivateRows' broad
  // phase).
  std::vector<int> first(model.num_links(), -1);
  std::vector<double> radius(model.num_links(), 0.0);
  for (int s = 0; s < model.num_spheres(); ++s) {
    const int link = model.spheres[s].link;
    if (first[link] < 0) first[link] = s;
    radius[link] = std::max(radius[link], (model.spheres[s].p_LC - model.spheres[first[link]].p_LC).norm());
  }
  // (link A, link B, the pair's sphere on A), A ≤ B.
  const auto key = [&](int p) {
    const robot::SelfCollisionPair& pair = model.self_collision_pairs[p];
    const int la = model.spheres[pair.a].link, lb = model.spheres[pair.b].link;
    return la <= lb ? std::tuple(la, lb, pair.a) : std::tuple(lb, la, pair.b);
  };
  const int P = static_cast<int>(model.self_collision_pairs.size());
  self_order_.resize(P);
  for (int p = 0; p < P; ++p) self_order_[p] = p;
  std::stable_sort(self_order_.begin(), self_order_.end(), [&](int x, int y) { return key(x) < key(y); });
  std::pair<int, int> group_links(-1, -1);
  for (int p = 0; p < P; ++p) {
    const auto [la, lb, sphere] = key(self_order_[p]);
    const bool new_group = std::pair(la, lb) != group_links;
    if (new_group) {
      group_links = {la, lb};
      const int here = static_cast<int>(self_spheres_.size());
      self_groups_.push_back({first[la], first[lb], radius[la], radius[lb], 0.0, here, here});
    }
    SelfGroup& group = self_groups_.back();
    if (new_group || self_spheres_.back().sphere != sphere) {
      self_spheres_.push_back({sphere, p, p});
      group.end = static_cast<int>(self_spheres_.size());
    }
    self_spheres_.back().end = p + 1;
    group.max_bound = std::max(group.max_bound, model.self_collision_pairs[self_order_[p]].min_distance);
  }
  // The self-collision rows (k, a, b) are the same every step: built here,
  // not in the first control step (SetInput sets their bounds). The storage
  // after them holds the obstacle rows of up to one obstacle per link and
  // robot sphere (selection cases 1 and 2, control/obstacle_selection.h),
  // and is written once here: the first step neither reallocates nor
  // page-faults it in (that took ~3 ms).
  const size_t self_rows = num_self_candidates();
  const size_t capacity = self_rows + static_cast<size_t>(settings_.Np) * model.num_links() * model.num_spheres();
  candidates_.reserve(capacity);
  // The active list and ActivateRows' buffers hold at most as many (and
  // active_ and merged_ trade storage at every merge: both reserved).
  active_.reserve(capacity);
  merged_.reserve(capacity);
  newly_active_.reserve(capacity);
  for (int k = 1; k <= settings_.Np; ++k) {
    for (const robot::SelfCollisionPair& pair : model_.self_collision_pairs) {
      candidates_.push_back({k, pair.a, pair.b, 0.0, false});
    }
  }
  candidates_.resize(capacity, candidates_.empty() ? Row{1, 0, 0, 0.0, false} : candidates_.front());
  candidates_.resize(self_rows);
}

void NmpcProblem::SetInput(const NmpcInput& input, bool activate_at_initial_guess) {
  VIGIL_DEMAND(input.q0.size() == n_ && input.v0.size() == n_, "q0 and v0 sized as the model");
  VIGIL_DEMAND(static_cast<int>(input.y_ref.size()) == settings_.Np, "one reference per step");
  for (const ObstaclePair& pair : input.obstacles) {
    VIGIL_DEMAND(pair.robot_sphere >= 0 && pair.robot_sphere < model_.num_spheres(),
                 "obstacle pairs name a robot sphere");
  }
  input_ = input;
  nonholonomic_ = model_.base == robot::BaseType::kDifferential;
  // Per pair, the squared centre distance beyond which its cost and
  // derivatives are 0: (d_min + range)² with a 1e-9 margin, so that the
  // exact test (PairBarrier) is 0 beyond it too.
  pair_reach_sq_.resize(input_.obstacles.size());
  for (size_t p = 0; p < input_.obstacles.size(); ++p) {
    const ObstaclePair& pair = input_.obstacles[p];
    const double reach = model_.spheres[pair.robot_sphere].radius + pair.r_O + settings_.d_safety +
                         settings_.obstacle_cost_range_m;
    pair_reach_sq_[p] = settings_.obstacle_cost_range_m < 0 ? std::numeric_limits<double>::infinity()
                                                            : (1 + 1e-9) * reach * reach;
  }
  // q and −q are one orientation; (13) is not: use the reference quaternion
  // in the hemisphere of the current end-effector quaternion.
  robot::Data& now = now_;
  robot::ForwardKinematics(model_, now, input.q0);
  const Eigen::Matrix<double, 7, 1> y0 = robot::EndEffectorPoseVector(model_, now);
  for (auto& y : input_.y_ref) {
    if (y.tail<4>().dot(y0.tail<4>()) < 0) y.tail<4>() *= -1.0;
  }
  robot::ComputeSphereCentres(model_, now);
  // Candidate rows. A row violated at q0 is bounded by its value at q0
  // instead (file comment): the robot may not get closer.
  // The self-collision rows (built by the constructor) get their bounds
  // here; the obstacle rows after them are rebuilt.
  const int P = static_cast<int>(model_.self_collision_pairs.size());
  const size_t self_rows = num_self_candidates();
  candidates_.resize(self_rows);
  self_lower_.resize(P);
  for (int p = 0; p < P; ++p) {
    const robot::SelfCollisionPair& pair = model_.self_collision_pairs[p];
    const double bound = pair.min_distance * pair.min_distance;  // eqs. (14), (16)
    self_lower_[p] = std::min(bound, (now.p_WS.col(pair.a) - now.p_WS.col(pair.b)).squaredNorm());
  }
  for (size_t c = 0; c < self_rows; ++c) {
    candidates_[c].lower = self_lower_[c % P];
    candidates_[c].active = false;
  }
  for (int k = 1; k <= settings_.Np; ++k) {
    for (int p = 0; p < static_cast<int>(input_.obstacles.size()); ++p) {
      const ObstaclePair& pair = input_.obstacles[p];
      if (!ObstacleRowActive(pair.t_reach_s, pair.t_arrive_s, k, settings_)) continue;  // eq. (23)
      const double contact = model_.spheres[pair.robot_sphere].radius + pair.r_O;
      const double d_min = contact + settings_.d_safety;  // (18)
      // No penetration: σ_max brings the row down to contact; a pair that
      // overlaps at q0 may not overlap more.
      const double hard = std::min(contact, (now.p_WS.col(pair.robot_sphere) - pair.p_O).norm());
      candidates_.push_back({k, p, -1, d_min, false, (d_min * d_min - hard * hard) / (2 * d_min), hard});  // (19), soft
    }
  }
  // Acceleration along the plan: a candidate row per joint and step k ≥ 1.
  acc_candidates_.assign((settings_.Np - 1) * n_, false);
  if (settings_.row_activation_m < 0) {
    for (Row& row : candidates_) row.active = true;
    acc_candidates_.assign(acc_candidates_.size(), true);
    RebuildActiveRows();
  } else {
    active_.clear();  // no row is active yet (not the last step's)
    acc_active_.clear();
    num_active_self_ = 0;
    if (activate_at_initial_guess) ActivateRows(InitialGuess());
  }
}

inline Eigen::Vector3d NmpcProblem::RowDelta(const Row& row) const {
  const robot::Data& d = data_[row.k - 1];
  return row.b >= 0 ? Eigen::Vector3d(d.p_WS.col(row.a) - d.p_WS.col(row.b))
                    : Eigen::Vector3d(d.p_WS.col(input_.obstacles[row.a].robot_sphere) -
                                      input_.obstacles[row.a].p_O);
}

void NmpcProblem::RebuildAccelerationRows() {
  acc_active_.clear();
  for (int c = 0; c < static_cast<int>(acc_candidates_.size()); ++c) {
    if (acc_candidates_[c]) acc_active_.push_back(c);
  }
}

void NmpcProblem::RebuildActiveRows() {
  RebuildAccelerationRows();
  // Self-collision rows first, then obstacle rows; each by step (the
  // candidates' own order, SetInput).
  active_.clear();
  const int self_rows = num_self_candidates();
  for (int c = 0; c < self_rows; ++c) {
    if (candidates_[c].active) active_.push_back(c);
  }
  num_active_self_ = static_cast<int>(active_.size());
  for (int c = self_rows; c < static_cast<int>(candidates_.size()); ++c) {
    if (candidates_[c].active) active_.push_back(c);
  }
}

NmpcProblem::RowCheck NmpcProblem::ActivateRows(const Eigen::Ref<const Eigen::VectorXd>& x, double tolerance_m) {
  VIGIL_DEMAND(x.size() >= num_trajectory_variables(), "a point with this problem's trajectory");
  for (int k = 1; k <= settings_.Np; ++k) Positions(x, k);
  RowCheck check;
  newly_active_.clear();
  const bool all = settings_.row_activation_m < 0;
  const auto visit = [&](Row& row) {
    const double d = RowDelta(row).norm();
    const double d_bound = row.b >= 0 ? std::sqrt(row.lower) : row.lower;
    // Violated: below a hard bound (self-collision; an obstacle's contact),
    // or below the soft one while the row is not in the NLP (no slack pays
    // for it there).
    const double hard = row.b >= 0 ? d_bound : row.hard_m;
    const double binding = row.active ? hard : d_bound;
    if (d < binding - tolerance_m) {
      ++check.violated;
      check.worst_m = std::max(check.worst_m, binding - d);
    }
    if (!row.active && (all || d - d_bound < settings_.row_activation_m)) {
      row.active = true;
      newly_active_.push_back(static_cast<int>(&row - candidates_.data()));
    }
  };
  // Self-collision rows, by link pair and then by sphere: a group (or a
  // sphere's rows in it) farther apart than its largest bound plus the
  // activation distance holds no row to activate and none violated (a
  // row's bound is at most its pair's min_distance; a hard bound is the
  // bound itself). Every row is checked when all are active, for its
  // violation.
  const int P = static_cast<int>(model_.self_collision_pairs.size());
  const double skip_beyond = std::max(settings_.row_activation_m, 0.0) + 1e-9;
  for (int k = 1; k <= settings_.Np; ++k) {
    const robot::Data& d = data_[k - 1];
    Row* rows = candidates_.data() + (k - 1) * P;
    for (const SelfGroup& group : self_groups_) {
      const double beyond = group.max_bound + skip_beyond;
      const Eigen::Vector3d anchor_b = d.p_WS.col(group.anchor_b);
      if (!all && (d.p_WS.col(group.anchor_a) - anchor_b).norm() - group.radius_a - group.radius_b > beyond) continue;
      for (int e = group.begin; e < group.end; ++e) {
        const SelfSphere& sphere = self_spheres_[e];
        if (!all && (d.p_WS.col(sphere.sphere) - anchor_b).norm() - group.radius_b > beyond) continue;
        for (int g = sphere.begin; g < sphere.end; ++g) visit(rows[self_order_[g]]);
      }
    }
  }
  for (size_t c = num_self_candidates(); c < candidates_.size(); ++c) visit(candidates_[c]);
  int acc_added = 0;
  // Acceleration rows, per joint: a joint whose speed stays within
  // ½·a_max·Ts over the plan cannot break |v(k) − v(k−1)| ≤ a_max·Ts; one
  // that comes near that speed (0.4·a_max·Ts) at this iterate gets all
  // its rows.
  for (int i = 0; i < n_; ++i) {
    const double limit = settings_.Ts * model_.dofs[i].a_max;
    double fastest = std::abs(input_.v0[i]);
    for (int k = 0; k < settings_.Np; ++k) fastest = std::max(fastest, std::abs(x[v_index(k) + i]));
    for (int k = 1; k < settings_.Np; ++k) {
      const double dv = std::abs(x[v_index(k) + i] - x[v_index(k - 1) + i]);
      if (dv > limit + kAccelerationTolerance) {
        ++check.violated;
        ++check.acceleration_violated;
        check.worst_acceleration = std::max(check.worst_acceleration, dv - limit);
      }
    }
    if (!(all || fastest > 0.4 * limit)) continue;
    for (int k = 1; k < settings_.Np; ++k) {
      const int c = (k - 1) * n_ + i;
      if (!acc_candidates_[c]) {
        acc_candidates_[c] = true;
        ++acc_added;
      }
    }
  }
  // The new distance rows merge into the active list (sorted by candidate:
  // self-collision rows first); the acceleration rows' short list is rebuilt.
  if (!newly_active_.empty()) {
    std::sort(newly_active_.begin(), newly_active_.end());
    merged_.clear();
    std::merge(active_.begin(), active_.end(), newly_active_.begin(), newly_active_.end(), std::back_inserter(merged_));
    active_.swap(merged_);
    num_active_self_ = static_cast<int>(std::lower_bound(active_.begin(), active_.end(), num_self_candidates()) -
                                        active_.begin());
  }
  if (acc_added) RebuildAccelerationRows();
  check.added = static_cast<int>(newly_active_.size()) + acc_added;
  return check;
}

void NmpcProblem::ActivateAllAccelerationRows() {
  acc_candidates_.assign(acc_candidates_.size(), true);
  RebuildActiveRows();
}

int NmpcProblem::num_self_collision_constraints() const { return num_active_self_; }

int NmpcProblem::num_obstacle_constraints() const {
  return static_cast<int>(active_.size()) - num_active_self_;
}

int NmpcProblem::num_nonholonomic_constraints() const { return nonholonomic_ ? settings_.Np : 0; }

int NmpcProblem::num_acceleration_constraints() const { return static_cast<int>(acc_active_.size()); }

int NmpcProblem::distance_row_offset() const {
  return settings_.Np * n_ + num_nonholonomic_constraints() + num_acceleration_constraints();
}

int NmpcProblem::num_constraints() const { return distance_row_offset() + static_cast<int>(active_.size()); }

void NmpcProblem::VariableBounds(CapacityVector& lower, CapacityVector& upper) const {
  lower.resize(num_variables());
  upper.resize(num_variables());
  for (int r = num_active_self_, j = num_trajectory_variables(); r < static_cast<int>(active_.size()); ++r, ++j) {
    lower[j] = 0.0;  // the soft margin's slack
    upper[j] = candidates_[active_[r]].slack_max;
  }
  for (int k = 0; k < settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      const robot::Dof& dof = model_.dofs[i];
      // Eqs. (9)–(10) with (k + 1)·Ts: read literally (k·Ts from k = 0)
      // they pin the applied v(0) to the measured v0, and the robot could
      // never change speed. A measured v0 beyond the limit must not invert
      // them.
      const double ramp = (k + 1) * settings_.Ts * dof.a_max;
      // The terminal condition: from v(k) the robot can still brake to
      // rest by the horizon's end, |v(k)| ≤ (Np − k)·a_max·Ts (v(Np) = 0
      // is one acceleration step after v(Np − 1)), so every plan ends at
      // rest and is itself a stop. Implied by the acceleration rows; as
      // bounds it costs the solver nothing.
      const double brake = (settings_.Np - k) * settings_.Ts * dof.a_max;
      const double hi = std::min({dof.v_max, brake, input_.v0[i] + ramp});
      const double lo = std::min(std::max({-dof.v_max, -brake, input_.v0[i] - ramp}), hi);
      lower[v_index(k) + i] = lo;
      upper[v_index(k) + i] = std::max(hi, lo);
    }
  }
  for (int k = 1; k <= settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      lower[q_index(k) + i] = model_.dofs[i].q_min;  // eq. (7)
      upper[q_index(k) + i] = model_.dofs[i].q_max;
    }
  }
}

void NmpcProblem::ConstraintBounds(CapacityVector& lower, CapacityVector& upper) const {
  lower = Eigen::VectorXd::Zero(num_constraints());
  upper = Eigen::VectorXd::Zero(num_constraints());
  int row = settings_.Np * n_ + num_nonholonomic_constraints();
  for (int c : acc_active_) {  // |v(k) − v(k−1)| ≤ a_max·Ts
    const double dv = settings_.Ts * model_.dofs[c % n_].a_max;
    lower[row] = -dv;
    upper[row++] = dv;
  }
  for (int c : active_) {
    const Row& r = candidates_[c];
    lower[row] = r.b >= 0 ? r.lower : r.lower * r.lower;
    upper[row++] = kInf;
  }
}

const CapacityVector& NmpcProblem::InitialGuess() {
  // The shield's stop along the path from v0 (every joint scaled alike,
  // at most a_max·Ts a step: safety::StopAlongPath): within the ramps, the
  // acceleration rows and the terminal condition. From rest (or a
  // non-finite v0): v = 0, q(k) = q0.
  const int m = safety::StopSteps(model_, input_.v0, settings_.Ts);
  Eigen::VectorXd& x = guess_trajectory_;
  x.setZero(num_trajectory_variables());
  guess_q_ = input_.q0;
  for (int k = 0; k < settings_.Np; ++k) {
    if (k + 1 < m) x.segment(v_index(k), n_) = input_.v0 * safety::StopScale(k + 1, m);  // the last, + 0
    guess_q_ += settings_.Ts * x.segment(v_index(k), n_);
    x.segment(q_index(k + 1), n_) = guess_q_.cwiseMax(q_min_).cwiseMin(q_max_);
  }
  WithSlacks(x, guess_);
  return guess_;
}

Eigen::VectorXd NmpcProblem::WithSlacks(const Eigen::Ref<const Eigen::VectorXd>& x) {
  CapacityVector full;
  WithSlacks(x, full);
  return full;
}

void NmpcProblem::WithSlacks(const Eigen::Ref<const Eigen::VectorXd>& x, CapacityVector& full) {
  const int traj = num_trajectory_variables();
  VIGIL_DEMAND(x.size() >= traj, "a point with this problem's trajectory");
  {
    // x may not view full's storage (resizing full would move or overwrite it).
    const auto at = [](const double* p) { return reinterpret_cast<std::uintptr_t>(p); };
    const std::uintptr_t x_begin = at(x.data()), x_end = x_begin + sizeof(double) * x.size();
    const std::uintptr_t full_begin = at(full.data()), full_end = full_begin + sizeof(double) * full.capacity();
    VIGIL_DEMAND(x_end <= full_begin || x_begin >= full_end, "WithSlacks into its own argument (or storage x views)");
  }
  full.resize(num_variables());
  full.head(traj) = x.head(traj);
  for (int k = 1; k <= settings_.Np; ++k) Positions(x, k);
  for (int r = num_active_self_, j = traj; r < static_cast<int>(active_.size()); ++r, ++j) {
    const Row& row = candidates_[active_[r]];
    full[j] = std::clamp((row.lower * row.lower - RowDelta(row).squaredNorm()) / (2 * row.lower), 0.0, row.slack_max);
  }
}

Eigen::VectorXd NmpcProblem::ShiftedPlan(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  VIGIL_DEMAND(x.size() >= num_trajectory_variables(), "a plan with this problem's trajectory");
  Eigen::VectorXd shifted = x.head(num_trajectory_variables());
  ShiftPlan(shifted);
  return shifted;
}

void NmpcProblem::ShiftPlan(Eigen::VectorXd& x) const {
  VIGIL_DEMAND(x.size() >= num_trajectory_variables(), "a plan with this problem's trajectory");
  // Forward, each block from the one after it: in place.
  for (int k = 0; k + 1 < settings_.Np; ++k) x.segment(v_index(k), n_) = x.segment(v_index(k + 1), n_);
  for (int k = 1; k < settings_.Np; ++k) x.segment(q_index(k), n_) = x.segment(q_index(k + 1), n_);
}

void NmpcProblem::Positions(const Eigen::Ref<const Eigen::VectorXd>& x, int k) {
  const auto q = x.segment(q_index(k), n_);
  Eigen::VectorXd& held = data_q_[k - 1];
  if (held.size() == n_ && held == q) return;
  robot::ForwardKinematics(model_, data_[k - 1], q);
  robot::ComputeSphereCentres(model_, data_[k - 1]);
  held = q;
  data_jacobians_[k - 1] = false;
  std::fill(sphere_jacobians_[k - 1].begin(), sphere_jacobians_[k - 1].end(), false);
}

void NmpcProblem::Kinematics(const Eigen::Ref<const Eigen::VectorXd>& x, int k) {
  Positions(x, k);
  if (data_jacobians_[k - 1]) return;
  robot::ComputeEndEffectorJacobian(model_, data_[k - 1]);
  data_jacobians_[k - 1] = true;
}

NmpcProblem::SphereJacobianBlock NmpcProblem::SphereJacobian(int k, int s) {
  robot::Data& d = data_[k - 1];
  if (!sphere_jacobians_[k - 1][s]) {
    robot::ComputeSphereJacobian(model_, d, s);
    sphere_jacobians_[k - 1][s] = true;
  }
  return robot::SphereJacobian(model_, d, s);
}

Eigen::Matrix<double, 7, 1> NmpcProblem::PoseError(int k) const {
  return robot::EndEffectorPoseVector(model_, data_[k - 1]) - input_.y_ref[k - 1];
}

double NmpcProblem::PoseWeight(int row, int k) const {
  const double q = row < 3 ? settings_.Qe_position : settings_.Qe_orientation;
  return k == settings_.Np ? q * (1.0 + settings_.Re_factor) : q;  // F (11) + E (12) at Np
}

namespace {

// Weight of the obstacle cost at step k: F_O from (20), plus E_O = f_O·F_O (22) at Np.
double ObstacleCostWeight(int k, const NmpcSettings& s) { return k == s.Np ? 1.0 + s.f_obstacle : 1.0; }

}  // namespace

double NmpcProblem::Objective(const Eigen::Ref<const Eigen::VectorXd>& x) {
  double f = 0.0;
  for (int k = 0; k < settings_.Np; ++k) f += settings_.Qv * x.segment(v_index(k), n_).squaredNorm();
  for (int k = 1; k <= settings_.Np; ++k) {
    Positions(x, k);
    const auto dq = x.segment(q_index(k), n_) - model_.home;
    const double rq = k == settings_.Np ? settings_.Rq : 0.0;
    f += (dq.array().square() * (home_weight_.array() + rq)).sum();
    const Eigen::Matrix<double, 7, 1> e = PoseError(k);
    for (int r = 0; r < 7; ++r) f += PoseWeight(r, k) * e[r] * e[r];
    for (size_t p = 0; p < input_.obstacles.size(); ++p) {
      if (!PairInCostRange(data_[k - 1], p)) continue;
      f += ObstacleCostWeight(k, settings_) * PairBarrier(data_[k - 1], input_.obstacles[p]).barrier.value;
    }
  }
  const auto slack = x.tail(num_obstacle_constraints());
  f += settings_.slack_l1 * slack.sum() + settings_.slack_l2 * slack.squaredNorm();
  return f;
}

void NmpcProblem::Gradient(const Eigen::Ref<const Eigen::VectorXd>& x, CapacityVector& grad) {
  grad = Eigen::VectorXd::Zero(num_variables());
  const int S = num_obstacle_constraints();
  grad.tail(S) = Eigen::VectorXd::Constant(S, settings_.slack_l1) + 2 * settings_.slack_l2 * x.tail(S);
  for (int k = 0; k < settings_.Np; ++k) {
    grad.segment(v_index(k), n_) = 2 * settings_.Qv * x.segment(v_index(k), n_);
  }
  for (int k = 1; k <= settings_.Np; ++k) {
    Kinematics(x, k);
    const robot::Data& d = data_[k - 1];
    auto g = grad.segment(q_index(k), n_);
    const double rq = k == settings_.Np ? settings_.Rq : 0.0;
    g.array() += 2 * (x.segment(q_index(k), n_) - model_.home).array() * (home_weight_.array() + rq);
    Eigen::Matrix<double, 7, 1> we = PoseError(k);
    for (int r = 0; r < 7; ++r) we[r] *= 2 * PoseWeight(r, k);
    g.noalias() += d.J_ee.transpose().lazyProduct(we);
    for (size_t p = 0; p < input_.obstacles.size(); ++p) {
      if (!PairInCostRange(d, p)) continue;
      const ObstaclePair& pair = input_.obstacles[p];
      const auto [normal, distance, b] = PairBarrier(d, pair);
      if (b.d1 == 0.0 && b.d2 == 0.0) continue;  // beyond the cost's range
      // ∇h = Jᵀ n: h = |p_i − p_O| − d_min.
      g.noalias() += SphereJacobian(k, pair.robot_sphere)
                         .transpose()
                         .lazyProduct((ObstacleCostWeight(k, settings_) * b.d1) * normal);
    }
  }
}

void NmpcProblem::Constraints(const Eigen::Ref<const Eigen::VectorXd>& x, CapacityVector& g) {
  g.resize(num_constraints());
  g.segment(0, n_) = x.segment(q_index(1), n_) - input_.q0 - settings_.Ts * x.segment(v_index(0), n_);
  for (int k = 1; k < settings_.Np; ++k) {
    g.segment(k * n_, n_) =
        x.segment(q_index(k + 1), n_) - x.segment(q_index(k), n_) - settings_.Ts * x.segment(v_index(k), n_);
  }
  int row = settings_.Np * n_;
  if (nonholonomic_) {
    for (int k = 0; k < settings_.Np; ++k) {
      const double yaw = k == 0 ? input_.q0[2] : x[q_index(k) + 2];
      g[row++] = -std::sin(yaw) * x[v_index(k)] + std::cos(yaw) * x[v_index(k) + 1];
    }
  }
  for (int c : acc_active_) {
    const int k = c / n_ + 1, i = c % n_;
    g[row++] = x[v_index(k) + i] - x[v_index(k - 1) + i];
  }
  for (int k = 1; k <= settings_.Np; ++k) Positions(x, k);
  for (int r = 0; r < static_cast<int>(active_.size()); ++r) {
    const Row& c = candidates_[active_[r]];
    g[row++] = c.b >= 0 ? RowDelta(c).squaredNorm()  // eqs. (15)
                        : RowDelta(c).squaredNorm() + 2 * c.lower * x[num_trajectory_variables() + r - num_active_self_];  // (17), soft
  }
}

void NmpcProblem::JacobianStructure(std::vector<int>& rows, std::vector<int>& cols) const {
  rows.clear();
  cols.clear();
  for (int k = 0; k < settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      const int row = k * n_ + i;
      rows.push_back(row);
      cols.push_back(q_index(k + 1) + i);
      if (k >= 1) {
        rows.push_back(row);
        cols.push_back(q_index(k) + i);
      }
      rows.push_back(row);
      cols.push_back(v_index(k) + i);
    }
  }
  int row = settings_.Np * n_;
  if (nonholonomic_) {
    for (int k = 0; k < settings_.Np; ++k, ++row) {
      for (int c : {v_index(k), v_index(k) + 1}) {
        rows.push_back(row);
        cols.push_back(c);
      }
      if (k >= 1) {
        rows.push_back(row);
        cols.push_back(q_index(k) + 2);
      }
    }
  }
  for (int c : acc_active_) {
    const int k = c / n_ + 1, i = c % n_;
    rows.push_back(row);
    cols.push_back(v_index(k) + i);
    rows.push_back(row++);
    cols.push_back(v_index(k - 1) + i);
  }
  for (int r = 0; r < static_cast<int>(active_.size()); ++r, ++row) {
    const Row& c = candidates_[active_[r]];
    for (int i = 0; i < n_; ++i) {
      rows.push_back(row);
      cols.push_back(q_index(c.k) + i);
    }
    if (c.b < 0) {  // the slack
      rows.push_back(row);
      cols.push_back(num_trajectory_variables() + r - num_active_self_);
    }
  }
}

void NmpcProblem::JacobianValues(const Eigen::Ref<const Eigen::VectorXd>& x, std::vector<double>& values) {
  values.clear();
  for (int k = 0; k < settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      values.push_back(1.0);
      if (k >= 1) values.push_back(-1.0);
      values.push_back(-settings_.Ts);
    }
  }
  if (nonholonomic_) {
    for (int k = 0; k < settings_.Np; ++k) {
      const double yaw = k == 0 ? input_.q0[2] : x[q_index(k) + 2];
      const double c = std::cos(yaw), s = std::sin(yaw);
      values.push_back(-s);
      values.push_back(c);
      if (k >= 1) values.push_back(-c * x[v_index(k)] - s * x[v_index(k) + 1]);
    }
  }
  for (int r = 0; r < num_acceleration_constraints(); ++r) {
    values.push_back(1.0);
    values.push_back(-1.0);
  }
  for (int k = 1; k <= settings_.Np; ++k) Kinematics(x, k);
  for (int c : active_) {
    const Row& r = candidates_[c];
    const int a = r.b >= 0 ? r.a : input_.obstacles[r.a].robot_sphere;
    // |Δ|² in both kinds: 2Δᵀ(J_a − J_b); an obstacle row's slack enters
    // as 2·d_min·σ.
    const Eigen::Vector3d delta = 2 * RowDelta(r);
    jacobian_ = SphereJacobian(r.k, a);
    if (r.b >= 0) jacobian_ -= SphereJacobian(r.k, r.b);
    for (int i = 0; i < n_; ++i) values.push_back(delta.dot(jacobian_.col(i)));
    if (r.b < 0) values.push_back(2 * r.lower);
  }
}

void NmpcProblem::HessianStructure(std::vector<int>& rows, std::vector<int>& cols) const {
  rows.clear();
  cols.clear();
  for (int k = 0; k < settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      rows.push_back(v_index(k) + i);
      cols.push_back(v_index(k) + i);
    }
  }
  for (int k = 1; k <= settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j <= i; ++j) {
        rows.push_back(q_index(k) + i);
        cols.push_back(q_index(k) + j);
      }
    }
  }
  if (nonholonomic_) {  // ∂²/∂q3(k)∂v1(k), ∂²/∂q3(k)∂v2(k)
    for (int k = 1; k < settings_.Np; ++k) {
      for (int c : {v_index(k), v_index(k) + 1}) {
        rows.push_back(q_index(k) + 2);
        cols.push_back(c);
      }
    }
  }
  for (int j = num_trajectory_variables(); j < num_variables(); ++j) {  // the slacks' L2 term
    rows.push_back(j);
    cols.push_back(j);
  }
}

void NmpcProblem::HessianValues(const Eigen::Ref<const Eigen::VectorXd>& x, double sigma,
                                const Eigen::Ref<const Eigen::VectorXd>& lambda, std::vector<double>& values) {
  values.clear();
  for (int k = 0; k < settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) values.push_back(sigma * 2 * settings_.Qv);
  }
  // Per step's n×n block (kept between calls: no allocation for this size).
  std::vector<Eigen::MatrixXd>& H = hessian_blocks_;
  sphere_touched_.resize(model_.num_spheres(), false);
  sphere_metric_.resize(model_.num_spheres());
  sphere_weight_.resize(model_.num_spheres());
  H.resize(settings_.Np);
  for (Eigen::MatrixXd& h : H) h.setZero(n_, n_);
  jacobian_.resize(3, n_);
  for (int k = 1; k <= settings_.Np; ++k) Kinematics(x, k);
  // ∇²|p − c|² = 2 JᵀJ + Σ_c 2(p − c)_c ∇²p_c, and the same for differences.
  const auto add_distance_hessian = [&](Eigen::MatrixXd& h, int k, int a, int b, const Eigen::Vector3d& p_O,
                                        double weight) {
    const robot::Data& d = data_[k - 1];
    const Eigen::Vector3d p_b = b >= 0 ? Eigen::Vector3d(d.p_WS.col(b)) : p_O;
    const Eigen::Vector3d delta = d.p_WS.col(a) - p_b;
    Eigen::Matrix3Xd& J = jacobian_;
    J = SphereJacobian(k, a);
    if (b >= 0) J -= SphereJacobian(k, b);
    weighted_jacobian_.noalias() = (weight * 2) * J;
    h.noalias() += weighted_jacobian_.transpose().lazyProduct(J);
    robot::AddPointHessian(model_, d, model_.spheres[a].link, d.p_WS.col(a), weight * 2 * delta, h);
    if (b >= 0) robot::AddPointHessian(model_, d, model_.spheres[b].link, p_b, -weight * 2 * delta, h);
  };
  for (int k = 1; k <= settings_.Np; ++k) {
    const robot::Data& d = data_[k - 1];
    Eigen::MatrixXd& h = H[k - 1];
    const double rq = k == settings_.Np ? settings_.Rq : 0.0;
    h.diagonal().array() += sigma * 2 * (home_weight_.array() + rq);
    // Pose error: 2 J_eᵀ W J_e + Σ_c 2 W_c e_c ∇²f_c.
    Eigen::Matrix<double, 7, 1> w;
    for (int r = 0; r < 7; ++r) w[r] = PoseWeight(r, k);
    weighted_ee_.noalias() = (sigma * 2 * w).asDiagonal() * d.J_ee;
    h.noalias() += d.J_ee.transpose().lazyProduct(weighted_ee_);
    robot::AddEndEffectorHessian(model_, d, sigma * 2 * w.cwiseProduct(PoseError(k)), h);
    // Obstacle cost: φ''∇h∇hᵀ + φ'∇²h, with ∇h = Jᵀn and
    // ∇²h = Jᵀ(I − nnᵀ)J/|Δ| + Σ_c n_c ∇²p_c (h = |Δ| − d_min). Each pair's
    // term is Jᵀ[t·I + (wφ'' − t)·nnᵀ]J + wφ'·Σ_c n_c ∇²p_c (t = wφ'/|Δ|),
    // linear in the 3×3 matrix and in the point Hessian's weights: summed
    // per robot sphere first, so that each sphere's Jacobian is multiplied
    // (and its point Hessian formed) once, not once per pair.
    touched_spheres_.clear();
    for (size_t p = 0; p < input_.obstacles.size(); ++p) {
      if (!PairInCostRange(d, p)) continue;
      const ObstaclePair& pair = input_.obstacles[p];
      const auto [normal, distance, b] = PairBarrier(d, pair);
      if (b.d1 == 0.0 && b.d2 == 0.0) continue;  // beyond the cost's range
      const double weight = sigma * ObstacleCostWeight(k, settings_);
      const double tangent = weight * b.d1 / std::max(distance, kMinCentreDistance);
      const int s = pair.robot_sphere;
      if (!sphere_touched_[s]) {
        sphere_touched_[s] = true;
        touched_spheres_.push_back(s);
        sphere_metric_[s].setZero();
        sphere_weight_[s].setZero();
      }
      sphere_metric_[s].diagonal().array() += tangent;
      sphere_metric_[s].noalias() += ((weight * b.d2 - tangent) * normal) * normal.transpose();
      sphere_weight_[s] += weight * b.d1 * normal;
    }
    for (const int s : touched_spheres_) {
      sphere_touched_[s] = false;
      const auto J = SphereJacobian(k, s);
      const std::vector<int>& support = model_.links[model_.spheres[s].link].support;
      if (static_cast<int>(support.size()) == n_) {
        jacobian_.noalias() = sphere_metric_[s] * J;
        h.noalias() += J.transpose().lazyProduct(jacobian_);
      } else {
        // Only the joints that move the sphere's link have columns (the
        // platform's spheres: its three).
        for (const int b : support) jacobian_.col(b).noalias() = sphere_metric_[s] * J.col(b);
        for (const int b : support) {
          for (const int a : support) h(a, b) += J.col(a).dot(jacobian_.col(b));
        }
      }
      robot::AddPointHessian(model_, d, model_.spheres[s].link, d.p_WS.col(s), sphere_weight_[s], h);
    }
  }
  int row = settings_.Np * n_;
  std::vector<double>& cross = hessian_cross_;  // the non-holonomic rows' mixed terms
  cross.clear();
  if (nonholonomic_) {
    for (int k = 0; k < settings_.Np; ++k, ++row) {
      if (k == 0) continue;  // linear in v(0): q3(0) is measured
      const double yaw = x[q_index(k) + 2], c = std::cos(yaw), s = std::sin(yaw);
      const double v1 = x[v_index(k)], v2 = x[v_index(k) + 1];
      H[k - 1](2, 2) += lambda[row] * (s * v1 - c * v2);
      cross.push_back(-lambda[row] * c);
      cross.push_back(-lambda[row] * s);
    }
  }
  row += num_acceleration_constraints();  // linear: no curvature
  for (int c : active_) {
    const Row& r = candidates_[c];
    const double l = lambda[row++];
    const int a = r.b >= 0 ? r.a : input_.obstacles[r.a].robot_sphere;
    const Eigen::Vector3d p_O = r.b >= 0 ? Eigen::Vector3d::Zero() : input_.obstacles[r.a].p_O;
    add_distance_hessian(H[r.k - 1], r.k, a, r.b, p_O, l);
  }
  for (int k = 1; k <= settings_.Np; ++k) {
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j <= i; ++j) values.push_back(H[k - 1](i, j));
    }
  }
  values.insert(values.end(), cross.begin(), cross.end());
  for (int j = num_trajectory_variables(); j < num_variables(); ++j) values.push_back(sigma * 2 * settings_.slack_l2);
}

}  // namespace vigil::control
