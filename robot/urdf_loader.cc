// Model construction from a URDF with urdfdom: LoadUrdfRobot().

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_set>
#include <utility>
#include <vector>

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include "robot/checks.h"
#include "robot/errors.h"
#include "robot/loader.h"

namespace vigil::robot {

namespace fs = std::filesystem;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// urdfdom reports why a parse failed only through console_bridge; capture the
// first error so that it reaches the user as part of one InputError line
// instead of as loose lines on stderr. console_bridge's handler is global:
// loading is not meant to run concurrently.
class CaptureConsoleErrors : public console_bridge::OutputHandler {
 public:
  CaptureConsoleErrors() { console_bridge::useOutputHandler(this); }
  ~CaptureConsoleErrors() override {
    console_bridge::restorePreviousOutputHandler();
  }
  CaptureConsoleErrors(const CaptureConsoleErrors&) = delete;
  CaptureConsoleErrors& operator=(const CaptureConsoleErrors&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level,
           const char* /*filename*/, int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR &&
        first_error_.empty()) {
      first_error_ = text;
    }
  }
  const std::string& first_error() const { return first_error_; }

 private:
  std::string first_error_;
};

std::string ReadTextFile(const fs::path& file) {
  RequireFileToReadWhole(file);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

urdf::ModelInterfaceSharedPtr ParseUrdf(const fs::path& file) {
  const std::string xml = ReadTextFile(file);
  // urdfdom's own XML errors carry no position; TinyXML's do.
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  if (doc.Error()) {
    throw InputError(file.string() + ":" + std::to_string(doc.ErrorRow()) +
                     ":" + std::to_string(doc.ErrorCol()) +
                     ": malformed XML: " + doc.ErrorDesc());
  }
  CaptureConsoleErrors capture;
  urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(xml);
  // urdfdom drops a geometry it cannot parse (a NaN radius or scale) with
  // only a console error, and goes on: any error is fatal here.
  if (!urdf || !capture.first_error().empty()) {
    const std::string reason =
        capture.first_error().empty() ? "not a valid URDF" : capture.first_error();
    throw InputError(file.string() + ": invalid URDF: " + reason);
  }
  return urdf;
}

std::string_view JointTypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FIXED:
      return "fixed";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    default:
      return "unknown";
  }
}

bool IsMovable(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE ||
         joint.type == urdf::Joint::CONTINUOUS ||
         joint.type == urdf::Joint::PRISMATIC;
}

bool IsSupported(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE ||
         joint.type == urdf::Joint::CONTINUOUS ||
         joint.type == urdf::Joint::PRISMATIC ||
         joint.type == urdf::Joint::FIXED;
}

Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x,
                                  pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  X.translation() << pose.position.x, pose.position.y, pose.position.z;
  return X;
}

// The end-effector must hang off the root through joints Vigil models.
void CheckEndEffectorChain(const urdf::ModelInterface& urdf,
                           const fs::path& file, const std::string& ee_name) {
  urdf::LinkConstSharedPtr ee = urdf.getLink(ee_name);
  if (!ee) {
    std::vector<urdf::LinkSharedPtr> links;
    urdf.getLinks(links);
    std::ostringstream msg;
    msg << file.string() << ": end-effector link '" << ee_name
        << "' not found; the URDF has " << links.size() << " links (";
    for (size_t i = 0; i < links.size() && i < 8; ++i) {
      msg << (i ? ", " : "") << links[i]->name;
    }
    msg << (links.size() > 8 ? ", ...)" : ")");
    throw InputError(msg.str());
  }
  size_t hops = 0;
  for (urdf::LinkConstSharedPtr link = ee; link->parent_joint;
       link = link->getParent()) {
    // A link with two parents, or a joint from a link to itself, makes the
    // parent chain a loop: it cannot be longer than the links.
    if (++hops > urdf.links_.size()) {
      throw InputError(file.string() + ": the chain above end-effector '" + ee_name +
                       "' loops (a link with two parents, or a joint from a link to itself)");
    }
    const urdf::Joint& joint = *link->parent_joint;
    if (!IsSupported(joint)) {
      throw InputError(
          file.string() + ": end-effector '" + ee_name +
          "' is not reachable from root '" + urdf.getRoot()->name +
          "' by a serial chain of revolute, continuous, prismatic or fixed "
          "joints: joint '" + joint.name + "' is " + std::string(JointTypeName(joint.type)));
    }
  }
}

class UrdfModelBuilder {
 public:
  UrdfModelBuilder(const fs::path& file, const UrdfRobotOptions& options)
      : file_(file), options_(options) {}

  Model Build(const urdf::ModelInterface& urdf) {
    RequireWithinLimit(static_cast<double>(urdf.links_.size()), Limits().urdf_links, "urdf_links", "links",
                       file_.string());
    ChooseDofs(urdf);
    ComputeHeldValues(urdf);
    model_.name = urdf.getName();
    model_.base = options_.base;
    int root_parent = -1;
    if (HasPlanarBase(options_.base)) {
      // Section III-A: two prismatic joints and a revolute yaw joint in the
      // world frame ahead of the URDF root.
      root_parent = AddVirtualLink("omni_base_x", -1, "base_x",
                                   DofType::kPrismatic, Eigen::Vector3d::UnitX());
      root_parent = AddVirtualLink("omni_base_y", root_parent, "base_y",
                                   DofType::kPrismatic, Eigen::Vector3d::UnitY());
    }
    AddSubtree(*urdf.getRoot(), root_parent);
    model_.ee_link = model_.FindLink(options_.end_effector);
    VIGIL_DEMAND(model_.ee_link >= 0, "end-effector was checked to exist");

    model_.home.resize(model_.num_dofs());
    for (int i = 0; i < model_.num_dofs(); ++i) {
      model_.home[i] = std::clamp(0.0, model_.dofs[i].q_min, model_.dofs[i].q_max);
    }
    model_.spheres = std::move(urdf_spheres_);
    FinalizeModel(model_);
    return std::move(model_);
  }

 private:
  int AddVirtualLink(const std::string& link_name, int parent,
                     const std::string& dof_name, DofType type,
                     const Eigen::Vector3d& axis) {
    Link link;
    link.name = link_name;
    link.parent = parent;
    link.is_virtual = true;
    link.axis_J = axis;
    link.dof = AddDof(dof_name, type, model_.num_links(), -kInf, kInf, kInf);
    model_.links.push_back(std::move(link));
    return model_.num_links() - 1;
  }

  int AddDof(const std::string& name, DofType type, int link, double q_min,
             double q_max, double v_max) {
    if (model_.FindDof(name) >= 0) {
      throw InputError(file_.string() + ": joint name '" + name +
                       "' is used twice (Vigil names the omni base joints "
                       "base_x, base_y, base_yaw)");
    }
    model_.dofs.push_back({name, type, link, q_min, q_max, v_max, kInf});
    return model_.num_dofs() - 1;
  }

  // Depth-first, so that dofs are numbered along each path from the root;
  // with a stack of its own (no recursion: a chain of any length).
  void AddSubtree(const urdf::Link& root, int root_parent) {
    std::unordered_set<std::string> added;  // the URDF's links so far
    const int virtual_links = model_.num_links();  // the omni base's, added before
    std::vector<std::pair<const urdf::Link*, int>> stack = {{&root, root_parent}};
    while (!stack.empty()) {
      const auto [ulink, parent] = stack.back();
      stack.pop_back();
      if (!added.insert(ulink->name).second) {
        throw InputError(file_.string() + ": link '" + ulink->name + "' is reached twice from the root (it has two "
                         "parents, or the joints form a loop)");
      }
      for (int l = 0; l < virtual_links; ++l) {
        if (model_.links[l].name != ulink->name) continue;
        throw InputError(file_.string() + ": link name '" + ulink->name +
                         "' clashes with a frame Vigil adds for the omni base");
      }
      const int index = model_.num_links();
      Link link;
      link.name = ulink->name;
      link.parent = parent;
      if (ulink->parent_joint) {
        AddJoint(*ulink->parent_joint, index, link);
      } else if (HasPlanarBase(options_.base)) {
        link.axis_J = Eigen::Vector3d::UnitZ();
        link.dof = AddDof("base_yaw", DofType::kRevolute, index, -kInf, kInf, kInf);
      }
      AddCollisionGeometry(*ulink, index, link);
      model_.links.push_back(std::move(link));
      // Children in reverse, so that the first is taken next (preorder).
      for (auto child = ulink->child_links.rbegin(); child != ulink->child_links.rend(); ++child) {
        stack.emplace_back(child->get(), index);
      }
    }
  }

  // The dofs: the movable joints on the root–end-effector path, plus the
  // extra ones asked for. Everything else movable is held.
  void ChooseDofs(const urdf::ModelInterface& urdf) {
    for (urdf::LinkConstSharedPtr l = urdf.getLink(options_.end_effector);
         l && l->parent_joint; l = l->getParent()) {
      if (IsMovable(*l->parent_joint)) dof_joints_.insert(l->parent_joint->name);
    }
    for (const std::string& name : options_.extra_dofs) {
      const urdf::JointConstSharedPtr joint = urdf.getJoint(name);
      if (!joint) throw InputError(file_.string() + ": extra dof '" + name + "' is not a joint of the URDF");
      if (!IsMovable(*joint)) {
        throw InputError(file_.string() + ": extra dof '" + name + "' is a " +
                         std::string(JointTypeName(joint->type)) +
                         " joint; only revolute, continuous and prismatic joints can be dofs");
      }
      dof_joints_.insert(name);
    }
    for (const auto& [name, joint] : urdf.joints_) {
      if (!joint->mimic || !dof_joints_.count(name)) continue;
      throw InputError(file_.string() + ": joint '" + name + "' is a mimic joint of '" +
                       joint->mimic->joint_name +
                       "'; Vigil holds mimic joints at their master's value and cannot "
                       "control one as a dof (put the end-effector above it, or leave it "
                       "out of extra_dofs)");
    }
  }

  // Held values: given, or zero clamped into the limits; a mimic joint
  // follows its held master, through chains of mimics.
  void ComputeHeldValues(const urdf::ModelInterface& urdf) {
    std::vector<const urdf::Joint*> mimics;
    for (const auto& [name, joint] : urdf.joints_) {
      if (!IsMovable(*joint) || dof_joints_.count(name)) continue;
      if (joint->mimic) {
        mimics.push_back(joint.get());
        continue;
      }
      double lower = -kInf, upper = kInf;
      if (joint->limits && joint->type != urdf::Joint::CONTINUOUS) {
        lower = joint->limits->lower;
        upper = joint->limits->upper;
        if (!(lower <= upper)) {
          throw InputError(file_.string() + ": joint '" + name + "': limit lower exceeds upper");
        }
      }
      const auto given = options_.held_values.find(name);
      double value = 0.0;
      if (given != options_.held_values.end()) {
        value = RequireFinite(given->second, file_.string() + ": held joint '" + name + "'");
        if (value < lower || value > upper) {
          throw InputError(file_.string() + ": held joint '" + name + "': value " +
                           std::to_string(value) + " is outside its limits [" +
                           std::to_string(lower) + ", " + std::to_string(upper) + "]");
        }
      } else if (lower <= upper) {
        value = std::clamp(0.0, lower, upper);
      }
      held_values_[name] = value;
    }
    for (const auto& [name, value] : options_.held_values) {
      if (options_.held_values_checked_by_caller) break;
      const urdf::JointConstSharedPtr joint = urdf.getJoint(name);
      if (!joint) throw InputError(file_.string() + ": held value for '" + name + "', which is not a joint of the URDF");
      if (joint->mimic && !dof_joints_.count(name)) {
        throw InputError(file_.string() + ": held value for mimic joint '" + name + "'; give its master '" +
                         joint->mimic->joint_name + "' instead");
      }
    }
    // Each pass resolves the mimics whose master is known; a chain of k
    // mimics takes k passes, a cycle never resolves.
    while (!mimics.empty()) {
      std::vector<const urdf::Joint*> rest;
      for (const urdf::Joint* joint : mimics) {
        const std::string& master = joint->mimic->joint_name;
        const auto found = held_values_.find(master);
        if (found != held_values_.end()) {
          held_values_[joint->name] =
              joint->mimic->multiplier * found->second + joint->mimic->offset;
          RequireFinite(held_values_[joint->name],
                        file_.string() + ": mimic joint '" + joint->name + "': value");
          continue;
        }
        if (dof_joints_.count(master)) {
          const bool extra = std::find(options_.extra_dofs.begin(), options_.extra_dofs.end(), master) !=
                             options_.extra_dofs.end();
          throw InputError(file_.string() + ": mimic joint '" + joint->name + "' follows '" + master +
                           "', which is a dof; Vigil holds mimic joints and does not move them with "
                           "their master (" +
                           (extra ? "leave '" + master + "' out of extra_dofs)"
                                  : "'" + master + "' is on the end-effector's path)"));
        }
        const urdf::JointConstSharedPtr master_joint = urdf.getJoint(master);
        if (!master_joint || !IsMovable(*master_joint)) {
          throw InputError(file_.string() + ": mimic joint '" + joint->name + "' follows '" +
                           master + "', which is not a movable joint of the URDF");
        }
        rest.push_back(joint);
      }
      if (rest.size() == mimics.size()) {
        throw InputError(file_.string() + ": mimic joint '" + rest.front()->name +
                         "' is part of a cycle of mimic joints");
      }
      mimics = std::move(rest);
    }
    for (const auto& [name, value] : held_values_) {
      // Far beyond any robot (as the YAML's bounds): past them the float
      // geometry of the self-filter loses all precision.
      if (std::abs(value) > 1e4) {
        throw InputError(file_.string() + ": joint '" + name + "' would be held at " + std::to_string(value) +
                         ", beyond +-1e4");
      }
    }
  }

  void AddJoint(const urdf::Joint& joint, int index, Link& link) {
    const bool is_dof = dof_joints_.count(joint.name) > 0;
    // Held joints of any type are folded into a fixed transform below; dofs
    // and the joints on the end-effector's path were checked to be supported.
    if (!IsSupported(joint) && is_dof) {
      throw InputError(file_.string() + ": joint '" + joint.name +
                       "' has unsupported type " +
                       std::string(JointTypeName(joint.type)));
    }
    const Eigen::Isometry3d X_PJ = ToIsometry(joint.parent_to_joint_origin_transform);
    RequirePose(X_PJ, file_.string() + ": joint '" + joint.name + "': origin");
    link.p_PJ = X_PJ.translation();
    link.quat_PJ = Eigen::Quaterniond(X_PJ.linear());
    if (!IsMovable(joint)) return;  // fixed, or a held floating or planar joint

    const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
    if (!std::isfinite(axis.norm())) {
      throw InputError(file_.string() + ": joint '" + joint.name + "' has an axis that is not finite");
    }
    if (!(axis.norm() > 1e-9)) {
      throw InputError(file_.string() + ": joint '" + joint.name +
                       "' has a zero axis");
    }
    link.axis_J = axis.normalized();
    if (!is_dof) {
      const double value = held_values_.at(joint.name);
      if (joint.type == urdf::Joint::PRISMATIC) {
        link.p_PJ += link.quat_PJ * (value * link.axis_J);
      } else {
        link.quat_PJ = link.quat_PJ * Eigen::Quaterniond(Eigen::AngleAxisd(value, link.axis_J));
      }
      model_.held_joints.push_back(
          {joint.name, index, value, joint.mimic ? joint.mimic->joint_name : std::string()});
      return;
    }
    double q_min = -kInf;
    double q_max = kInf;
    double v_max = kInf;
    if (joint.limits) {
      const std::string limit = file_.string() + ": joint '" + joint.name + "': limit";
      if (joint.type != urdf::Joint::CONTINUOUS) {
        q_min = RequireFinite(joint.limits->lower, limit + " lower");
        q_max = RequireFinite(joint.limits->upper, limit + " upper");
        if (q_min > q_max) throw InputError(limit + ": lower exceeds upper");
      }
      if (!(joint.limits->velocity >= 0) || std::isinf(joint.limits->velocity)) {
        RequireNonNegative(joint.limits->velocity, limit + " velocity");
      }
      if (joint.limits->velocity > 0) v_max = joint.limits->velocity;
    }
    if (q_min > q_max) {
      throw InputError(file_.string() + ": joint '" + joint.name +
                       "' has lower limit " + std::to_string(q_min) +
                       " above its upper limit " + std::to_string(q_max));
    }
    const DofType type = joint.type == urdf::Joint::PRISMATIC
                             ? DofType::kPrismatic
                             : DofType::kRevolute;
    link.dof = AddDof(joint.name, type, index, q_min, q_max, v_max);
  }

  void AddCollisionGeometry(const urdf::Link& ulink, int index, Link& link) {
    const std::string where =
        file_.string() + ": link '" + ulink.name + "'";
    // (origin, geometry) of the collision elements, or of the visual ones
    // where a link has no collision element and the options ask for them.
    std::vector<std::pair<urdf::Pose, urdf::GeometrySharedPtr>> elements;
    for (const auto& collision : ulink.collision_array) {
      if (collision && collision->geometry) elements.emplace_back(collision->origin, collision->geometry);
    }
    if (elements.empty() && options_.visual_when_no_collision) {
      for (const auto& visual : ulink.visual_array) {
        if (visual && visual->geometry) elements.emplace_back(visual->origin, visual->geometry);
      }
      link.geometry_from_visual = !elements.empty();
    }
    for (const auto& [origin, geometry_ptr] : elements) {
      const Eigen::Isometry3d X_LG = ToIsometry(origin);
      RequirePose(X_LG, where + ": collision origin");
      const urdf::Geometry& geometry = *geometry_ptr;
      CollisionPrimitive primitive;
      primitive.X_LG = X_LG;
      switch (geometry.type) {
        case urdf::Geometry::MESH: {
          if (!options_.load_meshes) break;
          const auto& mesh = static_cast<const urdf::Mesh&>(geometry);
          for (const double s : {mesh.scale.x, mesh.scale.y, mesh.scale.z}) {
            if (!(std::isfinite(s) && s != 0)) {
              throw InputError(where + ": mesh '" + mesh.filename + "': scale components must be finite and non-zero");
            }
          }
          const fs::path path = ResolveResourcePath(
              mesh.filename, file_.parent_path(), options_.packages, where);
          link.meshes.push_back(LoadCollisionMesh(
              path, Eigen::Vector3d(mesh.scale.x, mesh.scale.y, mesh.scale.z),
              X_LG));
          break;
        }
        case urdf::Geometry::BOX: {
          const auto& box = static_cast<const urdf::Box&>(geometry);
          primitive.kind = CollisionPrimitive::Kind::kBox;
          primitive.size << RequirePositive(box.dim.x, where + ": box size"),
              RequirePositive(box.dim.y, where + ": box size"), RequirePositive(box.dim.z, where + ": box size");
          link.primitives.push_back(primitive);
          break;
        }
        case urdf::Geometry::SPHERE: {
          const auto& sphere = static_cast<const urdf::Sphere&>(geometry);
          primitive.kind = CollisionPrimitive::Kind::kSphere;
          primitive.size << RequirePositive(sphere.radius, where + ": sphere radius"), 0, 0;
          link.primitives.push_back(primitive);
          urdf_spheres_.push_back({index, X_LG.translation(), sphere.radius});
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
          primitive.kind = CollisionPrimitive::Kind::kCylinder;
          primitive.size << RequirePositive(cylinder.radius, where + ": cylinder radius"),
              RequirePositive(cylinder.length, where + ": cylinder length"), 0;
          link.primitives.push_back(primitive);
          break;
        }
        default:
          break;
      }
    }
  }

  const fs::path file_;
  const UrdfRobotOptions& options_;
  Model model_;
  std::vector<Sphere> urdf_spheres_;
  std::set<std::string> dof_joints_;
  std::map<std::string, double> held_values_;
};

}  // namespace

Model LoadUrdfRobot(const fs::path& urdf_file, const UrdfRobotOptions& options) {
  const urdf::ModelInterfaceSharedPtr urdf = ParseUrdf(urdf_file);
  CheckEndEffectorChain(*urdf, urdf_file, options.end_effector);
  return UrdfModelBuilder(urdf_file, options).Build(*urdf);
}

}  // namespace vigil::robot
