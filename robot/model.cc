#include "robot/model.h"

#include <algorithm>
#include <set>
#include <utility>

#include "robot/errors.h"

namespace vigil::robot {

std::string_view ToString(BaseType base) {
  switch (base) {
    case BaseType::kFixed:
      return "fixed";
    case BaseType::kOmni:
      return "omni";
    case BaseType::kDifferential:
      return "differential";
  }
  return "unknown";
}

int Model::num_urdf_links() const {
  return static_cast<int>(std::count_if(
      links.begin(), links.end(), [](const Link& l) { return !l.is_virtual; }));
}

int Model::FindLink(std::string_view link_name) const {
  for (int i = 0; i < num_links(); ++i) {
    if (links[i].name == link_name) return i;
  }
  return -1;
}

int Model::FindDof(std::string_view dof_name) const {
  for (int i = 0; i < num_dofs(); ++i) {
    if (dofs[i].name == dof_name) return i;
  }
  return -1;
}

int Model::FindHeldJoint(std::string_view joint_name) const {
  for (size_t i = 0; i < held_joints.size(); ++i) {
    if (held_joints[i].name == joint_name) return static_cast<int>(i);
  }
  return -1;
}

namespace {
template <typename Field>
Eigen::VectorXd Collect(const std::vector<Dof>& dofs, Field field) {
  Eigen::VectorXd out(dofs.size());
  for (size_t i = 0; i < dofs.size(); ++i) out[i] = dofs[i].*field;
  return out;
}
}  // namespace

Eigen::VectorXd Model::q_min() const { return Collect(dofs, &Dof::q_min); }
Eigen::VectorXd Model::q_max() const { return Collect(dofs, &Dof::q_max); }
Eigen::VectorXd Model::v_max() const { return Collect(dofs, &Dof::v_max); }
Eigen::VectorXd Model::a_max() const { return Collect(dofs, &Dof::a_max); }

void FinalizeModel(Model& model) {
  // Support sets and rigid bodies, in one pass over the topological order.
  int num_bodies = 0;
  std::set<std::pair<int, int>> adjacent_bodies;
  for (int i = 0; i < model.num_links(); ++i) {
    Link& link = model.links[i];
    VIGIL_DEMAND(link.parent < i, "links must be in topological order");
    if (link.parent < 0) {
      link.support.clear();
      link.body = num_bodies++;
    } else {
      const Link& parent = model.links[link.parent];
      link.support = parent.support;
      link.body = link.dof < 0 ? parent.body : num_bodies++;
      if (link.dof >= 0) {
        adjacent_bodies.insert(std::minmax(parent.body, link.body));
      }
    }
    if (link.dof >= 0) {
      VIGIL_DEMAND(link.support.empty() || link.support.back() < link.dof,
                   "dofs must be numbered in depth-first order");
      link.support.push_back(link.dof);
    }
  }

  std::set<std::pair<int, int>> excluded_links;
  for (const auto& [first, second] : model.self_collision_exclude) {
    const int a = model.FindLink(first);
    const int b = model.FindLink(second);
    VIGIL_DEMAND(a >= 0 && b >= 0, "excluded links must exist");
    excluded_links.insert(std::minmax(a, b));
  }

  model.self_collision_pairs.clear();
  for (int a = 0; a < model.num_spheres(); ++a) {
    for (int b = a + 1; b < model.num_spheres(); ++b) {
      const int link_a = model.spheres[a].link;
      const int link_b = model.spheres[b].link;
      const int body_a = model.links[link_a].body;
      const int body_b = model.links[link_b].body;
      if (body_a == body_b) continue;
      if (adjacent_bodies.count(std::minmax(body_a, body_b))) continue;
      if (excluded_links.count(std::minmax(link_a, link_b))) continue;
      model.self_collision_pairs.push_back(
          {a, b, model.spheres[a].radius + model.spheres[b].radius});
    }
  }
}

}  // namespace vigil::robot
