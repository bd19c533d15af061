#include "raycast/scene.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <cstddef>
#include <cstring>
#include <mutex>
#include <vector>

#include <embree3/rtcore.h>

#include "robot/errors.h"

namespace vigil::raycast {

// The packet type is Embree's RTCRayHit16 under another name.
static_assert(sizeof(RayHitPacket16) == sizeof(RTCRayHit16));
static_assert(alignof(RayHitPacket16) == alignof(RTCRayHit16));
static_assert(RTC_MAX_INSTANCE_LEVEL_COUNT == 1, "inst_id holds one instance level");
static_assert(offsetof(RayHitPacket16, tfar) == offsetof(RTCRayHit16, ray.tfar));
static_assert(offsetof(RayHitPacket16, ng_x) == offsetof(RTCRayHit16, hit.Ng_x));
static_assert(offsetof(RayHitPacket16, geom_id) == offsetof(RTCRayHit16, hit.geomID));
static_assert(offsetof(RayHitPacket16, inst_id) == offsetof(RTCRayHit16, hit.instID));

namespace {

const char* ErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "unrecognised error";
}

}  // namespace

struct CapsuleData;

// Embree calls ErrorCallback on the thread of the failing API call; keep
// the first error until ThrowIfError() reports it.
struct Device::Impl {
  RTCDevice device = nullptr;
  std::mutex mutex;
  RTCError code = RTC_ERROR_NONE;
  std::string message;

  static void ErrorCallback(void* user, RTCError code, const char* message) {
    auto* self = static_cast<Impl*>(user);
    const std::lock_guard<std::mutex> lock(self->mutex);
    if (self->code != RTC_ERROR_NONE) return;
    self->code = code;
    self->message = message ? message : "";
  }
};

Device::Device(const std::string& config) : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (impl_->device == nullptr) {
    const RTCError code = rtcGetDeviceError(nullptr);
    throw EmbreeError(code, std::string("rtcNewDevice: ") + ErrorName(code));
  }
  rtcSetDeviceErrorFunction(impl_->device, &Impl::ErrorCallback, impl_.get());
}

Device::~Device() { rtcReleaseDevice(impl_->device); }

void Device::ThrowIfError(const char* call) const {
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->code == RTC_ERROR_NONE) return;
  const RTCError code = impl_->code;
  const std::string message = std::string("Embree ") + call + ": " + ErrorName(code) +
                              (impl_->message.empty() ? "" : " (" + impl_->message + ")");
  impl_->code = RTC_ERROR_NONE;
  impl_->message.clear();
  throw EmbreeError(code, message);
}

struct Scene::Impl {
  const Device* device = nullptr;
  RTCScene scene = nullptr;
  std::vector<RTCGeometryType> types;  // per geometry id
  std::vector<std::unique_ptr<CapsuleData>> capsules;  // stable addresses for Embree
  std::map<std::uint32_t, CapsuleData*> capsule_of;

  // Debian's Embree asserts on an unknown id, so check it here first.
  RTCGeometry Geometry(std::uint32_t id, RTCGeometryType type) const {
    VIGIL_DEMAND(id < types.size() && types[id] == type,
                 "raycast: no geometry of that kind with id " + std::to_string(id));
    return rtcGetGeometry(scene, id);
  }

  std::uint32_t Attach(RTCGeometry geometry, RTCGeometryType type, const char* what) {
    rtcCommitGeometry(geometry);
    const std::uint32_t id = rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    device->ThrowIfError(what);
    // Ids count up from 0 while nothing is detached, which Vigil never does.
    VIGIL_DEMAND(id == types.size(), "raycast: geometry ids must be dense");
    types.push_back(type);
    return id;
  }
};

Scene::Scene(const Device& device, bool dynamic) : impl_(std::make_unique<Impl>()) {
  impl_->device = &device;
  impl_->scene = rtcNewScene(device.impl().device);
  if (dynamic) {
    rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_LOW);
  } else {
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  }
  device.ThrowIfError("rtcNewScene");
}

Scene::~Scene() { rtcReleaseScene(impl_->scene); }

std::uint32_t Scene::AddMesh(const Eigen::Matrix3Xf& vertices_M,
                             const Eigen::Matrix<std::uint32_t, 3, Eigen::Dynamic>& triangles,
                             const Eigen::Isometry3d& X_SM) {
  RTCGeometry geometry = rtcNewGeometry(impl_->device->impl().device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
      static_cast<size_t>(vertices_M.cols())));
  auto* indices = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t),
      static_cast<size_t>(triangles.cols())));
  impl_->device->ThrowIfError("rtcSetNewGeometryBuffer");
  const Eigen::Isometry3f X = X_SM.cast<float>();
  for (Eigen::Index v = 0; v < vertices_M.cols(); ++v) {
    Eigen::Map<Eigen::Vector3f>(vertices + 3 * v) = X * vertices_M.col(v);
  }
  std::memcpy(indices, triangles.data(), sizeof(std::uint32_t) * 3 * triangles.cols());
  return impl_->Attach(geometry, RTC_GEOMETRY_TYPE_TRIANGLE, "add mesh");
}

namespace {

void WriteSphere(float* vertex, const Eigen::Vector3d& centre, double radius) {
  vertex[0] = static_cast<float>(centre.x());
  vertex[1] = static_cast<float>(centre.y());
  vertex[2] = static_cast<float>(centre.z());
  vertex[3] = static_cast<float>(radius);
}

}  // namespace

std::uint32_t Scene::AddSphere(const Eigen::Vector3d& centre, double radius) {
  RTCGeometry geometry =
      rtcNewGeometry(impl_->device->impl().device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  auto* vertex = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
  impl_->device->ThrowIfError("rtcSetNewGeometryBuffer");
  WriteSphere(vertex, centre, radius);
  return impl_->Attach(geometry, RTC_GEOMETRY_TYPE_SPHERE_POINT, "add sphere");
}

void Scene::UpdateSphere(std::uint32_t geom_id, const Eigen::Vector3d& centre, double radius) {
  RTCGeometry geometry = impl_->Geometry(geom_id, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  WriteSphere(static_cast<float*>(rtcGetGeometryBufferData(geometry, RTC_BUFFER_TYPE_VERTEX, 0)),
              centre, radius);
  rtcUpdateGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0);
  rtcCommitGeometry(geometry);
  impl_->device->ThrowIfError("update sphere");
}

// Capsules are Embree user geometry with an analytic intersector: Embree's
// round linear curves miss rays parallel to their axis (seen on Embree 3.13:
// every ray straight down a vertical capsule missed its cap), and a sensor
// looking along a person's arm must see it.
struct CapsuleData {
  Eigen::Vector3d p0, p1;
  double radius = 0.0;
};

namespace {

// Entering root of |o + t d − c|² = r², or +inf.
double SphereEntry(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double dd,
                   const Eigen::Vector3d& c, double r) {
  const Eigen::Vector3d oc = o - c;
  const double b = d.dot(oc);
  const double h = b * b - dd * (oc.squaredNorm() - r * r);
  if (h < 0) return std::numeric_limits<double>::infinity();
  return (-b - std::sqrt(h)) / dd;
}

// First t >= t_near where o + t d enters the capsule, or +inf.
double CapsuleEntry(const CapsuleData& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    double t_near) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double dd = d.squaredNorm();
  const Eigen::Vector3d ba = c.p1 - c.p0;
  const Eigen::Vector3d oa = o - c.p0;
  const double baba = ba.squaredNorm();
  const double bard = ba.dot(d);
  const double baoa = ba.dot(oa);
  double best = kInf;
  const auto consider = [&](double t) {
    if (t >= t_near && t < best) best = t;
  };
  // The side: the infinite cylinder, kept where it projects inside the segment.
  const double a = baba * dd - bard * bard;
  if (a > 1e-12 * baba * dd) {
    const double b = baba * d.dot(oa) - baoa * bard;
    const double cc = baba * oa.squaredNorm() - baoa * baoa - c.radius * c.radius * baba;
    const double h = b * b - a * cc;
    if (h >= 0) {
      const double t = (-b - std::sqrt(h)) / a;
      const double y = baoa + t * bard;
      if (y >= 0 && y <= baba) consider(t);
    }
  }
  consider(SphereEntry(o, d, dd, c.p0, c.radius));
  consider(SphereEntry(o, d, dd, c.p1, c.radius));
  return best;
}

void CapsuleBounds(const RTCBoundsFunctionArguments* args) {
  const auto& c = *static_cast<const CapsuleData*>(args->geometryUserPtr);
  const Eigen::Vector3d lo = c.p0.cwiseMin(c.p1).array() - c.radius;
  const Eigen::Vector3d hi = c.p0.cwiseMax(c.p1).array() + c.radius;
  // Widen by a float ulp or so: the bounds are single precision.
  args->bounds_o->lower_x = std::nextafter(static_cast<float>(lo.x()), -INFINITY);
  args->bounds_o->lower_y = std::nextafter(static_cast<float>(lo.y()), -INFINITY);
  args->bounds_o->lower_z = std::nextafter(static_cast<float>(lo.z()), -INFINITY);
  args->bounds_o->upper_x = std::nextafter(static_cast<float>(hi.x()), INFINITY);
  args->bounds_o->upper_y = std::nextafter(static_cast<float>(hi.y()), INFINITY);
  args->bounds_o->upper_z = std::nextafter(static_cast<float>(hi.z()), INFINITY);
}

void CapsuleIntersect(const RTCIntersectFunctionNArguments* args) {
  const auto& c = *static_cast<const CapsuleData*>(args->geometryUserPtr);
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, args->N);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const Eigen::Vector3d o(RTCRayN_org_x(ray, args->N, i), RTCRayN_org_y(ray, args->N, i),
                            RTCRayN_org_z(ray, args->N, i));
    const Eigen::Vector3d d(RTCRayN_dir_x(ray, args->N, i), RTCRayN_dir_y(ray, args->N, i),
                            RTCRayN_dir_z(ray, args->N, i));
    const double t = CapsuleEntry(c, o, d, RTCRayN_tnear(ray, args->N, i));
    if (!(t < RTCRayN_tfar(ray, args->N, i))) continue;
    RTCRayN_tfar(ray, args->N, i) = static_cast<float>(t);
    // Normal: from the nearest axis point to the hit point.
    const Eigen::Vector3d p = o + t * d;
    const Eigen::Vector3d ba = c.p1 - c.p0;
    const double s = std::clamp(ba.dot(p - c.p0) / std::max(ba.squaredNorm(), 1e-300), 0.0, 1.0);
    const Eigen::Vector3d n = p - (c.p0 + s * ba);
    RTCHitN_Ng_x(hit, args->N, i) = static_cast<float>(n.x());
    RTCHitN_Ng_y(hit, args->N, i) = static_cast<float>(n.y());
    RTCHitN_Ng_z(hit, args->N, i) = static_cast<float>(n.z());
    RTCHitN_u(hit, args->N, i) = static_cast<float>(s);
    RTCHitN_v(hit, args->N, i) = 0.0f;
    RTCHitN_primID(hit, args->N, i) = args->primID;
    RTCHitN_geomID(hit, args->N, i) = args->geomID;
    RTCHitN_instID(hit, args->N, i, 0) = args->context->instID[0];
  }
}

}  // namespace

std::uint32_t Scene::AddCapsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                double radius) {
  impl_->capsules.push_back(std::make_unique<CapsuleData>(CapsuleData{p0, p1, radius}));
  RTCGeometry geometry = rtcNewGeometry(impl_->device->impl().device, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(geometry, 1);
  rtcSetGeometryUserData(geometry, impl_->capsules.back().get());
  rtcSetGeometryBoundsFunction(geometry, &CapsuleBounds, nullptr);
  rtcSetGeometryIntersectFunction(geometry, &CapsuleIntersect);
  const std::uint32_t id = impl_->Attach(geometry, RTC_GEOMETRY_TYPE_USER, "add capsule");
  impl_->capsule_of[id] = impl_->capsules.back().get();
  return id;
}

void Scene::UpdateCapsule(std::uint32_t geom_id, const Eigen::Vector3d& p0,
                          const Eigen::Vector3d& p1, double radius) {
  RTCGeometry geometry = impl_->Geometry(geom_id, RTC_GEOMETRY_TYPE_USER);
  *impl_->capsule_of.at(geom_id) = CapsuleData{p0, p1, radius};
  rtcCommitGeometry(geometry);
  impl_->device->ThrowIfError("update capsule");
}

std::uint32_t Scene::AddBox(const Eigen::Isometry3d& X_SB, const Eigen::Vector3d& size) {
  Eigen::Matrix3Xf vertices(3, 8);
  for (int i = 0; i < 8; ++i) {
    vertices.col(i) << (i & 1 ? 0.5f : -0.5f) * static_cast<float>(size.x()),
        (i & 2 ? 0.5f : -0.5f) * static_cast<float>(size.y()),
        (i & 4 ? 0.5f : -0.5f) * static_cast<float>(size.z());
  }
  Eigen::Matrix<std::uint32_t, 3, Eigen::Dynamic> triangles(3, 12);
  // Two triangles per face; Embree intersects both sides.
  triangles << 0, 0, 4, 4, 0, 0, 2, 2, 0, 0, 1, 1,  //
      2, 3, 5, 7, 1, 5, 3, 7, 4, 6, 3, 7,            //
      3, 1, 7, 6, 5, 4, 7, 6, 6, 2, 7, 5;
  return AddMesh(vertices, triangles, X_SB);
}

std::uint32_t Scene::AddPlane(const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                              double half_extent) {
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d u = n.unitOrthogonal() * half_extent;
  const Eigen::Vector3d v = n.cross(u);
  Eigen::Matrix3Xf vertices(3, 4);
  vertices.col(0) = (point - u - v).cast<float>();
  vertices.col(1) = (point + u - v).cast<float>();
  vertices.col(2) = (point + u + v).cast<float>();
  vertices.col(3) = (point - u + v).cast<float>();
  Eigen::Matrix<std::uint32_t, 3, Eigen::Dynamic> triangles(3, 2);
  triangles << 0, 0, 1, 2, 2, 3;
  return AddMesh(vertices, triangles);
}

namespace {

void ToColumnMajor3x4(const Eigen::Affine3d& X, float out[12]) {
  const Eigen::Matrix<float, 3, 4> M = X.matrix().topRows<3>().cast<float>();
  std::memcpy(out, M.data(), sizeof(float) * 12);
}

}  // namespace

std::uint32_t Scene::AddInstance(const Scene& child, const Eigen::Affine3d& X_SC) {
  RTCGeometry geometry = rtcNewGeometry(impl_->device->impl().device, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(geometry, child.impl().scene);
  float xfm[12];
  ToColumnMajor3x4(X_SC, xfm);
  rtcSetGeometryTransform(geometry, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
  return impl_->Attach(geometry, RTC_GEOMETRY_TYPE_INSTANCE, "add instance");
}

void Scene::SetInstanceTransform(std::uint32_t instance_id, const Eigen::Affine3d& X_SC) {
  RTCGeometry geometry = impl_->Geometry(instance_id, RTC_GEOMETRY_TYPE_INSTANCE);
  float xfm[12];
  ToColumnMajor3x4(X_SC, xfm);
  rtcSetGeometryTransform(geometry, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
  rtcCommitGeometry(geometry);
  impl_->device->ThrowIfError("set instance transform");
}

void Scene::Commit() {
  rtcCommitScene(impl_->scene);
  impl_->device->ThrowIfError("rtcCommitScene");
}

Hit Scene::Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_near,
                     float t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rayhit;
  rayhit.ray.org_x = origin.x();
  rayhit.ray.org_y = origin.y();
  rayhit.ray.org_z = origin.z();
  rayhit.ray.dir_x = dir.x();
  rayhit.ray.dir_y = dir.y();
  rayhit.ray.dir_z = dir.z();
  rayhit.ray.tnear = t_near;
  rayhit.ray.tfar = t_far;
  rayhit.ray.time = 0.0f;
  rayhit.ray.mask = 0xFFFFFFFFu;
  rayhit.ray.id = 0;
  rayhit.ray.flags = 0;
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rayhit);
  Hit hit;
  if (rayhit.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
    hit.t = rayhit.ray.tfar;
    hit.geom_id = rayhit.hit.geomID;
    hit.inst_id = rayhit.hit.instID[0];
    hit.prim_id = rayhit.hit.primID;
  }
  return hit;
}

void Scene::ResetPacket(RayHitPacket16& packet) {
  // Every lane finite, the unused ones too: Embree's coherent packet path
  // checks rays it does not trace (an assertion in Debian's build), and an
  // uninitialised NaN there aborts.
  for (int i = 0; i < 16; ++i) {
    packet.org_x[i] = packet.org_y[i] = packet.org_z[i] = 0.0f;
    packet.dir_x[i] = packet.dir_y[i] = 0.0f;
    packet.dir_z[i] = 1.0f;
    packet.tnear[i] = 0.0f;
    packet.tfar[i] = 0.0f;
    packet.time[i] = 0.0f;
    packet.mask[i] = 0xFFFFFFFFu;
    packet.id[i] = static_cast<std::uint32_t>(i);
    packet.flags[i] = 0;
    packet.geom_id[i] = kNoHit;
    packet.inst_id[i] = kNoHit;
    packet.prim_id[i] = kNoHit;
  }
}

void Scene::Intersect16(RayHitPacket16& packet, bool coherent) const {
  // Embree's valid mask: -1 traces the lane, 0 skips it. Lanes are marked
  // valid by a finite tfar > tnear.
  alignas(64) int valid[16];
  for (int i = 0; i < 16; ++i) {
    valid[i] = packet.tfar[i] > packet.tnear[i] ? -1 : 0;
    packet.geom_id[i] = kNoHit;
    packet.inst_id[i] = kNoHit;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                           : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  rtcIntersect16(valid, impl_->scene, &context, reinterpret_cast<RTCRayHit16*>(&packet));
}

}  // namespace vigil::raycast
