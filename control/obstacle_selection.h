#pragma once
/// @file
/// Which robot–obstacle pairs the NMPC sees (paper, Section V-B). The
/// monitoring's obstacle spheres (one radius, each with its T_O) and the
/// robot at q0 give, per case:
///  1. every obstacle sphere that is nearest to some link, paired with every
///     robot sphere; no reachability pruning;
///  2. the same pairs, pruned per step by eq. (23);
///  3. each robot sphere with the obstacle nearest to its link;
///  4. each robot sphere with the obstacle nearest to it.
/// Cases 2–4 keep each pair's T_O for eq. (23); case 1 sets T_O = 0.

#include <string_view>
#include <vector>

#include "control/nmpc_problem.h"
#include "fusion/nearest_obstacles.h"
#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::control {

enum class ObstacleSelection { kCase1 = 1, kCase2 = 2, kCase3 = 3, kCase4 = 4 };

/// "case1" … "case4" (or "1" … "4"); throws InputError otherwise.
ObstacleSelection ParseObstacleSelection(std::string_view text);
std::string_view ToString(ObstacleSelection selection);

/// Robot sphere `robot_sphere` paired with obstacle sphere `obstacle` of
/// `obstacles`, as `selection` pairs them: with the obstacle's T_O for
/// eq. (23), except case 1 (T_O = 0, no pruning), and its T_A.
ObstaclePair PairWith(ObstacleSelection selection, const fusion::NearestObstacles& obstacles, int robot_sphere,
                      int obstacle);

/// The pairs for the robot at `data` (after ForwardKinematics and
/// ComputeSphereCentres). No obstacles: no pairs.
std::vector<ObstaclePair> SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                                          const robot::Data& data,
                                          const fusion::NearestObstacles& obstacles);
/// The same from each robot sphere's nearest obstacle at q0
/// (`obstacles.PerSphere` at `data`), which the controller keeps.
std::vector<ObstaclePair> SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                                          const std::vector<fusion::SpherePair>& nearest,
                                          const fusion::NearestObstacles& obstacles);
/// The same into `pairs` (replaced; its storage kept: case 4 allocates
/// nothing once it holds as many pairs).
void SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                     const std::vector<fusion::SpherePair>& nearest, const fusion::NearestObstacles& obstacles,
                     std::vector<ObstaclePair>& pairs);
/// Cases 1–3's per-link storage, kept by a caller between steps.
struct SelectionWorkspace {
  std::vector<fusion::LinkPair> by_link;  ///< Per link: its nearest pair (fusion::LinkPairsByLink).
  std::vector<int> link_obstacles;  ///< Cases 1–2: those obstacles, sorted, each once.
};
/// The same into `pairs` (replaced; its storage kept, and the workspace's:
/// a selection no larger than one made before allocates nothing).
void SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                     const std::vector<fusion::SpherePair>& nearest, const fusion::NearestObstacles& obstacles,
                     std::vector<ObstaclePair>& pairs, SelectionWorkspace& workspace);

/// The smallest clearance |p_i − p_O| − r_i − r_O over every robot sphere
/// and its nearest obstacle sphere at `data` [m]; +inf without obstacles.
double MinimumClearance(const robot::Model& model, const robot::Data& data,
                        const fusion::NearestObstacles& obstacles);

}  // namespace vigil::control
