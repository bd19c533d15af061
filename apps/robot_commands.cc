// `vigil robot check` and `vigil robot fk`.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "robot/errors.h"
#include "robot/kinematics.h"
#include "robot/loader.h"
#include "robot/robot_init.h"

namespace vigil::apps {

namespace {

using nlohmann::json;
using robot::Model;

// JSON has no infinity: unbounded limits are null.
json LimitToJson(double value) {
  return std::isfinite(value) ? json(value) : json(nullptr);
}

json PoseToJson(const Eigen::Vector3d& p, const Eigen::Quaterniond& quat) {
  return {{"p", {p.x(), p.y(), p.z()}},
          {"quat_wxyz", {quat.w(), quat.x(), quat.y(), quat.z()}}};
}

std::string FormatLimit(double value) {
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::ostringstream out;
  out << std::fixed << std::setprecision(4) << value;
  return out.str();
}

// Smallest d_R - d_R,min over the self-collision pairs at q (eqs. 14–16).
struct SelfCollisionCheck {
  int violations = 0;
  double min_clearance_m = std::numeric_limits<double>::infinity();
};

SelfCollisionCheck CheckSelfCollision(const Model& model, const Eigen::VectorXd& q) {
  robot::Data data(model);
  robot::ForwardKinematics(model, data, q);
  robot::ComputeSphereCentres(model, data);
  SelfCollisionCheck out;
  for (const robot::SelfCollisionPair& pair : model.self_collision_pairs) {
    const double clearance =
        (data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm() - pair.min_distance;
    out.min_clearance_m = std::min(out.min_clearance_m, clearance);
    out.violations += clearance <= 0.0;
  }
  return out;
}

// Per link: spheres, coverage of the surface and volumes (robot/sphere_fit.h).
json CoverageToJson(const Model& model, const std::vector<robot::LinkSphereReport>& links,
                    double tolerance_m) {
  json out = json::array();
  for (const robot::LinkSphereReport& r : links) {
    out.push_back({{"link", model.links[r.link].name},
                   {"from_visual", r.from_visual},
                   {"triangles", r.triangles},
                   {"spheres", r.num_spheres},
                   {"samples", r.coverage.samples},
                   {"inside", r.coverage.inside},
                   {"within_tolerance", r.coverage.within_tolerance},
                   {"tolerance_m", tolerance_m},
                   {"worst_outside_m", LimitToJson(r.coverage.worst_outside_m)},
                   {"sphere_volume_m3", r.coverage.union_volume_m3},
                   {"enclosed_volume_m3", r.coverage.enclosed_volume_m3}});
  }
  return out;
}

void PrintCoverage(const Model& model, const std::vector<robot::LinkSphereReport>& links,
                   double tolerance_m) {
  std::cout << "sphere coverage of each link's surface (random surface points; volumes in litres)\n"
            << "  " << std::left << std::setw(22) << "link" << std::right << std::setw(8) << "spheres"
            << std::setw(9) << "inside" << std::setw(8) << "<=" << std::setw(3) << tolerance_m * 1000
            << "mm" << std::setw(12) << "worst out" << std::setw(10) << "spheres" << std::setw(10) << "mesh"
            << std::setw(10) << "excess" << "\n";
  int spheres = 0;
  double inside = 0, within = 0, volume = 0, enclosed = 0;
  long samples = 0;
  for (const robot::LinkSphereReport& r : links) {
    const robot::SphereCoverage& c = r.coverage;
    std::cout << "  " << std::left << std::setw(22) << (model.links[r.link].name + (r.from_visual ? "*" : ""))
              << std::right << std::setw(8) << r.num_spheres << std::fixed << std::setprecision(2)
              << std::setw(8) << 100 * c.inside << "%" << std::setw(12) << 100 * c.within_tolerance << "%"
              << std::setw(9) << std::setprecision(1) << 1000 * std::min(c.worst_outside_m, 9.9999) << " mm"
              << std::setprecision(3) << std::setw(10) << 1e3 * c.union_volume_m3 << std::setw(10)
              << 1e3 * c.enclosed_volume_m3 << std::setw(10) << 1e3 * (c.union_volume_m3 - c.enclosed_volume_m3)
              << "\n";
    spheres += r.num_spheres;
    inside += c.inside * c.samples;
    within += c.within_tolerance * c.samples;
    samples += c.samples;
    volume += c.union_volume_m3;
    enclosed += c.enclosed_volume_m3;
  }
  if (samples == 0) return;
  std::cout << "  " << std::left << std::setw(22) << "all" << std::right << std::setw(8) << spheres
            << std::setprecision(2) << std::setw(8) << 100 * inside / samples << "%" << std::setw(12)
            << 100 * within / samples << "%" << std::setw(12) << "" << std::setprecision(3) << std::setw(10)
            << 1e3 * volume << std::setw(10) << 1e3 * enclosed << std::setw(10) << 1e3 * (volume - enclosed)
            << "\n  (* visual geometry: the link has no collision element; excess = sphere union minus the "
               "volume the mesh encloses)\n";
  std::cout.unsetf(std::ios::floatfield);
}

struct CheckArgs {
  std::string robot = DefaultRobotPath();
  bool json = false;
  bool skip_meshes = false;
};

void RunCheck(const CheckArgs& args) {
  robot::RobotLoadOptions options;
  options.load_meshes = !args.skip_meshes;
  const Model model = robot::LoadRobot(args.robot, options);

  int num_meshes = 0;
  long num_triangles = 0;
  int num_primitives = 0;
  for (const robot::Link& link : model.links) {
    num_meshes += static_cast<int>(link.meshes.size());
    num_primitives += static_cast<int>(link.primitives.size());
    for (const robot::CollisionMesh& mesh : link.meshes) num_triangles += mesh.triangles.cols();
  }
  const SelfCollisionCheck home = CheckSelfCollision(model, model.home);
  constexpr double kTolerance = 0.005;
  const std::vector<robot::LinkSphereReport> coverage =
      args.skip_meshes ? std::vector<robot::LinkSphereReport>() : robot::MeasureModelCoverage(model, kTolerance);

  if (args.json) {
    json joints = json::array();
    for (const robot::Dof& dof : model.dofs) {
      joints.push_back({{"name", dof.name},
                        {"type", dof.type == robot::DofType::kRevolute ? "revolute" : "prismatic"},
                        {"lower", LimitToJson(dof.q_min)},
                        {"upper", LimitToJson(dof.q_max)},
                        {"velocity", LimitToJson(dof.v_max)},
                        {"acceleration", LimitToJson(dof.a_max)}});
    }
    json held = json::array();
    for (const robot::HeldJoint& joint : model.held_joints) {
      held.push_back({{"name", joint.name},
                      {"value", joint.value},
                      {"mimic_of", joint.mimic_of.empty() ? json(nullptr) : json(joint.mimic_of)}});
    }
    const json out = {
        {"robot", model.name},
        {"file", args.robot},
        {"base", robot::ToString(model.base)},
        {"dof", model.num_dofs()},
        {"end_effector", model.links[model.ee_link].name},
        {"joints", joints},
        {"held_joints", held},
        {"links", model.num_urdf_links()},
        {"meshes", num_meshes},
        {"triangles", num_triangles},
        {"primitives", num_primitives},
        {"spheres", model.num_spheres()},
        {"self_collision_pairs", model.self_collision_pairs.size()},
        {"self_collision_excluded_link_pairs", model.self_collision_exclude.size()},
        {"home", std::vector<double>(model.home.data(), model.home.data() + model.home.size())},
        {"sphere_coverage", CoverageToJson(model, coverage, kTolerance)},
        {"home_self_collision",
         {{"violations", home.violations},
          {"min_clearance_m", LimitToJson(home.min_clearance_m)}}}};
    std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    return;
  }

  std::cout << "robot          " << model.name << "  (" << args.robot << ")\n"
            << "base           " << robot::ToString(model.base) << "\n"
            << "dof            " << model.num_dofs() << "\n"
            << "end effector   " << model.links[model.ee_link].name << "\n"
            << "joints\n";
  std::cout << "  " << std::left << std::setw(4) << "#" << std::setw(16) << "name"
            << std::setw(11) << "type" << std::right << std::setw(10) << "lower"
            << std::setw(10) << "upper" << std::setw(10) << "v_max" << std::setw(10)
            << "a_max" << std::setw(10) << "home" << "\n";
  for (int d = 0; d < model.num_dofs(); ++d) {
    const robot::Dof& dof = model.dofs[d];
    std::cout << "  " << std::left << std::setw(4) << d << std::setw(16) << dof.name
              << std::setw(11)
              << (dof.type == robot::DofType::kRevolute ? "revolute" : "prismatic")
              << std::right << std::setw(10) << FormatLimit(dof.q_min) << std::setw(10)
              << FormatLimit(dof.q_max) << std::setw(10) << FormatLimit(dof.v_max)
              << std::setw(10) << FormatLimit(dof.a_max) << std::setw(10)
              << FormatLimit(model.home[d]) << "\n";
  }
  std::cout << "  (rad, rad/s, rad/s² for revolute joints; m, m/s, m/s² for prismatic)\n";
  if (!model.held_joints.empty()) {
    std::cout << "held joints    (off the end-effector's path, or mimic; not dofs)\n";
    for (const robot::HeldJoint& joint : model.held_joints) {
      std::cout << "  " << std::left << std::setw(20) << joint.name << std::right << " at "
                << FormatLimit(joint.value)
                << (joint.mimic_of.empty() ? "" : "  (mimic of " + joint.mimic_of + ")") << "\n";
    }
  }
  std::cout
            << "links          " << model.num_urdf_links() << "\n"
            << "meshes         " << num_meshes << " (" << num_triangles << " triangles"
            << (args.skip_meshes ? ", skipped" : "") << ")\n"
            << "spheres        " << model.num_spheres() << "\n"
            << "self-collision " << model.self_collision_pairs.size() << " sphere pairs ("
            << model.self_collision_exclude.size() << " link pairs excluded by config)\n"
            << "home           " << home.violations << " self-collision violations, "
            << "min clearance " << FormatLimit(home.min_clearance_m) << " m\n";
  if (!coverage.empty()) PrintCoverage(model, coverage, kTolerance);
}


struct InitArgs {
  std::string urdf;
  std::string ee;
  std::string base = "fixed";
  std::string out;
  std::vector<std::string> packages;
  int max_spheres = 8;
  double max_edge_mm = 20;
  double volume_slack = 0.1;
  bool json = false;
};

void RunInit(const InitArgs& args) {
  robot::RobotInitOptions options;
  options.urdf = args.urdf;
  options.end_effector = args.ee;
  options.base = args.base == "omni"           ? robot::BaseType::kOmni
                 : args.base == "differential" ? robot::BaseType::kDifferential
                                               : robot::BaseType::kFixed;
  for (const std::string& entry : args.packages) {
    const size_t eq = entry.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw InputError("--package: expected NAME=FOLDER, got '" + entry + "'");
    }
    options.packages[entry.substr(0, eq)] = entry.substr(eq + 1);
  }
  options.fit.max_spheres = args.max_spheres;
  options.fit.max_edge_m = args.max_edge_mm / 1000;
  options.fit.volume_slack = args.volume_slack;
  const robot::RobotInit init = robot::InitRobot(options);
  const std::filesystem::path out =
      args.out.empty() ? std::filesystem::path(init.model.name + ".yaml") : std::filesystem::path(args.out);
  {
    if (out.has_parent_path()) {
      std::error_code error;
      std::filesystem::create_directories(out.parent_path(), error);
    }
    std::ofstream file(out);
    if (!file) throw InputError(out.string() + ": cannot write the robot YAML");
    robot::WriteRobotYaml(init, options, out.has_parent_path() ? out.parent_path() : ".", file);
    if (!file) throw InputError(out.string() + ": cannot write the robot YAML");
  }
  // What was written must load as it is.
  const Model written = robot::LoadRobot(out);
  if (args.json) {
    std::cout << json({{"out", out.string()},
                       {"dof", written.num_dofs()},
                       {"spheres", written.num_spheres()},
                       {"self_collision_pairs", written.self_collision_pairs.size()},
                       {"excluded_at_home", init.excluded_at_home},
                       {"excluded_always_touching", init.excluded_always_touching},
                       {"links", CoverageToJson(written, init.links, options.tolerance_m)}})
                     .dump(2, ' ', false, nlohmann::json::error_handler_t::replace)
              << "\n";
    return;
  }
  std::cout << "wrote " << out.string() << ": " << written.num_dofs() << " dofs, " << written.num_spheres()
            << " spheres, " << written.self_collision_pairs.size() << " self-collision sphere pairs ("
            << init.excluded_at_home.size() << " link pairs excluded as touching at home, "
            << init.excluded_always_touching.size() << " as touching in >= "
            << 100 * options.always_touching_fraction << "% of " << options.configuration_samples
            << " random configurations)\n";
  PrintCoverage(written, init.links, options.tolerance_m);
  std::cout << "acceleration limits are ASSUMED (" << options.acceleration_per_velocity
            << " x velocity): edit them in " << out.string() << "\n";
}

struct FkArgs {
  std::string robot;
  std::string urdf;
  std::string ee;
  std::string base = "fixed";
  std::string q;
  bool json = false;
  bool base_given = false;
};

void RunFk(const FkArgs& args) {
  Model model;
  if (!args.urdf.empty()) {
    if (!args.robot.empty()) {
      throw InputError("--urdf: give either a robot YAML or --urdf, not both");
    }
    if (args.ee.empty()) throw InputError("--ee: required with --urdf");
    robot::UrdfRobotOptions options;
    options.end_effector = args.ee;
    options.base = args.base == "omni"           ? robot::BaseType::kOmni
                   : args.base == "differential" ? robot::BaseType::kDifferential
                                                 : robot::BaseType::kFixed;
    options.load_meshes = false;  // FK needs none
    model = robot::LoadUrdfRobot(args.urdf, options);
  } else {
    if (!args.ee.empty() || args.base_given) {
      throw InputError(std::string(args.ee.empty() ? "--base" : "--ee") +
                       ": only with --urdf; a robot YAML names its own");
    }
    robot::RobotLoadOptions options;
    options.load_meshes = false;
    model = robot::LoadRobot(args.robot.empty() ? DefaultRobotPath() : args.robot, options);
  }
  const Eigen::VectorXd q = args.q.empty() ? model.home : ParseNumberList(args.q, "--q");
  robot::CheckConfiguration(model, q, "--q");

  robot::Data data(model);
  robot::ForwardKinematics(model, data, q);
  const robot::Pose ee = robot::EndEffectorPose(model, data);
  if (args.json) {
    json links = json::object();
    for (int l = 0; l < model.num_links(); ++l) {
      if (model.links[l].is_virtual) continue;
      links[model.links[l].name] = PoseToJson(data.p_WL[l], data.quat_WL[l]);
    }
    std::cout << json({{"ee", PoseToJson(ee.p, ee.quat)}, {"links", links}}).dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    return;
  }
  std::cout << std::fixed << std::setprecision(6);
  const auto print = [](const std::string& name, const Eigen::Vector3d& p,
                        const Eigen::Quaterniond& quat) {
    std::cout << std::left << std::setw(24) << name << std::right << " p = [" << std::setw(10)
              << p.x() << " " << std::setw(10) << p.y() << " " << std::setw(10) << p.z()
              << "]  quat_wxyz = [" << std::setw(9) << quat.w() << " " << std::setw(9)
              << quat.x() << " " << std::setw(9) << quat.y() << " " << std::setw(9)
              << quat.z() << "]\n";
  };
  for (int l = 0; l < model.num_links(); ++l) {
    if (!model.links[l].is_virtual) print(model.links[l].name, data.p_WL[l], data.quat_WL[l]);
  }
  print("end effector (" + model.links[model.ee_link].name + ")", ee.p, ee.quat);
}

}  // namespace

void RegisterRobotCommands(CLI::App& app) {
  CLI::App* robot = app.add_subcommand("robot", "Inspect a robot model");
  robot->require_subcommand(1);

  auto check_args = std::make_shared<CheckArgs>();
  CLI::App* check = robot->add_subcommand(
      "check", "Load a robot YAML and print its joints, limits, links, spheres and "
               "self-collision pairs");
  check->add_option("robot", check_args->robot, "Robot YAML (default: the embedded robot)");
  check->add_flag("--json", check_args->json, "Print JSON");
  check->add_flag("--skip-meshes", check_args->skip_meshes, "Do not load collision meshes");
  check->callback([check_args] { RunCheck(*check_args); });

  auto init_args = std::make_shared<InitArgs>();
  CLI::App* init = robot->add_subcommand(
      "init", "Write a robot YAML to start from, for a URDF: its limits, a sphere model fitted to "
              "its meshes, self-collision exclusions, and the coverage achieved");
  init->add_option("urdf", init_args->urdf, "The robot's URDF")->required();
  init->add_option("--ee", init_args->ee, "End-effector link")->required();
  init->add_option("--base", init_args->base, "Base type: fixed (default), omni or differential")
      ->check(CLI::IsMember({"fixed", "omni", "differential"}));
  init->add_option("--out", init_args->out, "The YAML to write (default: <robot name>.yaml)");
  init->add_option("--package", init_args->packages, "NAME=FOLDER for package://NAME/ mesh paths (repeatable)");
  init->add_option("--max-spheres", init_args->max_spheres, "Most spheres per link (default 8)")
      ->check(CLI::Range(1, 64));
  init->add_option("--max-edge-mm", init_args->max_edge_mm,
                   "Triangles are split to edges this short before fitting (default 20)")
      ->check(CLI::Range(1.0, 1000.0));
  init->add_option("--volume-slack", init_args->volume_slack,
                   "Per link, the fewest spheres whose volume is within this fraction of the "
                   "smallest found (default 0.1)")
      ->check(CLI::Range(0.0, 10.0));
  init->add_flag("--json", init_args->json, "Print JSON");
  init->callback([init_args] { RunInit(*init_args); });

  auto fk_args = std::make_shared<FkArgs>();
  CLI::App* fk = robot->add_subcommand(
      "fk", "Print every link pose and the end-effector pose (world frame) at q");
  fk->add_option("robot", fk_args->robot, "Robot YAML (default: the embedded robot)");
  fk->add_option("--urdf", fk_args->urdf, "Use a bare URDF instead of a robot YAML");
  fk->add_option("--ee", fk_args->ee, "End-effector link (with --urdf)");
  fk->add_option("--base", fk_args->base, "Base type (with --urdf)")
      ->check(CLI::IsMember({"fixed", "omni", "differential"}));
  fk->add_option("--q", fk_args->q,
                 "Joint values q1,...,qn [rad or m]; omni: x,y,yaw first (default: home)");
  fk->add_flag("--json", fk_args->json, "Print JSON");
  fk->callback([fk, fk_args] {
    fk_args->base_given = fk->count("--base") > 0;
    RunFk(*fk_args);
  });
}

}  // namespace vigil::apps
