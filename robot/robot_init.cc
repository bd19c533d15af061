#include "robot/robot_init.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <ostream>
#include <random>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "robot/errors.h"
#include "robot/checks.h"
#include "robot/kinematics.h"

namespace vigil::robot {

namespace fs = std::filesystem;

namespace {

// Sphere pairs grouped by the link pair they join.
std::map<std::pair<int, int>, std::vector<SelfCollisionPair>> PairsByLinks(const Model& model) {
  std::map<std::pair<int, int>, std::vector<SelfCollisionPair>> out;
  for (const SelfCollisionPair& pair : model.self_collision_pairs) {
    out[std::minmax(model.spheres[pair.a].link, model.spheres[pair.b].link)].push_back(pair);
  }
  return out;
}

bool Touching(const Data& data, const std::vector<SelfCollisionPair>& pairs) {
  for (const SelfCollisionPair& pair : pairs) {
    if ((data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm() < pair.min_distance) return true;
  }
  return false;
}

// A random configuration within the limits; the planar base stays at the
// origin (it moves the whole robot, not one link against another) and
// unbounded revolute joints take a full turn.
Eigen::VectorXd RandomConfiguration(const Model& model, std::mt19937& rng) {
  Eigen::VectorXd q = model.home;
  for (int d = 0; d < model.num_dofs(); ++d) {
    if (model.links[model.dofs[d].link].is_virtual) continue;
    if (HasPlanarBase(model.base) && model.dofs[d].name == "base_yaw") continue;
    double lo = model.dofs[d].q_min, hi = model.dofs[d].q_max;
    if (!std::isfinite(lo) || !std::isfinite(hi)) {
      if (model.dofs[d].type == DofType::kPrismatic) continue;
      lo = -M_PI, hi = M_PI;
    }
    q[d] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

// Rounds a sphere to 10 µm so that the YAML stays readable, growing the
// radius by the rounding of the centre: the rounded sphere holds the fitted one.
Sphere Rounded(const Sphere& s) {
  Sphere r = s;
  r.p_LC = (s.p_LC * 1e5).array().round().matrix() / 1e5;
  r.radius = std::ceil((s.radius + (r.p_LC - s.p_LC).norm()) * 1e5) / 1e5;
  return r;
}

std::string Fixed(double value, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << value;
  return out.str();
}

// A number in plain decimal notation, trailing zeros dropped: "5e-05" is a
// string to YAML 1.1 readers (PyYAML), "0.00005" a number to all.
std::string Decimal(double value, int digits) {
  std::string text = Fixed(value, digits);
  if (text.find('.') != std::string::npos) {
    text.erase(text.find_last_not_of('0') + 1);
    if (text.back() == '.') text.pop_back();
  }
  return text == "-0" ? "0" : text;
}

}  // namespace

std::vector<LinkSphereReport> MeasureModelCoverage(const Model& model, double tolerance_m, int samples) {
  std::vector<LinkSphereReport> out;
  for (int l = 0; l < model.num_links(); ++l) {
    const Link& link = model.links[l];
    const TriangleSoup surface = LinkSurface(link);
    if (surface.cols() == 0) continue;
    std::vector<Sphere> spheres;
    for (const Sphere& s : model.spheres) {
      if (s.link == l) spheres.push_back(s);
    }
    LinkSphereReport report;
    report.link = l;
    report.from_visual = link.geometry_from_visual;
    report.triangles = surface.cols() / 3;
    report.num_spheres = static_cast<int>(spheres.size());
    report.coverage = MeasureCoverage(surface, spheres, tolerance_m, samples, 12345u + l);
    out.push_back(report);
  }
  return out;
}

RobotInit InitRobot(const RobotInitOptions& options) {
  UrdfRobotOptions urdf_options;
  urdf_options.end_effector = options.end_effector;
  urdf_options.base = options.base;
  urdf_options.packages = options.packages;
  urdf_options.visual_when_no_collision = true;
  RobotInit init;
  init.model = LoadUrdfRobot(options.urdf, urdf_options);
  Model& model = init.model;

  // Limits a URDF does not give.
  init.velocity_assumed.assign(model.num_dofs(), false);
  init.acceleration_assumed.assign(model.num_dofs(), true);
  for (int d = 0; d < model.num_dofs(); ++d) {
    Dof& dof = model.dofs[d];
    if (model.links[dof.link].is_virtual || (HasPlanarBase(model.base) && dof.name == "base_yaw")) {
      // The planar base: 1 m/s, 1 rad/s, 1 m/s², 1 rad/s², as Vigil's
      // default robot; a URDF never has them.
      dof.v_max = 1.0;
      dof.a_max = 1.0;
      init.velocity_assumed[d] = true;
      continue;
    }
    if (!std::isfinite(dof.v_max)) {
      dof.v_max = options.assumed_velocity;
      init.velocity_assumed[d] = true;
    }
    dof.a_max = options.acceleration_per_velocity * dof.v_max;
  }

  // The sphere model, link by link.
  model.spheres.clear();
  for (int l = 0; l < model.num_links(); ++l) {
    const TriangleSoup surface = LinkSurface(model.links[l]);
    if (surface.cols() == 0) continue;
    SphereFitOptions fit = options.fit;
    fit.seed = options.fit.seed + static_cast<std::uint32_t>(l);
    for (const Sphere& s : FitSpheres(surface, l, fit)) model.spheres.push_back(Rounded(s));
  }
  RequireWithinLimit(static_cast<double>(model.spheres.size()), Limits().spheres, "spheres", "spheres",
                     options.urdf.string());
  init.links = MeasureModelCoverage(model, options.tolerance_m, options.coverage_samples);

  // Self-collision exclusions: at home, then always touching when sampled.
  model.self_collision_exclude.clear();
  FinalizeModel(model);
  const auto pairs = PairsByLinks(model);
  Data data(model);
  ForwardKinematics(model, data, model.home);
  ComputeSphereCentres(model, data);
  std::set<std::pair<int, int>> excluded;
  for (const auto& [links, list] : pairs) {
    if (!Touching(data, list)) continue;
    excluded.insert(links);
    init.excluded_at_home.emplace_back(model.links[links.first].name, model.links[links.second].name);
  }
  std::map<std::pair<int, int>, int> touching;
  std::mt19937 rng(options.seed);
  for (int i = 0; i < options.configuration_samples; ++i) {
    ForwardKinematics(model, data, RandomConfiguration(model, rng));
    ComputeSphereCentres(model, data);
    for (const auto& [links, list] : pairs) {
      if (!excluded.count(links)) touching[links] += Touching(data, list);
    }
  }
  for (const auto& [links, count] : touching) {
    if (count < options.always_touching_fraction * options.configuration_samples) continue;
    excluded.insert(links);
    init.excluded_always_touching.emplace_back(model.links[links.first].name, model.links[links.second].name);
  }
  for (const auto& [a, b] : excluded) {
    model.self_collision_exclude.emplace_back(model.links[a].name, model.links[b].name);
  }
  FinalizeModel(model);
  return init;
}

void WriteRobotYaml(const RobotInit& init, const RobotInitOptions& options, const fs::path& yaml_dir,
                    std::ostream& stream) {
  const Model& model = init.model;
  const fs::path urdf = fs::absolute(options.urdf).lexically_normal();
  const fs::path relative = urdf.lexically_relative(fs::absolute(yaml_dir).lexically_normal());
  YAML::Emitter out;
  out.SetDoublePrecision(9);
  out << YAML::Comment("Written by `vigil robot init` from " + urdf.filename().string() +
                       ". Check every line marked ASSUMED before you trust it; "
                       "format: data/robots/README.md");
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << model.name;
  // Relative to the YAML where the two are near (they move together);
  // absolute where the path would climb out of more than two folders.
  int climbs = 0;
  for (const fs::path& part : relative) climbs += part == "..";
  out << YAML::Key << "urdf" << YAML::Value << (relative.empty() || climbs > 2 ? urdf : relative).string();
  out << YAML::Key << "end_effector" << YAML::Value << model.links[model.ee_link].name;
  out << YAML::Key << "base" << YAML::Value << std::string(ToString(model.base));
  if (!options.packages.empty()) {
    out << YAML::Key << "packages" << YAML::Value << YAML::BeginMap;
    for (const auto& [name, folder] : options.packages) {
      out << YAML::Key << name << YAML::Value << fs::absolute(folder).lexically_normal().string();
    }
    out << YAML::EndMap;
  }

  out << YAML::Key << "home" << YAML::Comment("zero, clamped into the limits") << YAML::Value
      << YAML::BeginMap;
  for (int d = 0; d < model.num_dofs(); ++d) {
    out << YAML::Key << model.dofs[d].name << YAML::Value << Decimal(model.home[d], 9);
  }
  out << YAML::EndMap;

  out << YAML::Key << "limits"
      << YAML::Comment("position and velocity from the URDF; ASSUMED: acceleration = " +
                       Fixed(options.acceleration_per_velocity, 2) +
                       " x velocity (full speed in " + Fixed(1.0 / options.acceleration_per_velocity, 2) +
                       " s), a cautious guess: replace with the maker's figures")
      << YAML::Value << YAML::BeginMap;
  for (int d = 0; d < model.num_dofs(); ++d) {
    const Dof& dof = model.dofs[d];
    out << YAML::Key << dof.name << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "velocity" << YAML::Value << Decimal(dof.v_max, 9);
    out << YAML::Key << "acceleration" << YAML::Value << Decimal(dof.a_max, 9);
    out << YAML::EndMap;
    if (init.velocity_assumed[d]) {
      const bool base = model.links[dof.link].is_virtual || dof.name == "base_yaw";
      out << YAML::Comment(base ? "ASSUMED: a planar base's limits are not in a URDF (Vigil's default base)"
                                : "ASSUMED: the URDF gives no velocity limit");
    }
  }
  out << YAML::EndMap;

  std::ostringstream rule;
  rule << "fitted to each link's collision meshes (visual where it has none): at most "
       << options.fit.max_spheres << " per link, each holding every vertex of its share of the "
       << "surface split to " << options.fit.max_edge_m * 1000 << " mm edges";
  out << YAML::Key << "spheres" << YAML::Comment(rule.str()) << YAML::Value << YAML::BeginMap;
  for (const LinkSphereReport& report : init.links) {
    std::ostringstream note;
    note << report.triangles << " triangles" << (report.from_visual ? " (visual)" : "") << "; "
         << Fixed(100 * report.coverage.inside, 2) << "% of " << report.coverage.samples
         << " surface points inside, " << Fixed(100 * report.coverage.within_tolerance, 2) << "% within "
         << options.tolerance_m * 1000 << " mm; spheres " << Fixed(report.coverage.union_volume_m3 * 1e3, 3)
         << " l, the mesh encloses " << Fixed(report.coverage.enclosed_volume_m3 * 1e3, 3) << " l";
    out << YAML::Key << model.links[report.link].name << YAML::Comment(note.str()) << YAML::Value
        << YAML::BeginSeq;
    for (const Sphere& s : model.spheres) {
      if (s.link != report.link) continue;
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "centre" << YAML::Value << YAML::Flow
          << YAML::BeginSeq << Decimal(s.p_LC.x(), 5) << Decimal(s.p_LC.y(), 5) << Decimal(s.p_LC.z(), 5)
          << YAML::EndSeq << YAML::Key << "radius" << YAML::Value << Decimal(s.radius, 5) << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;

  out << YAML::Key << "self_collision" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "exclude"
      << YAML::Comment("links on one body or joined by one joint are never paired; these: touching at home (" +
                       std::to_string(init.excluded_at_home.size()) + "), touching in >= " +
                       Fixed(100 * options.always_touching_fraction, 0) + "% of " +
                       std::to_string(options.configuration_samples) + " random configurations (" +
                       std::to_string(init.excluded_always_touching.size()) + ")")
      << YAML::Value << YAML::BeginSeq;
  for (const auto& [a, b] : model.self_collision_exclude) {
    out << YAML::Flow << YAML::BeginSeq << a << b << YAML::EndSeq;
  }
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::EndMap;
  if (!out.good()) throw InputError("robot init: cannot write the YAML: " + out.GetLastError());
  stream << out.c_str() << "\n";
}

}  // namespace vigil::robot
