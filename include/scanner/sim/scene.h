// The simulated world: what lies between the ports and the scene, and the objects in it, read
// from scene YAML files in scanner_base coordinates, metres (docs/design.md, "The simulator").
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {
namespace sim {

struct Medium {
  std::string type = "water";                       // water | air
  Rgb attenuation_per_m = Rgb(0.45, 0.07, 0.05);    // Lambert-Beer beta per channel, 1/m
  double backscatter = 0.0;  // fraction of sheet light scattered back toward the camera, 1/m
  double refractive_index = 1.333;  // 1.333 for water, 1.0 for air unless given
};

// A triangle mesh in scanner_base after its file's scale and pose are applied.
struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices, counter-clockwise
};

class TargetTexture;

struct SceneObject {
  enum class Type { kPlane, kBox, kSphere, kCylinder, kMesh, kTarget };
  Type type = Type::kPlane;
  std::string name;     // the optional `name` key of the scene file; empty when absent
  std::string label;    // "objects[3] (box)", for messages
  Rgb albedo = Rgb::Constant(0.5);  // diffuse reflectance per channel, 0..1 (target: its white)
  // plane: a point on it and its unit normal. box, sphere, cylinder: the centre. mesh, target:
  // the origin of the file's frame.
  Point3 center = Point3::Zero();
  Vector3 normal = Vector3::UnitZ();
  // box: full edge lengths along its own axes; rotation maps box axes into scanner_base (mesh,
  // target: the file's axes).
  Vector3 size = Vector3::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  // sphere and cylinder radius; cylinder length along its unit axis (stored in `normal`).
  double radius = 0.0;
  double length = 0.0;
  std::shared_ptr<const Mesh> mesh;  // mesh only, already in scanner_base
  std::shared_ptr<const TargetTexture> texture;  // target only: its quads, in scanner_base
};

struct Scene {
  Medium medium;
  Rgb ambient = Rgb::Zero();  // ambient illumination per channel, 0..1 (see Renderer)
  std::vector<SceneObject> objects;
};

// Parses scene YAML; mesh and target files are resolved relative to base_dir. Throws ConfigError naming the
// line or key of anything that does not parse, an unknown type or key, or an impossible value.
Scene parseScene(const std::string& yaml_text, const std::string& source,
                 const std::string& base_dir);
// Loads a scene file; meshes and targets are resolved relative to the file's folder.
Scene loadScene(const std::string& path);

// Reads a triangle mesh from PLY (ascii or binary little-endian) or STL (ascii or binary).
// Throws ConfigError naming the file and what is wrong.
Mesh loadMeshFile(const std::string& path);

}  // namespace sim
}  // namespace scanner
