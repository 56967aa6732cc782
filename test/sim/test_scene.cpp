#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

namespace fs = std::filesystem;

const std::string kScenesDir = std::string(SCANNER_SOURCE_DIR) + "/config/scenes";

// The ConfigError message of parsing `yaml`, or "" when it parses.
std::string parseError(const std::string& yaml, const std::string& base_dir = ".") {
  try {
    parseScene(yaml, "test.yaml", base_dir);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// Wraps one object's YAML lines (each indented by four spaces) in a valid scene; the object's
// first key is on line 6.
std::string sceneWithObject(const std::string& object_lines) {
  return "medium:\n"                                // line 1
         "  type: water\n"                          // 2
         "  attenuation_per_m: [0.4, 0.07, 0.05]\n"  // 3
         "  backscatter: 0.02\n"                    // 4
         "objects:\n"                               // 5
         "  - " + object_lines.substr(4) +          // 6
         "ambient: [0.0, 0.0, 0.0]\n";
}

TEST(Scene, ParsesEveryObjectType) {
  const std::string yaml =
      "medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
      "ambient: [0.02, 0.03, 0.04]\n"
      "objects:\n"
      "  - {type: plane, point: [0, 0, -1.0], normal: [0, 0, 2], albedo: [0.5, 0.5, 0.5]}\n"
      "  - {type: box, name: red, center: [1.0, 0.0, -0.2], size: [0.14, 0.02, 0.03],\n"
      "     rpy_deg: [0, 0, 90], albedo: [0.9, 0.1, 0.1]}\n"
      "  - {type: sphere, center: [2.0, 0.5, 0.0], radius: 0.15, albedo: [0.8, 0.8, 0.8]}\n"
      "  - {type: cylinder, center: [0.0, 3.5, 0.0], axis: [3, 0, 4], radius: 0.1, length: 0.5,\n"
      "     albedo: [0, 1, 0.7]}\n";
  const Scene scene = parseScene(yaml, "test.yaml", ".");
  EXPECT_EQ(scene.medium.type, "water");
  EXPECT_DOUBLE_EQ(scene.medium.refractive_index, 1.333);
  EXPECT_DOUBLE_EQ(scene.medium.attenuation_per_m.x(), 0.45);
  EXPECT_DOUBLE_EQ(scene.medium.backscatter, 0.02);
  EXPECT_DOUBLE_EQ(scene.ambient.z(), 0.04);
  ASSERT_EQ(scene.objects.size(), 4u);

  const SceneObject& plane = scene.objects[0];
  EXPECT_EQ(plane.type, SceneObject::Type::kPlane);
  EXPECT_EQ(plane.label, "objects[0] (plane)");
  EXPECT_EQ(plane.name, "");  // no name key
  EXPECT_NEAR((plane.normal - Vector3::UnitZ()).norm(), 0.0, 1e-15);  // normalised
  EXPECT_DOUBLE_EQ(plane.center.z(), -1.0);

  const SceneObject& box = scene.objects[1];
  EXPECT_EQ(box.type, SceneObject::Type::kBox);
  EXPECT_EQ(box.label, "objects[1] red (box)");
  EXPECT_EQ(box.name, "red");
  EXPECT_DOUBLE_EQ(box.size.z(), 0.03);
  // Yaw 90 degrees turns the box's x axis onto scanner_base y.
  EXPECT_NEAR((box.rotation * Vector3::UnitX() - Vector3::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(box.albedo.x(), 0.9);

  EXPECT_EQ(scene.objects[2].type, SceneObject::Type::kSphere);
  EXPECT_DOUBLE_EQ(scene.objects[2].radius, 0.15);

  const SceneObject& cylinder = scene.objects[3];
  EXPECT_EQ(cylinder.type, SceneObject::Type::kCylinder);
  EXPECT_NEAR((cylinder.normal - Vector3(0.6, 0, 0.8)).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(cylinder.length, 0.5);
  EXPECT_DOUBLE_EQ(cylinder.albedo.y(), 1.0);
}

TEST(Scene, RefractiveIndexDefaultsByMedium) {
  const std::string air =
      "medium: {type: air, attenuation_per_m: [0, 0, 0], backscatter: 0}\n"
      "ambient: [0.1, 0.1, 0.1]\nobjects: []\n";
  EXPECT_DOUBLE_EQ(parseScene(air, "air.yaml", ".").medium.refractive_index, 1.0);
  const std::string sea =
      "medium: {type: water, attenuation_per_m: [0, 0, 0], backscatter: 0, "
      "refractive_index: 1.34}\nambient: [0.1, 0.1, 0.1]\nobjects: []\n";
  EXPECT_DOUBLE_EQ(parseScene(sea, "sea.yaml", ".").medium.refractive_index, 1.34);
}

TEST(Scene, RejectsUnknownObjectType) {
  const std::string error = parseError(sceneWithObject(
      "    type: cone\n"
      "    center: [0, 0, 0]\n"
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(error.find("test.yaml"), std::string::npos) << error;
  EXPECT_NE(error.find("'objects[0].type'"), std::string::npos) << error;
  EXPECT_NE(error.find("line 6"), std::string::npos) << error;
  EXPECT_NE(error.find("cone"), std::string::npos) << error;
  EXPECT_NE(error.find("cylinder"), std::string::npos) << error;  // lists the choices
}

TEST(Scene, RejectsUnknownKey) {
  const std::string error = parseError(sceneWithObject(
      "    type: sphere\n"
      "    center: [0, 0, 0]\n"
      "    radius: 0.1\n"
      "    colour: [0.5, 0.5, 0.5]\n"   // line 9
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(error.find("'objects[0].colour' (line 9)"), std::string::npos) << error;
  // A key of another object type is unknown too.
  const std::string other = parseError(sceneWithObject(
      "    type: box\n"
      "    center: [0, 0, 0]\n"
      "    size: [1, 1, 1]\n"
      "    radius: 0.1\n"               // line 9
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(other.find("'objects[0].radius' (line 9)"), std::string::npos) << other;
  // And one at the top level.
  const std::string top = parseError(sceneWithObject(
      "    type: sphere\n"
      "    center: [0, 0, 0]\n"
      "    radius: 0.1\n"
      "    albedo: [0.5, 0.5, 0.5]\n") + "lights: []\n");
  EXPECT_NE(top.find("'lights'"), std::string::npos) << top;
}

TEST(Scene, RejectsDuplicateKey) {
  const std::string error = parseError(sceneWithObject(
      "    type: sphere\n"
      "    radius: 0.1\n"
      "    center: [0, 0, 0]\n"
      "    radius: 0.2\n"                // line 9
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(error.find("'objects[0].radius' (line 9) appears a second time"), std::string::npos)
      << error;
}

TEST(Scene, RejectsMissingAlbedo) {
  const std::string error = parseError(sceneWithObject(
      "    type: sphere\n"
      "    center: [0, 0, 0]\n"
      "    radius: 0.1\n"));
  EXPECT_NE(error.find("'objects[0].albedo' is missing"), std::string::npos) << error;
  EXPECT_NE(error.find("line 6"), std::string::npos) << error;
}

TEST(Scene, RejectsAlbedoOutOfRange) {
  const std::string error = parseError(sceneWithObject(
      "    type: sphere\n"
      "    center: [0, 0, 0]\n"
      "    radius: 0.1\n"
      "    albedo: [0.5, 1.2, 0.5]\n"));  // line 9
  EXPECT_NE(error.find("'objects[0].albedo' (line 9)"), std::string::npos) << error;
  EXPECT_NE(error.find("element 1 is 1.2"), std::string::npos) << error;
  EXPECT_NE(parseError(sceneWithObject(
                           "    type: sphere\n"
                           "    center: [0, 0, 0]\n"
                           "    radius: 0.1\n"
                           "    albedo: [0.5, 0.5]\n"))
                .find("list of 3 numbers"),
            std::string::npos);
}

TEST(Scene, RejectsNonPositiveSizes) {
  const std::string error = parseError(sceneWithObject(
      "    type: sphere\n"
      "    center: [0, 0, 0]\n"
      "    radius: 0\n"                   // line 8
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(error.find("'objects[0].radius' (line 8)"), std::string::npos) << error;
  EXPECT_NE(error.find("positive"), std::string::npos) << error;
  const std::string cylinder = parseError(sceneWithObject(
      "    type: cylinder\n"
      "    center: [0, 0, 0]\n"
      "    axis: [0, 0, 1]\n"
      "    radius: 0.1\n"
      "    length: -0.5\n"                // line 10
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(cylinder.find("'objects[0].length' (line 10)"), std::string::npos) << cylinder;
  const std::string box = parseError(sceneWithObject(
      "    type: box\n"
      "    center: [0, 0, 0]\n"
      "    size: [0.1, 0, 0.1]\n"         // line 8
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(box.find("'objects[0].size' (line 8)"), std::string::npos) << box;
}

TEST(Scene, RejectsZeroDirections) {
  const std::string error = parseError(sceneWithObject(
      "    type: plane\n"
      "    point: [0, 0, 0]\n"
      "    normal: [0, 0, 0]\n"           // line 8
      "    albedo: [0.5, 0.5, 0.5]\n"));
  EXPECT_NE(error.find("'objects[0].normal' (line 8)"), std::string::npos) << error;
}

TEST(Scene, RejectsBadMedium) {
  const std::string base = "ambient: [0, 0, 0]\nobjects: []\n";
  const std::string type = parseError(
      "medium: {type: oil, attenuation_per_m: [0, 0, 0], backscatter: 0}\n" + base);
  EXPECT_NE(type.find("'medium.type' (line 1)"), std::string::npos) << type;
  const std::string attenuation = parseError(
      "medium:\n  type: water\n  attenuation_per_m: [0.1, -0.1, 0]\n  backscatter: 0\n" + base);
  EXPECT_NE(attenuation.find("'medium.attenuation_per_m' (line 3)"), std::string::npos)
      << attenuation;
  const std::string backscatter = parseError(
      "medium:\n  type: water\n  attenuation_per_m: [0, 0, 0]\n  backscatter: -1\n" + base);
  EXPECT_NE(backscatter.find("'medium.backscatter' (line 4)"), std::string::npos) << backscatter;
  const std::string missing = parseError("medium: {type: water, backscatter: 0}\n" + base);
  EXPECT_NE(missing.find("'medium.attenuation_per_m' is missing"), std::string::npos) << missing;
}

TEST(Scene, RejectsBadYamlSyntax) {
  const std::string error = parseError(
      "medium:\n"
      "  type: water\n"
      "  attenuation_per_m: [0.4, 0.07, 0.05\n"  // unclosed list
      "  backscatter: 0.02\n"
      "ambient: [0, 0, 0]\n");
  EXPECT_NE(error.find("test.yaml: not valid YAML at line"), std::string::npos) << error;
  const std::string nesting = parseError("medium:\n  type: water\n backscatter: 0.02\n");
  EXPECT_NE(nesting.find("line 3"), std::string::npos) << nesting;
}

// A temporary folder for mesh files, removed afterwards.
class SceneWithMesh : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "scanner_test_scene_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    fs::create_directory(dir_ / "models");
    std::ofstream(dir_ / "models" / "tri.stl") << "solid t\n"
                                                  "facet normal 0 0 1\n"
                                                  " outer loop\n"
                                                  "  vertex 0 0 0\n"
                                                  "  vertex 100 0 0\n"
                                                  "  vertex 0 200 0\n"
                                                  " endloop\n"
                                                  "endfacet\n"
                                                  "endsolid t\n";
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
};

TEST_F(SceneWithMesh, TransformsVerticesIntoScannerBase) {
  const std::string yaml =
      "medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
      "ambient: [0.02, 0.03, 0.04]\n"
      "objects:\n"
      "  - {type: mesh, name: part, file: models/tri.stl, scale: 0.001,\n"
      "     translation: [1.0, 2.0, 3.0], rpy_deg: [0, 0, 90], albedo: [0.6, 0.6, 0.6]}\n";
  const fs::path scene_path = dir_ / "scene.yaml";
  std::ofstream(scene_path) << yaml;
  const Scene scene = loadScene(scene_path.string());
  ASSERT_EQ(scene.objects.size(), 1u);
  const SceneObject& object = scene.objects[0];
  EXPECT_EQ(object.type, SceneObject::Type::kMesh);
  EXPECT_EQ(object.label, "objects[0] part (mesh)");
  ASSERT_TRUE(object.mesh);
  ASSERT_EQ(object.mesh->vertices.size(), 3u);
  ASSERT_EQ(object.mesh->triangles.size(), 1u);
  // p_base = Rz(90) * (0.001 * p_file) + t: file x -> base y, file y -> base -x.
  const Eigen::Vector3f expected[3] = {
      {1.0f, 2.0f, 3.0f}, {1.0f, 2.1f, 3.0f}, {0.8f, 2.0f, 3.0f}};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR((object.mesh->vertices[i] - expected[i]).norm(), 0.0, 1e-6) << i;
  }
}

TEST_F(SceneWithMesh, MissingMeshFileNamesKeyAndFile) {
  const std::string yaml =
      "medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
      "ambient: [0.02, 0.03, 0.04]\n"
      "objects:\n"
      "  - type: mesh\n"
      "    file: models/nothing.stl\n"  // line 5
      "    albedo: [0.6, 0.6, 0.6]\n";
  const std::string error = parseError(yaml, dir_.string());
  EXPECT_NE(error.find("'objects[0].file' (line 5)"), std::string::npos) << error;
  EXPECT_NE(error.find("nothing.stl: cannot open"), std::string::npos) << error;
}

std::vector<fs::path> shippedScenes() {
  std::vector<fs::path> paths;
  for (const auto& entry : fs::directory_iterator(kScenesDir)) {
    if (entry.path().extension() == ".yaml") paths.push_back(entry.path());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

TEST(ShippedScenes, AllLoad) {
  const std::vector<fs::path> paths = shippedScenes();
  EXPECT_GE(paths.size(), 3u);
  for (const fs::path& path : paths) {
    SCOPED_TRACE(path.string());
    Scene scene;
    ASSERT_NO_THROW(scene = loadScene(path.string()));
    EXPECT_FALSE(scene.objects.empty());
    EXPECT_EQ(scene.medium.type, "water");
    for (const SceneObject& object : scene.objects) {
      if (object.type == SceneObject::Type::kMesh) {
        ASSERT_TRUE(object.mesh);
        EXPECT_GT(object.mesh->triangles.size(), 100u) << object.label;
      }
    }
  }
}

// The presets differ only in the water: the same objects, so results compare across them.
TEST(ShippedScenes, TankPresetsShareTheirObjects) {
  const Scene clear = loadScene(kScenesDir + "/tank_clear.yaml");
  for (const char* name : {"tank_coastal.yaml", "tank_turbid.yaml"}) {
    SCOPED_TRACE(name);
    const Scene other = loadScene(kScenesDir + "/" + name);
    ASSERT_EQ(other.objects.size(), clear.objects.size());
    for (size_t i = 0; i < clear.objects.size(); ++i) {
      const SceneObject& a = clear.objects[i];
      const SceneObject& b = other.objects[i];
      EXPECT_EQ(a.label, b.label);
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.center, b.center) << a.label;
      EXPECT_EQ(a.normal, b.normal) << a.label;
      EXPECT_EQ(a.size, b.size) << a.label;
      EXPECT_EQ(a.rotation, b.rotation) << a.label;
      EXPECT_EQ(a.radius, b.radius) << a.label;
      EXPECT_EQ(a.length, b.length) << a.label;
      EXPECT_EQ(a.albedo, b.albedo) << a.label;
    }
    // Murkier water: every channel attenuates and scatters at least as much as in clear water.
    for (int c = 0; c < 3; ++c) {
      EXPECT_GT(other.medium.attenuation_per_m[c], clear.medium.attenuation_per_m[c]);
    }
    EXPECT_GT(other.medium.backscatter, clear.medium.backscatter);
  }
}

// Every target of the tank lies inside the tank and reaches into the band of heights that the
// camera sees at its range: tilted 15 degrees down with +-11.5 degrees vertical field in water,
// it sees z from -tan(3.5 deg) R to -tan(26.5 deg) R at horizontal range R.
TEST(ShippedScenes, TankTargetsAreInView) {
  const Scene scene = loadScene(kScenesDir + "/tank_clear.yaml");
  int targets = 0;
  for (const SceneObject& object : scene.objects) {
    SCOPED_TRACE(object.label);
    if (object.type == SceneObject::Type::kPlane) continue;
    ++targets;
    Point3 lo = object.center;
    Point3 hi = object.center;
    if (object.type == SceneObject::Type::kMesh) {
      lo = hi = object.mesh->vertices.front().cast<double>();
      for (const Eigen::Vector3f& v : object.mesh->vertices) {
        lo = lo.cwiseMin(v.cast<double>());
        hi = hi.cwiseMax(v.cast<double>());
      }
    } else {
      Vector3 half = Vector3::Constant(object.radius);  // sphere
      if (object.type == SceneObject::Type::kBox) {
        half = 0.5 * object.rotation.cwiseAbs() * object.size;
      } else if (object.type == SceneObject::Type::kCylinder) {
        const Vector3 axis = object.normal;
        for (int i = 0; i < 3; ++i) {
          half[i] = object.radius * std::sqrt(1.0 - axis[i] * axis[i]) +
                    0.5 * object.length * std::abs(axis[i]);
        }
      }
      lo -= half;
      hi += half;
    }
    EXPECT_GT(lo.x(), -4.5);
    EXPECT_LT(hi.x(), 4.5);
    EXPECT_GT(lo.y(), -4.0);
    EXPECT_LT(hi.y(), 4.0);
    EXPECT_GE(lo.z(), -1.2 - 1e-6);  // not sunk into the floor
    const double range = 0.5 * (lo + hi).head<2>().norm();
    EXPECT_GT(range, 0.5);
    const double band_top = -std::tan(degToRad(3.5)) * range;
    const double band_bottom = -std::tan(degToRad(26.5)) * range;
    EXPECT_LT(lo.z(), band_top);
    EXPECT_GT(hi.z(), band_bottom);
  }
  EXPECT_GE(targets, 10);
}

// The amphora is closed and wound counter-clockwise seen from outside (positive volume).
TEST(ShippedScenes, AmphoraIsClosedAndOutwardFacing) {
  const Mesh mesh = loadMeshFile(kScenesDir + "/models/amphora.ply");
  double volume6 = 0.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[t[2]].cast<double>();
    volume6 += a.dot(b.cross(c));
  }
  const double litres = volume6 / 6.0 * 1e-6;  // mm^3 to litres
  EXPECT_GT(litres, 5.0);
  EXPECT_LT(litres, 12.0);
  // Closed: every edge is shared by exactly two triangles, once in each direction.
  std::map<std::pair<int, int>, int> edges;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  }
  for (const auto& [edge, count] : edges) {
    EXPECT_EQ(count, 1);
    EXPECT_EQ(edges.count({edge.second, edge.first}), 1u);
  }
}

}  // namespace
}  // namespace sim
}  // namespace scanner
