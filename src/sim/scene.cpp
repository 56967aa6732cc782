#include "scanner/sim/scene.h"

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <utility>

#include "scanner/core/calibration_target.h"
#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/target_texture.h"

namespace scanner {
namespace sim {
namespace {

namespace fs = std::filesystem;

std::string formatNumber(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// Albedo and ambient are fractions of the incident light, so anything outside 0..1 would create
// or destroy energy.
Rgb unitRgb(StrictMap& map, const std::string& key,
            const std::optional<Rgb>& fallback = std::nullopt) {
  const Rgb v = fallback ? map.vector3(key, *fallback) : map.vector3(key);
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0.0 || v[i] > 1.0) {
      map.fail(key, "element " + std::to_string(i) + " is " + formatNumber(v[i]) +
                        "; every channel must lie in [0, 1]");
    }
  }
  return v;
}

Rgb nonNegativeRgb(StrictMap& map, const std::string& key) {
  const Rgb v = map.vector3(key);
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0.0) {
      map.fail(key, "element " + std::to_string(i) + " is " + formatNumber(v[i]) +
                        "; it must not be negative");
    }
  }
  return v;
}

// Scene files are hand-written, so a normal such as [1, 1, 0] is taken as a direction; only a
// vector without one is an error.
Vector3 direction(StrictMap& map, const std::string& key) {
  const Vector3 v = map.vector3(key);
  const double norm = v.norm();
  if (!(norm > 1e-9)) map.fail(key, "must be a non-zero direction vector, e.g. [0, 0, 1]");
  return v / norm;
}

Vector3 positiveSize(StrictMap& map, const std::string& key) {
  const Vector3 v = map.vector3(key);
  for (int i = 0; i < 3; ++i) {
    if (!(v[i] > 0.0)) {
      map.fail(key, "element " + std::to_string(i) + " is " + formatNumber(v[i]) +
                        "; every edge length must be positive (metres)");
    }
  }
  return v;
}

Medium parseMedium(StrictMap map) {
  Medium medium;
  medium.type = map.choice("type", {"water", "air"});
  medium.attenuation_per_m = nonNegativeRgb(map, "attenuation_per_m");
  medium.backscatter = map.number("backscatter");
  if (medium.backscatter < 0.0) {
    map.fail("backscatter", "must not be negative, not " + formatNumber(medium.backscatter));
  }
  const double default_index = medium.type == "water" ? 1.333 : 1.0;
  medium.refractive_index = map.inRange("refractive_index", 1.0, 3.0, default_index);
  map.finish();
  return medium;
}

SceneObject parseObject(StrictMap map, const std::string& path, const std::string& base_dir) {
  SceneObject object;
  const std::string type =
      map.choice("type", {"plane", "box", "sphere", "cylinder", "mesh", "target"});
  object.name = map.text("name", "");
  object.label = path + (object.name.empty() ? "" : " " + object.name) + " (" + type + ")";
  // A target is printed in two albedos, white and black, instead of one.
  if (type != "target") object.albedo = unitRgb(map, "albedo");

  if (type == "target") {
    object.type = SceneObject::Type::kTarget;
    const fs::path file(map.text("file"));
    const Rigid3 base_T_target = rigidFromRpyDeg(map.vector3("translation", Vector3::Zero()),
                                                 map.vector3("rpy_deg", Vector3::Zero()));
    object.albedo = unitRgb(map, "white", Rgb::Constant(0.8));
    const Rgb black = unitRgb(map, "black", Rgb::Constant(0.04));
    const double margin_m = map.defined("margin_m") ? map.inRange("margin_m", 0.0, 10.0) : -1.0;
    try {
      auto target = std::make_shared<const CalibrationTarget>(
          loadTarget((file.is_absolute() ? file : fs::path(base_dir) / file).string()));
      object.texture =
          std::make_shared<const TargetTexture>(target, base_T_target, object.albedo, black,
                                                margin_m);
    } catch (const ConfigError& e) {
      map.fail("file", e.what());
    } catch (const std::invalid_argument& e) {
      map.fail("file", e.what());
    }
    object.center = base_T_target.translation();
    object.rotation = base_T_target.linear();
  } else if (type == "plane") {
    object.type = SceneObject::Type::kPlane;
    object.center = map.vector3("point");
    object.normal = direction(map, "normal");
  } else if (type == "box") {
    object.type = SceneObject::Type::kBox;
    object.center = map.vector3("center");
    object.size = positiveSize(map, "size");
    object.rotation =
        rigidFromRpyDeg(Vector3::Zero(), map.vector3("rpy_deg", Vector3::Zero())).linear();
  } else if (type == "sphere") {
    object.type = SceneObject::Type::kSphere;
    object.center = map.vector3("center");
    object.radius = map.positive("radius");
  } else if (type == "cylinder") {
    object.type = SceneObject::Type::kCylinder;
    object.center = map.vector3("center");
    object.normal = direction(map, "axis");
    object.radius = map.positive("radius");
    object.length = map.positive("length");
  } else {
    object.type = SceneObject::Type::kMesh;
    const std::string file = map.text("file");
    const double scale = map.positive("scale", 1.0);
    const Rigid3 base_T_file =
        rigidFromRpyDeg(map.vector3("translation", Vector3::Zero()),
                        map.vector3("rpy_deg", Vector3::Zero()));
    const fs::path file_path = fs::path(file).is_absolute() ? fs::path(file)
                                                            : fs::path(base_dir) / file;
    Mesh mesh;
    try {
      mesh = loadMeshFile(file_path.string());
    } catch (const ConfigError& e) {
      map.fail("file", e.what());
    }
    for (Eigen::Vector3f& v : mesh.vertices) {
      v = (base_T_file * (scale * v.cast<double>())).cast<float>();
    }
    object.center = base_T_file.translation();
    object.rotation = base_T_file.linear();
    object.mesh = std::make_shared<const Mesh>(std::move(mesh));
  }
  map.finish();
  return object;
}

}  // namespace

Scene parseScene(const std::string& yaml_text, const std::string& source,
                 const std::string& base_dir) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  Scene scene;
  scene.medium = parseMedium(root.map("medium"));
  scene.ambient = unitRgb(root, "ambient");
  const std::vector<StrictMap> objects = root.listOfMaps("objects");
  for (size_t i = 0; i < objects.size(); ++i) {
    scene.objects.push_back(
        parseObject(objects[i], "objects[" + std::to_string(i) + "]", base_dir));
  }
  root.finish();
  return scene;
}

Scene loadScene(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the scene file; check the path");
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string base_dir = fs::path(path).parent_path().string();
  if (base_dir.empty()) base_dir = ".";
  return parseScene(buffer.str(), path, base_dir);
}

}  // namespace sim
}  // namespace scanner
