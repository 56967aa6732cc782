// The scene's surfaces as one triangle mesh (sim/scene.h's sceneMesh): a reference model made from
// the simulator's own truth, for compare_to_reference to score a simulated scan as scan_eval does.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "scanner/core/geometry.h"
#include "scanner/sim/scene_mesh.h"

namespace scanner {
namespace sim {
namespace {

class Builder {
 public:
  explicit Builder(Mesh* mesh) : mesh_(mesh) {}
  int vertex(const Point3& p) {
    mesh_->vertices.push_back(p.cast<float>());
    return static_cast<int>(mesh_->vertices.size()) - 1;
  }
  // Counter-clockwise seen from outside: the triangle's normal points outward.
  void triangle(int a, int b, int c) { mesh_->triangles.emplace_back(a, b, c); }
  void quad(int a, int b, int c, int d) {
    triangle(a, b, c);
    triangle(a, c, d);
  }

 private:
  Mesh* mesh_;
};

// Two unit vectors completing n to a right-handed frame (u, v, n).
void frameAround(const Vector3& n, Vector3* u, Vector3* v) {
  *u = (std::abs(n.x()) < 0.9 ? Vector3::UnitX() : Vector3::UnitY()).cross(n).normalized();
  *v = n.cross(*u);
}

// Segments of a circle of radius r whose chords stay within tolerance of the arc.
int segments(double r, double tolerance) {
  const double half = std::acos(std::max(-1.0, 1.0 - tolerance / r));
  return std::max(8, static_cast<int>(std::ceil(kPi / half)));
}

void plane(const SceneObject& o, double size, Builder* b) {
  Vector3 u, v;
  frameAround(o.normal, &u, &v);
  const Point3 c = o.normal.dot(o.center) * o.normal;  // the plane's point nearest the origin
  const double h = 0.5 * size;
  b->quad(b->vertex(c - h * u - h * v), b->vertex(c + h * u - h * v), b->vertex(c + h * u + h * v),
          b->vertex(c - h * u + h * v));
}

void box(const SceneObject& o, Builder* b) {
  int corner[8];
  for (int i = 0; i < 8; ++i) {
    const Vector3 s((i & 1) ? 0.5 : -0.5, (i & 2) ? 0.5 : -0.5, (i & 4) ? 0.5 : -0.5);
    corner[i] = b->vertex(o.center + o.rotation * s.cwiseProduct(o.size));
  }
  // Each face counter-clockwise seen from outside (x-, x+, y-, y+, z-, z+).
  b->quad(corner[0], corner[4], corner[6], corner[2]);
  b->quad(corner[1], corner[3], corner[7], corner[5]);
  b->quad(corner[0], corner[1], corner[5], corner[4]);
  b->quad(corner[2], corner[6], corner[7], corner[3]);
  b->quad(corner[0], corner[2], corner[3], corner[1]);
  b->quad(corner[4], corner[5], corner[7], corner[6]);
}

void sphere(const SceneObject& o, double tolerance, Builder* b) {
  // Latitude and longitude steps of the same angle; a triangle's centre deviates from the sphere
  // by about the chord's sagitta, kept under the tolerance at half the step on either side.
  const int around = segments(o.radius, 0.5 * tolerance);
  const int rings = std::max(4, around / 2);
  std::vector<std::vector<int>> ring(static_cast<size_t>(rings + 1));
  for (int i = 0; i <= rings; ++i) {
    const double polar = kPi * i / rings;
    const int n = (i == 0 || i == rings) ? 1 : around;
    for (int j = 0; j < n; ++j) {
      const double azimuth = 2 * kPi * j / around;
      ring[static_cast<size_t>(i)].push_back(b->vertex(
          o.center + o.radius * Vector3(std::sin(polar) * std::cos(azimuth),
                                        std::sin(polar) * std::sin(azimuth), std::cos(polar))));
    }
  }
  for (int i = 0; i < rings; ++i) {
    const auto& top = ring[static_cast<size_t>(i)];
    const auto& bottom = ring[static_cast<size_t>(i + 1)];
    for (int j = 0; j < around; ++j) {
      const int k = (j + 1) % around;
      if (i == 0) {
        b->triangle(top[0], bottom[static_cast<size_t>(j)], bottom[static_cast<size_t>(k)]);
      } else if (i + 1 == rings) {
        b->triangle(top[static_cast<size_t>(j)], bottom[0], top[static_cast<size_t>(k)]);
      } else {
        b->quad(top[static_cast<size_t>(j)], bottom[static_cast<size_t>(j)],
                bottom[static_cast<size_t>(k)], top[static_cast<size_t>(k)]);
      }
    }
  }
}

void cylinder(const SceneObject& o, double tolerance, Builder* b) {
  Vector3 u, v;
  frameAround(o.normal, &u, &v);
  const int around = segments(o.radius, tolerance);
  const Point3 low = o.center - 0.5 * o.length * o.normal, high = o.center + 0.5 * o.length * o.normal;
  std::vector<int> bottom, top;
  for (int j = 0; j < around; ++j) {
    const double a = 2 * kPi * j / around;
    const Vector3 r = o.radius * (std::cos(a) * u + std::sin(a) * v);
    bottom.push_back(b->vertex(low + r));
    top.push_back(b->vertex(high + r));
  }
  const int bottom_centre = b->vertex(low), top_centre = b->vertex(high);
  for (int j = 0; j < around; ++j) {
    const size_t i = static_cast<size_t>(j), k = static_cast<size_t>((j + 1) % around);
    b->quad(bottom[i], bottom[k], top[k], top[i]);
    b->triangle(top_centre, top[i], top[k]);
    b->triangle(bottom_centre, bottom[k], bottom[i]);
  }
}

}  // namespace

Mesh sceneMesh(const Scene& scene, double tolerance_m, double plane_size_m) {
  if (!(tolerance_m > 0.0) || !(plane_size_m > 0.0)) {
    throw std::invalid_argument("the scene's mesh needs a tolerance and a plane size > 0");
  }
  Mesh mesh;
  Builder b(&mesh);
  for (const SceneObject& o : scene.objects) {
    switch (o.type) {
      case SceneObject::Type::kPlane: plane(o, plane_size_m, &b); break;
      case SceneObject::Type::kBox: box(o, &b); break;
      case SceneObject::Type::kSphere: sphere(o, tolerance_m, &b); break;
      case SceneObject::Type::kCylinder: cylinder(o, tolerance_m, &b); break;
      case SceneObject::Type::kMesh: {
        const int offset = static_cast<int>(mesh.vertices.size());
        mesh.vertices.insert(mesh.vertices.end(), o.mesh->vertices.begin(), o.mesh->vertices.end());
        for (const Eigen::Vector3i& t : o.mesh->triangles) {
          mesh.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
        }
        break;
      }
      case SceneObject::Type::kTarget:
        throw std::invalid_argument(o.label + " is a target: its board is not exported as a mesh; "
                                    "compare against a scene without it");
    }
  }
  return mesh;
}

}  // namespace sim
}  // namespace scanner
