#include "control/obstacle_selection.h"

#include <algorithm>
#include <limits>
#include <string>

#include "robot/errors.h"

namespace vigil::control {

ObstacleSelection ParseObstacleSelection(std::string_view text) {
  for (int c = 1; c <= 4; ++c) {
    if (text == std::to_string(c) || text == "case" + std::to_string(c)) {
      return static_cast<ObstacleSelection>(c);
    }
  }
  throw InputError("obstacle selection: expected case1, case2, case3 or case4, found '" +
                   std::string(text) + "'");
}

std::string_view ToString(ObstacleSelection selection) {
  switch (selection) {
    case ObstacleSelection::kCase1: return "case1";
    case ObstacleSelection::kCase2: return "case2";
    case ObstacleSelection::kCase3: return "case3";
    case ObstacleSelection::kCase4: return "case4";
  }
  return "unknown";
}

ObstaclePair PairWith(ObstacleSelection selection, const fusion::NearestObstacles& obstacles, int robot_sphere,
                      int obstacle) {
  const fusion::ObstacleSphere& o = obstacles.obstacles()[obstacle];
  return {robot_sphere, o.p_W, obstacles.radius_m(), selection == ObstacleSelection::kCase1 ? 0.0 : double(o.t_reach_s),
          double(o.t_arrive_s)};
}

std::vector<ObstaclePair> SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                                          const robot::Data& data,
                                          const fusion::NearestObstacles& obstacles) {
  return SelectObstacles(selection, model, obstacles.PerSphere(model, data), obstacles);
}

std::vector<ObstaclePair> SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                                          const std::vector<fusion::SpherePair>& nearest,
                                          const fusion::NearestObstacles& obstacles) {
  std::vector<ObstaclePair> pairs;
  SelectObstacles(selection, model, nearest, obstacles, pairs);
  return pairs;
}

void SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                     const std::vector<fusion::SpherePair>& nearest, const fusion::NearestObstacles& obstacles,
                     std::vector<ObstaclePair>& pairs) {
  SelectionWorkspace workspace;
  SelectObstacles(selection, model, nearest, obstacles, pairs, workspace);
}

void SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                     const std::vector<fusion::SpherePair>& nearest, const fusion::NearestObstacles& obstacles,
                     std::vector<ObstaclePair>& pairs, SelectionWorkspace& workspace) {
  pairs.clear();
  if (obstacles.obstacles().empty()) return;
  VIGIL_DEMAND(static_cast<int>(nearest.size()) == model.num_spheres(), "one nearest obstacle per robot sphere");
  const auto add = [&](int sphere, int o) { pairs.push_back(PairWith(selection, obstacles, sphere, o)); };
  switch (selection) {
    case ObstacleSelection::kCase1:
    case ObstacleSelection::kCase2: {
      std::vector<int>& nearest_to_links = workspace.link_obstacles;
      nearest_to_links.clear();
      fusion::LinkPairsByLink(model, nearest, workspace.by_link);
      for (const fusion::LinkPair& p : workspace.by_link) {
        if (p.obstacle >= 0) nearest_to_links.push_back(p.obstacle);
      }
      std::sort(nearest_to_links.begin(), nearest_to_links.end());
      nearest_to_links.erase(std::unique(nearest_to_links.begin(), nearest_to_links.end()), nearest_to_links.end());
      for (int s = 0; s < model.num_spheres(); ++s) {
        for (int o : nearest_to_links) add(s, o);
      }
      break;
    }
    case ObstacleSelection::kCase3: {
      fusion::LinkPairsByLink(model, nearest, workspace.by_link);
      for (int s = 0; s < model.num_spheres(); ++s) {
        const int o = workspace.by_link[model.spheres[s].link].obstacle;
        if (o >= 0) add(s, o);
      }
      break;
    }
    case ObstacleSelection::kCase4:
      for (const fusion::SpherePair& p : nearest) {
        if (p.obstacle >= 0) add(p.robot_sphere, p.obstacle);
      }
      break;
  }
}

double MinimumClearance(const robot::Model& model, const robot::Data& data,
                        const fusion::NearestObstacles& obstacles) {
  double clearance = std::numeric_limits<double>::infinity();
  for (const fusion::SpherePair& p : obstacles.PerSphere(model, data)) {
    clearance = std::min(clearance, p.distance_m);
  }
  return clearance;
}

}  // namespace vigil::control
