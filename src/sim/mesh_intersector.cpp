#include "scanner/sim/mesh_intersector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

namespace scanner {
namespace sim {
namespace {

const char* errorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_UNKNOWN:
      return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
  }
  return "unrecognised error code";
}

}  // namespace

struct MeshIntersector::Impl {
  // Embree's buffers, owned by its geometries; kept to recompute hits in double precision.
  struct Geometry {
    const float* vertices = nullptr;      // 3 floats per vertex
    const unsigned* triangles = nullptr;  // 3 indices per triangle
    int mesh_index = -1;
  };

  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Geometry> geometries;  // by Embree geomID
  std::mutex error_mutex;
  std::string last_error;  // filled by Embree's error callback, which names the cause

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  static void onError(void* user, RTCError code, const char* message) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(self->error_mutex);
    self->last_error = std::string(errorName(code)) + (message ? std::string(": ") + message : "");
  }

  void check(const char* step) {
    const RTCError code = rtcGetDeviceError(device);
    if (code == RTC_ERROR_NONE) return;
    std::lock_guard<std::mutex> lock(error_mutex);
    throw std::runtime_error(std::string("MeshIntersector: Embree failed to ") + step + ": " +
                             (last_error.empty() ? errorName(code) : last_error));
  }
};

MeshIntersector::MeshIntersector(const std::vector<const Mesh*>& meshes)
    : impl_(std::make_unique<Impl>()) {
  size_t triangle_count = 0;
  for (size_t m = 0; m < meshes.size(); ++m) {
    if (!meshes[m]) {
      throw std::invalid_argument("MeshIntersector: mesh " + std::to_string(m) + " is null");
    }
    const Mesh& mesh = *meshes[m];
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      for (int k = 0; k < 3; ++k) {
        if (tri[k] < 0 || static_cast<size_t>(tri[k]) >= mesh.vertices.size()) {
          throw std::invalid_argument("MeshIntersector: mesh " + std::to_string(m) +
                                      " has a triangle with vertex index " +
                                      std::to_string(tri[k]) + " out of range");
        }
      }
    }
    triangle_count += mesh.triangles.size();
  }
  // A scene without meshes needs no device (which would start Embree's threads for nothing).
  if (triangle_count == 0) return;

  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) {
    throw std::runtime_error(std::string("MeshIntersector: cannot create an Embree device: ") +
                             errorName(rtcGetDeviceError(nullptr)));
  }
  rtcSetDeviceErrorFunction(impl_->device, &Impl::onError, impl_.get());
  impl_->scene = rtcNewScene(impl_->device);
  impl_->check("create a scene");
  // Robust mode: rays through shared edges and vertices never slip between two triangles, which
  // would show as stray dark pixels on a laser line.
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);

  for (size_t m = 0; m < meshes.size(); ++m) {
    const Mesh& mesh = *meshes[m];
    if (mesh.triangles.empty()) continue;
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    impl_->check("create a triangle geometry");
    // Embree pads new vertex buffers itself for its 16-byte loads.
    auto* vertices = static_cast<float*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                3 * sizeof(float), mesh.vertices.size()));
    auto* triangles = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), mesh.triangles.size()));
    if (!vertices || !triangles) {
      rtcReleaseGeometry(geometry);
      impl_->check("allocate the mesh buffers");
      throw std::runtime_error("MeshIntersector: Embree could not allocate the mesh buffers");
    }
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) vertices[3 * i + k] = mesh.vertices[i][k];
    }
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        triangles[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
      }
    }
    rtcCommitGeometry(geometry);
    const unsigned id = rtcAttachGeometry(impl_->scene, geometry);
    rtcReleaseGeometry(geometry);  // the scene holds it now
    impl_->check("attach a mesh");
    if (impl_->geometries.size() <= id) impl_->geometries.resize(id + 1);
    impl_->geometries[id] = {vertices, triangles, static_cast<int>(m)};
  }
  rtcCommitScene(impl_->scene);
  impl_->check("build the mesh BVH");
}

MeshIntersector::~MeshIntersector() = default;

bool MeshIntersector::empty() const { return impl_->scene == nullptr; }

std::optional<MeshHit> MeshIntersector::intersect(const Ray& ray, double t_min, double t_max,
                                                  int* mesh_index) const {
  if (mesh_index) *mesh_index = -1;
  t_min = std::max(t_min, 0.0);
  if (empty() || !(t_max > t_min)) return std::nullopt;

  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit query;
  query.ray.org_x = static_cast<float>(ray.origin.x());
  query.ray.org_y = static_cast<float>(ray.origin.y());
  query.ray.org_z = static_cast<float>(ray.origin.z());
  query.ray.dir_x = static_cast<float>(ray.direction.x());
  query.ray.dir_y = static_cast<float>(ray.direction.y());
  query.ray.dir_z = static_cast<float>(ray.direction.z());
  query.ray.tnear = static_cast<float>(t_min);
  query.ray.tfar = static_cast<float>(std::min(t_max, double(std::numeric_limits<float>::max())));
  query.ray.time = 0.0f;
  query.ray.mask = 0xFFFFFFFFu;
  query.ray.id = 0;
  query.ray.flags = 0;
  query.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  query.hit.primID = RTC_INVALID_GEOMETRY_ID;
  query.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &query);
  if (query.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;

  MeshHit hit;
  hit.t = query.ray.tfar;
  hit.normal = Vector3(query.hit.Ng_x, query.hit.Ng_y, query.hit.Ng_z);
  // Embree works in float; the hit is recomputed in double on the triangle it found, so that
  // the ground truth is not limited to float resolution several metres from the origin.
  const Impl::Geometry& geometry = impl_->geometries[query.hit.geomID];
  const unsigned* tri = geometry.triangles + 3 * static_cast<size_t>(query.hit.primID);
  auto vertex = [&](int k) {
    const float* v = geometry.vertices + 3 * static_cast<size_t>(tri[k]);
    return Vector3(v[0], v[1], v[2]);
  };
  const Vector3 v0 = vertex(0);
  const Vector3 normal = (vertex(1) - v0).cross(vertex(2) - v0);
  const double denom = normal.dot(ray.direction);
  if (normal.squaredNorm() > 0.0) {
    hit.normal = normal;
    if (std::abs(denom) > 1e-9 * normal.norm()) {
      const double t = normal.dot(v0 - ray.origin) / denom;
      // Keep Embree's t if the refinement is far off (a grazing ray), rather than trust it.
      if (std::abs(t - hit.t) <= 1e-4 * std::max(1.0, hit.t) && t >= t_min && t <= t_max) {
        hit.t = t;
      }
    }
  }
  const double norm = hit.normal.norm();
  hit.normal = norm > 0.0 ? Vector3(hit.normal / norm) : Vector3(-ray.direction);
  if (hit.normal.dot(ray.direction) > 0.0) hit.normal = -hit.normal;
  if (mesh_index) *mesh_index = geometry.mesh_index;
  return hit;
}

bool MeshIntersector::occluded(const Ray& ray, double t_min, double t_max) const {
  t_min = std::max(t_min, 0.0);
  if (empty() || !(t_max > t_min)) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay query;
  query.org_x = static_cast<float>(ray.origin.x());
  query.org_y = static_cast<float>(ray.origin.y());
  query.org_z = static_cast<float>(ray.origin.z());
  query.dir_x = static_cast<float>(ray.direction.x());
  query.dir_y = static_cast<float>(ray.direction.y());
  query.dir_z = static_cast<float>(ray.direction.z());
  query.tnear = static_cast<float>(t_min);
  query.tfar = static_cast<float>(std::min(t_max, double(std::numeric_limits<float>::max())));
  query.time = 0.0f;
  query.mask = 0xFFFFFFFFu;
  query.id = 0;
  query.flags = 0;
  rtcOccluded1(impl_->scene, &context, &query);
  // Embree marks an occluded ray by setting tfar to -inf.
  return query.tfar < 0.0f;
}

}  // namespace sim
}  // namespace scanner
