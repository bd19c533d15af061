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

std::vector<ObstaclePair> SelectObstacles(ObstacleSelection selection, const robot::Model& model,
                                          const robot::Data& data,
                                          const fusion::NearestObstacles& obstacles) {
  std::vector<ObstaclePair> pairs;
  if (obstacles.obstacles().empty()) return pairs;
  const double r_O = obstacles.radius_m();
  const auto add = [&](int sphere, int o, bool keep_t_reach) {
    const fusion::ObstacleSphere& obstacle = obstacles.obstacles()[o];
    pairs.push_back({sphere, obstacle.p_W, r_O, keep_t_reach ? double(obstacle.t_reach_s) : 0.0,
                     double(obstacle.t_arrive_s)});
  };
  switch (selection) {
    case ObstacleSelection::kCase1:
    case ObstacleSelection::kCase2: {
      std::vector<int> nearest;
      for (const fusion::LinkPair& p : obstacles.PerLink(model, data)) {
        if (p.obstacle >= 0) nearest.push_back(p.obstacle);
      }
      std::sort(nearest.begin(), nearest.end());
      nearest.erase(std::unique(nearest.begin(), nearest.end()), nearest.end());
      for (int s = 0; s < model.num_spheres(); ++s) {
        for (int o : nearest) add(s, o, selection == ObstacleSelection::kCase2);
      }
      break;
    }
    case ObstacleSelection::kCase3:
      for (const fusion::SpherePair& p : obstacles.PerLinkForAllSpheres(model, data)) {
        if (p.obstacle >= 0) add(p.robot_sphere, p.obstacle, true);
      }
      break;
    case ObstacleSelection::kCase4:
      for (const fusion::SpherePair& p : obstacles.PerSphere(model, data)) {
        if (p.obstacle >= 0) add(p.robot_sphere, p.obstacle, true);
      }
      break;
  }
  return pairs;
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
