#include "pipeline/sim.h"

#include <algorithm>
#include <cctype>
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <random>

#include <nlohmann/json.hpp>

#include "perception/sensor_yaml.h"
#include "perception/simulator.h"
#include "pipeline/pipeline.h"
#include "pipeline/report.h"
#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/loader.h"
#include "robot/yaml_reader.h"

namespace vigil::pipeline {

namespace {

using Pose7 = Eigen::Matrix<double, 7, 1>;

double SegmentPointDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Distance from p to the object's surface (negative inside for boxes,
// spheres and capsules); +inf for planes and meshes.
double ObjectDistance(const perception::WorldObject& o, double t_s, const Eigen::Vector3d& p) {
  using Kind = perception::WorldObject::Kind;
  switch (o.kind) {
    case Kind::kPlane:
    case Kind::kMesh:
      return std::numeric_limits<double>::infinity();
    case Kind::kBox: {
      const Eigen::Vector3d local = o.X_WO.inverse() * p;
      const Eigen::Vector3d half = 0.5 * o.size;
      const Eigen::Vector3d q = local.cwiseAbs() - half;
      const double outside = q.cwiseMax(0.0).norm();
      return outside > 0 ? outside : q.maxCoeff();
    }
    case Kind::kSphere:
      return (p - o.X_WO.translation()).norm() - o.size.x();
    case Kind::kCapsule:
      return SegmentPointDistance(o.capsule.p0, o.capsule.p1, p) - o.capsule.radius;
    case Kind::kHuman: {
      double d = std::numeric_limits<double>::infinity();
      for (const perception::Capsule& c : o.human.CapsulesAt(t_s)) {
        d = std::min(d, SegmentPointDistance(c.p0, c.p1, p) - c.radius);
      }
      return d;
    }
  }
  return std::numeric_limits<double>::infinity();
}

template <typename T>
std::array<double, 3> Stats(std::vector<T> v) {
  if (v.empty()) return {0, 0, 0};
  std::sort(v.begin(), v.end());
  const auto rank = [&](double p) { return v[std::min(v.size() - 1, size_t(std::ceil(p * v.size())) - 1)]; };
  return {double(rank(0.5)), double(rank(0.99)), double(v.back())};
}

// metrics.csv's "link:sphere>object" of the closest pair; empty when nothing is near.
std::string ClosestLabel(const robot::Model& model, const perception::World& world, const TrueClosest& c) {
  if (c.sphere < 0) return "";
  return model.links[model.spheres[c.sphere].link].name + ":" + std::to_string(c.sphere) + ">" +
         world.objects[c.object].name;
}

}  // namespace

TrueClosest TrueClosestPair(const robot::Model& model, const robot::Data& data, const perception::World& world,
                            double t_s) {
  TrueClosest closest;
  for (int o = 0; o < static_cast<int>(world.objects.size()); ++o) {
    for (int s = 0; s < model.num_spheres(); ++s) {
      const double d = ObjectDistance(world.objects[o], t_s, data.p_WS.col(s)) - model.spheres[s].radius;
      if (d < closest.distance_m) closest = {d, s, o};
    }
  }
  return closest;
}

double TrueMinimumDistance(const robot::Model& model, const robot::Data& data, const perception::World& world,
                           double t_s) {
  return TrueClosestPair(model, data, world, t_s).distance_m;
}

Pose7 Scenario::Reference(const Pose7& y0, double t_s) const {
  Pose7 y = y0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  if (!reference.empty()) {
    if (t_s <= reference.front().t_s) {
      offset = reference.front().offset_m;
    } else if (t_s >= reference.back().t_s) {
      offset = reference.back().offset_m;
    } else {
      for (size_t i = 1; i < reference.size(); ++i) {
        if (t_s <= reference[i].t_s) {
          const double a = (t_s - reference[i - 1].t_s) / (reference[i].t_s - reference[i - 1].t_s);
          offset = (1 - a) * reference[i - 1].offset_m + a * reference[i].offset_m;
          break;
        }
      }
    }
  }
  offset += wave_amplitude_m * std::sin(2 * M_PI * t_s / wave_period_s);
  y.head<3>() += offset;
  return y;
}

namespace {

void ReadReference(const YamlReader& yaml, const YAML::Node& ref, Scenario& s) {
  yaml.CheckKeys(ref, "reference", {"waypoints", "wave"});
  if (const YAML::Node w = ref["waypoints"]) {
    if (!w.IsSequence() || w.size() == 0) yaml.Fail(w, "waypoints", "expected a list of {t, offset}");
    for (const YAML::Node& p : w) {
      yaml.CheckKeys(p, "waypoint", {"t", "offset"});
      ReferenceWaypoint wp{yaml.Number(yaml.Required(p, "t"), "t"), yaml.Vector3(yaml.Required(p, "offset"), "offset")};
      if (!s.reference.empty() && wp.t_s <= s.reference.back().t_s) {
        yaml.Fail(p, "t", "waypoint times must increase");
      }
      s.reference.push_back(wp);
    }
  }
  if (const YAML::Node wave = ref["wave"]) {
    yaml.CheckKeys(wave, "wave", {"amplitude", "period"});
    s.wave_amplitude_m = yaml.Vector3(yaml.Required(wave, "amplitude"), "amplitude");
    s.wave_period_s = yaml.Positive(yaml.Required(wave, "period"), "period");
  }
}

}  // namespace

Scenario LoadReference(const std::filesystem::path& file) {
  const YamlReader yaml(file);
  const YAML::Node root = yaml.Load();
  Scenario s;
  s.file = file;
  ReadReference(yaml, root, s);
  if (s.reference.empty()) yaml.Fail(root, "waypoints", "a reference needs waypoints");
  return s;
}

Scenario LoadScenario(const std::filesystem::path& file) {
  const YamlReader yaml(file);
  const YAML::Node root = yaml.Load();
  yaml.CheckKeys(root, "scenario", {"name", "robot", "rig", "world", "controller", "duration", "seed", "noise",
                                    "resolution", "floor_clearance", "reference", "random", "obstacle_selection",
                                    "obstacle_spheres"});
  Scenario s;
  s.file = file;
  s.name = root["name"] ? yaml.String(root["name"], "name") : file.stem().string();
  s.robot = yaml.Path(yaml.String(yaml.Required(root, "robot"), "robot"));
  s.rig = yaml.Path(yaml.String(yaml.Required(root, "rig"), "rig"));
  s.controller = yaml.Path(yaml.String(yaml.Required(root, "controller"), "controller"));
  if (root["world"]) s.world = yaml.Path(yaml.String(root["world"], "world"));
  if (root["duration"]) s.duration_s = yaml.NumberIn(root["duration"], 0.001, 86400.0, "duration");
  if (root["seed"]) s.seed = static_cast<std::uint64_t>(yaml.Integer(root["seed"], "seed"));
  if (root["noise"]) s.noise = yaml.Bool(root["noise"], "noise");
  // A cell finer than 1 cm or coarser than 1 m, or a grid starting more than
  // 1 m from the floor, leaves the monitoring blind or out of memory.
  if (root["resolution"]) s.resolution_m = yaml.NumberIn(root["resolution"], 0.01, 1.0, "resolution");
  if (root["floor_clearance"]) {
    s.floor_clearance_m = yaml.NumberIn(root["floor_clearance"], -1.0, 1.0, "floor_clearance");
  }
  if (const YAML::Node ref = root["reference"]) ReadReference(yaml, ref, s);
  if (const YAML::Node r = root["random"]) {
    yaml.CheckKeys(r, "random", {"boxes", "person"});
    s.random.enabled = true;
    if (r["boxes"]) {
      s.random.boxes = yaml.IntegerIn(r["boxes"], 0, static_cast<int>(std::min<std::int64_t>(Limits().world_objects, 1 << 30)),
                                      "random.boxes");
    }
    if (r["person"]) s.random.person = yaml.Bool(r["person"], "person");
  }
  if (root["obstacle_selection"]) {
    s.obstacle_selection = yaml.String(root["obstacle_selection"], "obstacle_selection");
    try {
      control::ParseObstacleSelection(s.obstacle_selection);
    } catch (const InputError&) {
      yaml.Fail(root["obstacle_selection"], "obstacle_selection", "expected case1, case2, case3 or case4");
    }
  }
  if (root["obstacle_spheres"]) {
    s.obstacle_spheres = yaml.String(root["obstacle_spheres"], "obstacle_spheres");
    if (s.obstacle_spheres != "arrival" && s.obstacle_spheres != "evidence") {
      yaml.Fail(root["obstacle_spheres"], "obstacle_spheres", "expected arrival or evidence");
    }
  }
  if (s.world.empty() && !s.random.enabled) yaml.Fail(root, "world", "give a world file or a random: block");
  return s;
}

perception::World RandomWorld(const Scenario& scenario, const Eigen::Vector3d& ee_home, int run) {
  std::mt19937_64 rng(scenario.seed + static_cast<std::uint64_t>(run) * 7919);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  perception::World world;
  perception::WorldObject floor;
  floor.name = "floor";
  floor.kind = perception::WorldObject::Kind::kPlane;
  world.objects.push_back(floor);
  // Boxes on either side of the path the reference takes, at least 0.85 m
  // from its centre line (the platform is 1.13 m wide).
  const Eigen::Vector3d end = scenario.Reference(Pose7::Zero(), scenario.duration_s).head<3>();
  for (int b = 0; b < scenario.random.boxes; ++b) {
    perception::WorldObject box;
    box.name = "box" + std::to_string(b);
    box.kind = perception::WorldObject::Kind::kBox;
    box.size = Eigen::Vector3d(0.2 + 0.5 * u(rng), 0.2 + 0.4 * u(rng), 0.3 + 1.2 * u(rng));
    const double along = -0.5 + (end.x() + 1.5) * u(rng);
    const double side = (u(rng) < 0.5 ? -1.0 : 1.0) * (0.85 + 0.5 * box.size.y() + 0.8 * u(rng));
    box.X_WO = Eigen::Translation3d(along, ee_home.y() + side, 0.5 * box.size.z()) *
               Eigen::AngleAxisd(0.3 * (u(rng) - 0.5), Eigen::Vector3d::UnitZ());
    world.objects.push_back(box);
  }
  if (scenario.random.person) {
    perception::WorldObject person;
    person.name = "person";
    person.kind = perception::WorldObject::Kind::kHuman;
    const double x = 0.5 + (end.x() + 1.0) * u(rng);
    const double side = u(rng) < 0.5 ? -1.0 : 1.0;
    const double t0 = scenario.duration_s * 0.5 * u(rng);
    // Walks up from 3 m to 1.2 m beside the path, waits, walks off.
    person.human.path = {{t0, Eigen::Vector2d(x, side * 3.0)},
                         {t0 + 3.0, Eigen::Vector2d(x, side * 1.2)},
                         {t0 + 5.0, Eigen::Vector2d(x, side * 1.2)},
                         {t0 + 8.0, Eigen::Vector2d(x + 1.0, side * 3.0)}};
    world.objects.push_back(person);
  }
  return world;
}

namespace {

// A shield reason with its numbers replaced by '#', so that steps refused
// for the same kind of reason count together.
std::string ReasonKey(const std::string& reason) {
  std::string key;
  for (size_t i = 0; i < reason.size(); ++i) {
    const char c = reason[i];
    const bool number = std::isdigit(static_cast<unsigned char>(c)) ||
                        ((c == '.' || c == '-' || c == 'e') && i + 1 < reason.size() &&
                         std::isdigit(static_cast<unsigned char>(reason[i + 1])) && !key.empty() && key.back() == '#');
    if (number) {
      if (key.empty() || key.back() != '#') key += '#';
    } else {
      key += c;
    }
  }
  return key;
}

}  // namespace

std::vector<SimSummary> RunSimulation(const Scenario& scenario, const SimOptions& options) {
  const robot::Model model = robot::LoadRobot(scenario.robot);
  const perception::SensorRig rig = perception::LoadSensorRig(scenario.rig, model);
  control::ControllerConfig config = control::LoadControllerConfig(
      options.controller_override.empty() ? scenario.controller : std::filesystem::path(options.controller_override));
  if (!scenario.obstacle_selection.empty()) {
    config.nmpc.selection = control::ParseObstacleSelection(scenario.obstacle_selection);
  }
  if (options.adjust_controller) options.adjust_controller(config);
  RequireOutputFolder(options.out, "--out");
  std::ofstream csv(options.out / "metrics.csv");
  if (!csv) throw InputError(options.out.string() + ": cannot write metrics.csv");
  csv << std::setprecision(6);

  robot::Data data(model);
  robot::ForwardKinematics(model, data, model.home);
  const Pose7 y0 = robot::EndEffectorPoseVector(model, data);
  const perception::World file_world =
      scenario.random.enabled ? perception::World{} : perception::LoadWorld(scenario.world);
  const int runs = scenario.random.enabled ? std::max(1, options.runs) : 1;
  std::vector<SimSummary> summaries;
  bool header = false;
  for (int i = 0; i < runs; ++i) {
    const int run = (scenario.random.enabled ? options.first_run : 0) + i;
    perception::World world = scenario.random.enabled ? RandomWorld(scenario, y0.head<3>(), run) : file_world;
    if (scenario.remove_people) {
      std::erase_if(world.objects, [](const perception::WorldObject& o) { return o.animated(); });
    }
    PipelineOptions pipeline_options;
    pipeline_options.monitor.resolution_m = scenario.resolution_m;
    pipeline_options.monitor.floor_z_m = scenario.floor_clearance_m;
    pipeline_options.monitor.fusion.spheres =
        scenario.obstacle_spheres == "arrival" ? fusion::ObstacleSpheres::kArrival : fusion::ObstacleSpheres::kEvidence;
    pipeline_options.overlap = options.overlap;
    Pipeline pipeline(model, rig, config, pipeline_options);
    perception::WorldScene scene(pipeline.device(), world);
    perception::SimulationOptions sim;
    sim.noise = scenario.noise;
    sim.seed = scenario.seed + run;
    const double Ts = pipeline.Ts();
    const double whole_steps = std::round(scenario.duration_s / Ts);
    if (!(whole_steps >= 1)) {
      throw InputError(scenario.file.string() + ": duration: " + FormatNumber(scenario.duration_s) +
                       " s is shorter than one control step (Ts = " + FormatNumber(Ts) + " s)");
    }
    RequireWithinLimit(whole_steps, Limits().sim_steps, "sim_steps", "control steps",
                       scenario.file.string() + ": duration / Ts");
    int steps = static_cast<int>(whole_steps);
    if (options.max_steps >= 0) steps = std::min(steps, options.max_steps);
    Eigen::VectorXd q = model.home, v = Eigen::VectorXd::Zero(model.num_dofs());
    SimSummary summary;
    summary.scenario = scenario.name;
    summary.controller = config.type;
    summary.run = run;
    summary.obstacle_spheres = scenario.obstacle_spheres;
    summary.min_distance_m = std::numeric_limits<double>::infinity();
    summary.min_failsafe_distance_m = std::numeric_limits<double>::infinity();
    int still_steps = 0;  // the current stretch of a moving reference and a robot at rest
    const int one_second = static_cast<int>(std::ceil(1.0 / Ts - 1e-9));
    robot::Data failsafe_data(model);
    std::vector<std::vector<double>> stage_ms;
    std::vector<std::string> stage_names;
    ReportData report;
    report.title = "Vigil: " + scenario.name + " (" + config.type + ")";
    for (int step = 0; step < steps; ++step) {
      const double t = step * Ts;
      scene.SetTime(t + options.world_time_offset_s);
      robot::ForwardKinematics(model, data, q);
      pipeline.robot_scene().Update(data);
      std::vector<perception::DepthFrame> frames;
      for (int s = 0; s < static_cast<int>(rig.sensors.size()); ++s) {
        frames.push_back(perception::SimulateFrame(rig, s, perception::SensorPose(rig.sensors[s], data), scene,
                                                   pipeline.robot_scene(), t, step, sim)
                             .frame);
      }
      std::vector<Pose7> y_ref;
      for (int k = 1; k <= pipeline.horizon(); ++k) y_ref.push_back(scenario.Reference(y0, t + k * Ts));
      const StepOutput& out = pipeline.Step(frames, q, v, t, y_ref);
      v = out.command.v;
      q += Ts * v;
      // Judge the new state at t + Ts against the true world.
      robot::ForwardKinematics(model, data, q);
      robot::ComputeSphereCentres(model, data);
      const Pose7 y = robot::EndEffectorPoseVector(model, data);
      const Pose7 target = scenario.Reference(y0, t + Ts);
      const double position_error = (y.head<3>() - target.head<3>()).norm();
      const double dot = std::clamp(y.tail<4>().dot(target.tail<4>()), -1.0, 1.0);
      const double orientation_error = std::acos(std::clamp(2 * dot * dot - 1, -1.0, 1.0)) * 180.0 / M_PI;
      const TrueClosest closest = TrueClosestPair(model, data, world, t + Ts + options.world_time_offset_s);
      const double distance = closest.distance_m;
      summary.max_position_error_m = std::max(summary.max_position_error_m, position_error);
      summary.mean_position_error_m += position_error;
      summary.max_orientation_error_deg = std::max(summary.max_orientation_error_deg, orientation_error);
      summary.mean_orientation_error_deg += orientation_error;
      summary.min_distance_m = std::min(summary.min_distance_m, distance);
      summary.collisions += distance < 0;
      summary.fallbacks += out.command.is_fallback();
      summary.failsafe_steps += out.command.is_failsafe();
      summary.unverified_steps += !out.command.shield.verified;
      summary.blocked_steps += out.progress.blocked;
      if (out.command.is_failsafe()) ++summary.failsafe_reasons[ReasonKey(out.command.shield.reason)];
      // Stuck: the reference moves (> 1 mm this step) and the robot is at rest.
      const bool reference_moves = (target.head<3>() - scenario.Reference(y0, t).head<3>()).norm() > 1e-3;
      if (reference_moves && v.cwiseAbs().maxCoeff() < 1e-3) {
        // The whole stretch counts once it is longer than 1 s.
        if (++still_steps > one_second) {
          const int added = still_steps == one_second + 1 ? still_steps : 1;
          summary.stuck_steps += added;
          if (!out.progress.blocked) summary.unreported_stuck_steps += added;
        }
      } else {
        still_steps = 0;
      }
      // The failsafe the shield now holds, against the true world at the
      // times it would run (truth for the invariant, not the map).
      {
        Eigen::VectorXd q_f = q;
        double worst = std::numeric_limits<double>::infinity();
        const auto& failsafe = pipeline.shield().failsafe();
        for (size_t j = 0; j < failsafe.size(); ++j) {
          q_f += Ts * failsafe[j];
          robot::ForwardKinematics(model, failsafe_data, q_f);
          robot::ComputeSphereCentres(model, failsafe_data);
          worst = std::min(worst, TrueMinimumDistance(model, failsafe_data, world,
                                                      t + Ts * (j + 2) + options.world_time_offset_s));
        }
        summary.min_failsafe_distance_m = std::min(summary.min_failsafe_distance_m, worst);
        summary.failsafe_collisions += worst < 0;
      }
      for (const int s : out.monitor.map.blinded_sensors) ++summary.blinded_steps[rig.sensors[s].name];
      for (const int s : out.monitor.map.stale_sensors) ++summary.stale_steps[rig.sensors[s].name];
      summary.base_path.emplace_back(q[0], q[1]);
      ++summary.steps;
      const auto named = out.timings.Named();
      if (stage_names.empty()) {
        for (const auto& [name, ms] : named) stage_names.push_back(name);
        stage_ms.resize(named.size());
      }
      for (size_t i = 0; i < named.size(); ++i) stage_ms[i].push_back(named[i].second);
      if (!header) {
        csv << "run,t,position_error_m,orientation_error_deg,min_distance_m,closest,source,proposal,verified,"
               "blocked,solver_status,iterations,"
               "obstacle_spheres,base_x,base_y,base_yaw";
        for (const std::string& name : stage_names) csv << ',' << name << "_ms";
        csv << '\n';
        header = true;
      }
      csv << run << ',' << t + Ts << ',' << position_error << ',' << orientation_error << ',' << distance << ','
          << ClosestLabel(model, world, closest) << ',' << safety::ToString(out.command.shield.source) << ','
          << control::ToString(out.command.proposal) << ',' << out.command.shield.verified << ','
          << out.progress.blocked << ','
          << out.command.status << ',' << out.command.iterations << ',' << out.monitor.obstacle_spheres().size() << ','
          << q[0] << ',' << q[1] << ',' << q[2];
      for (const auto& [name, ms] : named) csv << ',' << ms;
      csv << '\n';
      if (i == 0) {
        const auto ms_of = [&](const char* stage) {
          for (const auto& [name, ms] : named) {
            if (name == stage) return ms;
          }
          return 0.0;
        };
        report.steps.push_back({t + Ts, position_error, orientation_error, distance, ms_of("total"), ms_of("control"),
                                ms_of("monitoring"), q[0], q[1]});
        if (step % options.report_frame_every == 0) report.frames.push_back(MakeReportFrame(model, data, out.monitor, t + Ts));
      }
      if (options.progress && (step % 10 == 0 || step + 1 == steps)) {
        std::cerr << "\r" << scenario.name << " run " << i + 1 << "/" << runs << "  step " << step + 1 << "/"
                  << steps << "  error " << std::fixed << std::setprecision(3) << position_error << " m  distance "
                  << distance << " m   " << std::flush;
        std::cerr.unsetf(std::ios::fixed);
      }
    }
    if (summary.steps) {
      summary.mean_position_error_m /= summary.steps;
      summary.mean_orientation_error_deg /= summary.steps;
    }
    for (size_t i = 0; i < stage_names.size(); ++i) summary.stages.emplace_back(stage_names[i], Stats(stage_ms[i]));
    summaries.push_back(summary);
    if (i == 0 && options.report) {
      // Fig. 8: the platform's path without the people, same everything else.
      perception::World alone = world;
      std::erase_if(alone.objects, [](const perception::WorldObject& o) { return o.animated(); });
      if (alone.objects.size() != world.objects.size() && options.compare_without_people) {
        SimOptions quiet = options;
        quiet.out = options.out / "without_people";
        quiet.progress = false;
        quiet.report = false;
        quiet.runs = 1;
        Scenario without = scenario;
        without.name = scenario.name + "_without_people";
        without.remove_people = true;
        report.path_without_people = RunSimulation(without, quiet).front().base_path;
      }
      WriteReport(options.out / "report.html", report);
    }
  }
  if (options.progress) std::cerr << "\n";

  nlohmann::ordered_json j;
  const auto one = [](const SimSummary& s) {
    nlohmann::ordered_json r;
    r["scenario"] = s.scenario;
    r["controller"] = s.controller;
    r["run"] = s.run;
    r["steps"] = s.steps;
    r["max_position_error_m"] = s.max_position_error_m;
    r["mean_position_error_m"] = s.mean_position_error_m;
    r["max_orientation_error_deg"] = s.max_orientation_error_deg;
    r["mean_orientation_error_deg"] = s.mean_orientation_error_deg;
    r["min_distance_m"] = s.min_distance_m;
    r["collisions"] = s.collisions;
    r["fallbacks"] = s.fallbacks;
    r["failsafe_steps"] = s.failsafe_steps;
    r["unverified_failsafe_steps"] = s.unverified_steps;
    r["stuck_steps"] = s.stuck_steps;
    r["blocked_steps"] = s.blocked_steps;
    r["unreported_stuck_steps"] = s.unreported_stuck_steps;
    r["min_true_distance_m"] = s.min_distance_m;
    r["min_failsafe_true_distance_m"] = s.min_failsafe_distance_m;
    r["failsafe_true_collisions"] = s.failsafe_collisions;
    r["failsafe_reasons"] = nlohmann::ordered_json::object();
    for (const auto& [why, n] : s.failsafe_reasons) r["failsafe_reasons"][why] = n;
    r["obstacle_spheres"] = s.obstacle_spheres;
    r["blinded_sensors"] = nlohmann::ordered_json::object();
    for (const auto& [name, n] : s.blinded_steps) r["blinded_sensors"][name] = n;
    r["stale_sensors"] = nlohmann::ordered_json::object();
    for (const auto& [name, n] : s.stale_steps) r["stale_sensors"][name] = n;
    for (const auto& [name, st] : s.stages) r["stages_ms"][name] = {{"median", st[0]}, {"p99", st[1]}, {"max", st[2]}};
    return r;
  };
  if (summaries.size() == 1) {
    j = one(summaries[0]);
  } else {
    int collisions = 0, runs_with_collision = 0, failsafe_steps = 0, unverified = 0, stuck = 0, stuck_runs = 0;
    int failsafe_collisions = 0, blocked = 0, unreported = 0, unreported_runs = 0;
    double max_error = 0, min_distance = std::numeric_limits<double>::infinity();
    double min_failsafe = std::numeric_limits<double>::infinity();
    for (const SimSummary& s : summaries) {
      failsafe_steps += s.failsafe_steps;
      unverified += s.unverified_steps;
      stuck += s.stuck_steps;
      stuck_runs += s.stuck_steps > 0;
      blocked += s.blocked_steps;
      unreported += s.unreported_stuck_steps;
      unreported_runs += s.unreported_stuck_steps > 0;
      failsafe_collisions += s.failsafe_collisions;
      min_failsafe = std::min(min_failsafe, s.min_failsafe_distance_m);
      collisions += s.collisions;
      runs_with_collision += s.collisions > 0;
      max_error = std::max(max_error, s.max_position_error_m);
      min_distance = std::min(min_distance, s.min_distance_m);
    }
    j["scenario"] = scenario.name;
    j["runs"] = summaries.size();
    j["collisions"] = collisions;
    j["runs_with_collision"] = runs_with_collision;
    j["max_position_error_m"] = max_error;
    j["min_distance_m"] = min_distance;
    j["min_true_distance_m"] = min_distance;
    j["failsafe_steps"] = failsafe_steps;
    j["unverified_failsafe_steps"] = unverified;
    j["stuck_steps"] = stuck;
    j["stuck_runs"] = stuck_runs;
    j["blocked_steps"] = blocked;
    j["unreported_stuck_steps"] = unreported;
    j["unreported_stuck_runs"] = unreported_runs;
    j["min_failsafe_true_distance_m"] = min_failsafe;
    j["failsafe_true_collisions"] = failsafe_collisions;
    j["per_run"] = nlohmann::ordered_json::array();
    for (const SimSummary& s : summaries) j["per_run"].push_back(one(s));
  }
  std::ofstream(options.out / "summary.json") << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  return summaries;
}

}  // namespace vigil::pipeline
