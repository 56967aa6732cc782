// Ray casting against triangle meshes with Embree. Embree's headers stay in the .cpp file.
#pragma once

#include <memory>
#include <optional>

#include "scanner/core/types.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {

struct MeshHit {
  double t = 0.0;                   // ray parameter, metres along the unit direction
  Vector3 normal = Vector3::UnitZ();  // unit geometric normal, facing the ray's origin
};

// All the scene's meshes in one Embree scene (its BVH built once). Thread-safe for queries.
class MeshIntersector {
 public:
  explicit MeshIntersector(const std::vector<const Mesh*>& meshes);
  ~MeshIntersector();
  MeshIntersector(const MeshIntersector&) = delete;
  MeshIntersector& operator=(const MeshIntersector&) = delete;

  bool empty() const;
  // Nearest hit with t in (t_min, t_max); `mesh_index` receives the index into the constructor's
  // list. Ray in scanner_base.
  std::optional<MeshHit> intersect(const Ray& ray, double t_min, double t_max,
                                   int* mesh_index) const;
  // True when anything lies on the ray between t_min and t_max.
  bool occluded(const Ray& ray, double t_min, double t_max) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sim
}  // namespace scanner
