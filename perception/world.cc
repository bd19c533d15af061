#include "perception/world.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/mesh_loader.h"
#include "robot/yaml_reader.h"

namespace vigil::perception {

namespace {

constexpr double kStride_m = 1.2;     // one gait cycle
constexpr double kFootSwing_m = 0.25;  // fore-aft foot amplitude
constexpr double kGaitBlend_s = 0.5;   // the swing's fade in and out
// Mean yaw rate of a turn: a person turns round (π) in about 3 s, and a hand
// 0.85 m from the body axis stays below 1.3 m/s at the turn's peak rate.
constexpr double kTurnRate_radps = 1.0;

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

}  // namespace

double HumanMotion::HeadingAt(double t) const {
  VIGIL_DEMAND(!path.empty(), "a person needs a path");
  const auto segment_heading = [&](size_t i) {
    const Eigen::Vector2d step = path[i + 1].xy - path[i].xy;
    return step.norm() > 1e-9 ? std::optional<double>(std::atan2(step.y(), step.x())) : std::nullopt;
  };
  // The first walking direction; facing +x for a person who never walks.
  double from = 0.0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (const auto h = segment_heading(i)) {
      from = *h;
      break;
    }
  }
  // Each walking segment starts a turn from the heading its start time
  // finds (possibly mid-turn) towards its direction, the shorter way round,
  // at kTurnRate_radps on average (smooth-step: 1.5× that at its peak).
  double turn = 0.0, t0 = 0.0, duration = 0.0;
  const auto at = [&](double time) {
    return duration > 0 ? from + turn * SmoothStep((time - t0) / duration) : from + turn;
  };
  for (size_t i = 0; i + 1 < path.size() && path[i].t_s <= t; ++i) {
    const auto h = segment_heading(i);
    if (!h) continue;
    const double start = at(path[i].t_s);
    from = start;
    turn = std::remainder(*h - start, 2 * M_PI);
    t0 = path[i].t_s;
    duration = std::abs(turn) / kTurnRate_radps;
  }
  return at(t);
}

std::vector<Capsule> HumanMotion::CapsulesAt(double t) const {
  VIGIL_DEMAND(!path.empty(), "a person needs a path");
  // Pelvis position, distance walked and the feet's swing amplitude (0 … 1).
  Eigen::Vector2d xy = path.front().xy;
  double walked = 0.0;
  double gait = 0.0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d step = path[i + 1].xy - path[i].xy;
    const double length = step.norm();
    if (t >= path[i + 1].t_s) {
      walked += length;
      xy = path[i + 1].xy;
      continue;
    }
    if (t > path[i].t_s) {
      const double a = (t - path[i].t_s) / (path[i + 1].t_s - path[i].t_s);
      xy = path[i].xy + a * step;
      walked += a * length;
      // The swing fades in and out over the segment's ends, so a person who
      // starts or stops walking does not move their feet in one instant.
      const double ramp = std::min(kGaitBlend_s, (path[i + 1].t_s - path[i].t_s) / 2);
      gait = length > 1e-9 ? SmoothStep(std::min(t - path[i].t_s, path[i + 1].t_s - t) / ramp) : 0.0;
    }
    break;
  }
  const double heading = HeadingAt(t);
  const double k = height_m / 1.75;
  const double swing = gait * kFootSwing_m * k * std::sin(2 * M_PI * walked / kStride_m);
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.linear() = Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_WB.translation() << xy.x(), xy.y(), 0.0;
  const auto W = [&](double x, double y, double z) { return X_WB * Eigen::Vector3d(x * k, y * k, z * k); };

  std::vector<Capsule> body;
  body.push_back({W(0, 0, 0.95), W(0, 0, 1.40), 0.17 * k});                // torso
  body.push_back({W(0, 0, 1.62), W(0, 0, 1.62), 0.12 * k});                // head
  body.push_back({W(0, 0.10, 0.92), W(swing / k, 0.10, 0.08), 0.075 * k});  // left leg
  body.push_back({W(0, -0.10, 0.92), W(-swing / k, -0.10, 0.08), 0.075 * k});
  body.push_back({W(0, 0.22, 1.40), W(0, 0.25, 0.80), 0.055 * k});         // left arm
  const Eigen::Vector3d shoulder = W(0, -0.22, 1.40);
  Eigen::Vector3d hand = W(0, -0.25, 0.80);
  for (const Reach& reach : reaches) {
    const double w = SmoothStep((t - reach.t_start_s) / blend_s) *
                     (1.0 - SmoothStep((t - reach.t_end_s) / blend_s));
    if (w <= 0) continue;
    const Eigen::Vector3d to_target = reach.target_W - shoulder;
    const double arm = 0.62 * k;
    const Eigen::Vector3d reached =
        shoulder + std::min(arm, to_target.norm()) * to_target.normalized();
    hand = (1 - w) * hand + w * reached;
  }
  body.push_back({shoulder, hand, 0.055 * k});  // right arm
  return body;
}

int World::Find(std::string_view name) const {
  for (int i = 0; i < static_cast<int>(objects.size()); ++i) {
    if (objects[i].name == name) return i;
  }
  return -1;
}

namespace {

HumanMotion ReadHuman(const YamlReader& yaml, const YAML::Node& node, const std::string& field) {
  yaml.CheckKeys(node, field, {"height", "path", "reach", "blend"});
  HumanMotion human;
  if (node["height"]) human.height_m = yaml.Positive(node["height"], field + ".height");
  if (node["blend"]) human.blend_s = yaml.Positive(node["blend"], field + ".blend");
  const YAML::Node path = yaml.Required(node, "path");
  if (!path.IsSequence() || path.size() == 0) {
    yaml.Fail(path, field + ".path", "expected a list of {t: seconds, xy: [x, y]}");
  }
  for (const YAML::Node& p : path) {
    yaml.CheckKeys(p, field + ".path", {"t", "xy"});
    const YAML::Node xy = yaml.Required(p, "xy");
    if (!xy.IsSequence() || xy.size() != 2) yaml.Fail(xy, field + ".path.xy", "expected [x, y]");
    HumanMotion::Waypoint w{yaml.Number(yaml.Required(p, "t"), field + ".path.t"),
                            {yaml.Number(xy[0], field + ".path.xy"), yaml.Number(xy[1], field + ".path.xy")}};
    if (!human.path.empty() && !(w.t_s > human.path.back().t_s)) {
      yaml.Fail(p["t"], field + ".path.t", "waypoint times must increase");
    }
    human.path.push_back(w);
  }
  if (const YAML::Node reaches = node["reach"]) {
    if (!reaches.IsSequence()) yaml.Fail(reaches, field + ".reach", "expected a list");
    for (const YAML::Node& r : reaches) {
      yaml.CheckKeys(r, field + ".reach", {"t", "target"});
      const YAML::Node t = yaml.Required(r, "t");
      if (!t.IsSequence() || t.size() != 2) yaml.Fail(t, field + ".reach.t", "expected [start, end]");
      HumanMotion::Reach reach{yaml.Number(t[0], field + ".reach.t"), yaml.Number(t[1], field + ".reach.t"),
                               yaml.Vector3(yaml.Required(r, "target"), field + ".reach.target")};
      if (!(reach.t_end_s > reach.t_start_s)) yaml.Fail(t, field + ".reach.t", "end must follow start");
      human.reaches.push_back(reach);
    }
  }
  return human;
}

}  // namespace

World LoadWorld(const std::filesystem::path& file) {
  const YamlReader yaml(file);
  const YAML::Node root = yaml.Load();
  yaml.CheckKeys(root, "", {"objects"});
  const YAML::Node list = yaml.Required(root, "objects");
  if (!list.IsSequence()) yaml.Fail(list, "objects", "expected a list of objects");
  if (static_cast<std::int64_t>(list.size()) > Limits().world_objects) {
    yaml.Fail(list, "objects", std::to_string(list.size()) + " objects exceed the limit of " +
                                   std::to_string(Limits().world_objects) +
                                   " (vigil --limit world_objects=N <command> raises it)");
  }
  World world;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node& node = list[i];
    WorldObject object;
    object.name = yaml.String(yaml.Required(node, "name"), "objects[" + std::to_string(i) + "].name");
    const std::string field = "object '" + object.name + "'";
    if (world.Find(object.name) >= 0) yaml.Fail(node["name"], field, "name is used twice");
    yaml.CheckKeys(node, field, {"name", "xyz", "rpy", "plane", "box", "sphere", "capsule", "mesh", "human"});
    object.X_WO = yaml.Pose(node, field);
    int shapes = 0;
    if (const YAML::Node n = node["plane"]) {
      ++shapes;
      object.kind = WorldObject::Kind::kPlane;
      yaml.CheckKeys(n, field + ".plane", {"normal"});
      object.normal = n["normal"] ? yaml.Vector3(n["normal"], field + ".plane.normal") : Eigen::Vector3d::UnitZ();
      if (object.normal.norm() < 1e-9) yaml.Fail(n, field + ".plane.normal", "a normal cannot be zero");
    }
    if (const YAML::Node n = node["box"]) {
      ++shapes;
      object.kind = WorldObject::Kind::kBox;
      yaml.CheckKeys(n, field + ".box", {"size"});
      object.size = yaml.Vector3(yaml.Required(n, "size"), field + ".box.size");
      if (!(object.size.minCoeff() > 0)) yaml.Fail(n, field + ".box.size", "sizes must be positive");
    }
    if (const YAML::Node n = node["sphere"]) {
      ++shapes;
      object.kind = WorldObject::Kind::kSphere;
      yaml.CheckKeys(n, field + ".sphere", {"radius"});
      object.size.x() = yaml.NumberIn(yaml.Required(n, "radius"), 1e-6, 1e3, field + ".sphere.radius");
    }
    if (const YAML::Node n = node["capsule"]) {
      ++shapes;
      object.kind = WorldObject::Kind::kCapsule;
      yaml.CheckKeys(n, field + ".capsule", {"p0", "p1", "radius"});
      object.capsule = {object.X_WO * yaml.Vector3(yaml.Required(n, "p0"), field + ".capsule.p0"),
                        object.X_WO * yaml.Vector3(yaml.Required(n, "p1"), field + ".capsule.p1"),
                        yaml.NumberIn(yaml.Required(n, "radius"), 1e-6, 1e3, field + ".capsule.radius")};
    }
    if (const YAML::Node n = node["mesh"]) {
      ++shapes;
      object.kind = WorldObject::Kind::kMesh;
      yaml.CheckKeys(n, field + ".mesh", {"file", "scale"});
      const Eigen::Vector3d scale = n["scale"] ? yaml.Vector3(n["scale"], field + ".mesh.scale") : Eigen::Vector3d::Ones();
      if (!(scale.cwiseAbs().minCoeff() > 0)) yaml.Fail(n["scale"], field + ".mesh.scale", "scale components cannot be zero");
      const std::filesystem::path mesh_file = yaml.Path(yaml.String(yaml.Required(n, "file"), field + ".mesh.file"));
      if (!std::filesystem::is_regular_file(mesh_file)) {
        yaml.Fail(n["file"], field + ".mesh.file", "mesh file '" + mesh_file.string() + "' does not exist");
      }
      object.mesh = robot::LoadCollisionMesh(mesh_file, scale, Eigen::Isometry3d::Identity());
    }
    if (const YAML::Node n = node["human"]) {
      ++shapes;
      object.kind = WorldObject::Kind::kHuman;
      object.human = ReadHuman(yaml, n, field + ".human");
    }
    if (shapes != 1) {
      yaml.Fail(node, field, "needs exactly one of plane, box, sphere, capsule, mesh, human");
    }
    world.objects.push_back(std::move(object));
  }
  return world;
}

WorldScene::WorldScene(const raycast::Device& device, const World& world)
    : world_(world), scene_(device, /*dynamic=*/true), human_geometries_(world.objects.size()) {
  const auto record = [&](std::uint32_t id, int object) {
    geometry_object_.resize(id + 1, -1);
    geometry_object_[id] = object;
    return id;
  };
  for (int o = 0; o < static_cast<int>(world.objects.size()); ++o) {
    const WorldObject& object = world.objects[o];
    switch (object.kind) {
      case WorldObject::Kind::kPlane:
        record(scene_.AddPlane(object.X_WO.translation(), object.X_WO.linear() * object.normal), o);
        break;
      case WorldObject::Kind::kBox:
        record(scene_.AddBox(object.X_WO, object.size), o);
        break;
      case WorldObject::Kind::kSphere:
        record(scene_.AddSphere(object.X_WO.translation(), object.size.x()), o);
        break;
      case WorldObject::Kind::kCapsule:
        record(scene_.AddCapsule(object.capsule.p0, object.capsule.p1, object.capsule.radius), o);
        break;
      case WorldObject::Kind::kMesh:
        record(scene_.AddMesh(object.mesh.vertices_L, object.mesh.triangles, object.X_WO), o);
        break;
      case WorldObject::Kind::kHuman:
        for (const Capsule& c : object.human.CapsulesAt(0.0)) {
          human_geometries_[o].push_back(record(scene_.AddCapsule(c.p0, c.p1, c.radius), o));
        }
        break;
    }
  }
  scene_.Commit();
}

void WorldScene::SetTime(double t_s) {
  for (int o = 0; o < static_cast<int>(world_.objects.size()); ++o) {
    if (!world_.objects[o].animated()) continue;
    const std::vector<Capsule> body = world_.objects[o].human.CapsulesAt(t_s);
    for (size_t c = 0; c < body.size(); ++c) {
      scene_.UpdateCapsule(human_geometries_[o][c], body[c].p0, body[c].p1, body[c].radius);
    }
  }
  scene_.Commit();
}

int WorldScene::ObjectOfGeometry(std::uint32_t geom_id) const {
  return geom_id < geometry_object_.size() ? geometry_object_[geom_id] : -1;
}

}  // namespace vigil::perception
