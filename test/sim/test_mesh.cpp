#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "scanner/core/yaml_strict.h"
#include "scanner/sim/mesh_intersector.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

namespace fs = std::filesystem;

// Builds binary file contents in little-endian byte order, whatever the host's.
class Bytes {
 public:
  Bytes& text(const std::string& s) {
    data_ += s;
    return *this;
  }
  template <typename T>
  Bytes& put(T value) {
    uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof(T));
    for (size_t i = 0; i < sizeof(T); ++i) data_.push_back(static_cast<char>(bits >> (8 * i)));
    return *this;
  }
  const std::string& str() const { return data_; }

 private:
  std::string data_;
};

class MeshFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "scanner_test_mesh_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& contents) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << contents;
    return path;
  }

  // The ConfigError message of loading the file, or "" when it loads.
  static std::string loadError(const std::string& path) {
    try {
      loadMeshFile(path);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

void expectVertex(const Mesh& mesh, size_t i, float x, float y, float z) {
  ASSERT_LT(i, mesh.vertices.size());
  EXPECT_FLOAT_EQ(mesh.vertices[i].x(), x) << "vertex " << i;
  EXPECT_FLOAT_EQ(mesh.vertices[i].y(), y) << "vertex " << i;
  EXPECT_FLOAT_EQ(mesh.vertices[i].z(), z) << "vertex " << i;
}

// Five vertices carrying normals and colours, a quad and a triangle, and an element the loader
// must skip.
const char kAsciiPly[] =
    "ply\r\n"
    "format ascii 1.0\r\n"
    "comment exported by a test\r\n"
    "element vertex 5\r\n"
    "property float x\r\n"
    "property float nx\r\n"
    "property float y\r\n"
    "property float z\r\n"
    "property uchar red\r\n"
    "element face 2\r\n"
    "property list uchar int vertex_indices\r\n"
    "property int flags\r\n"
    "element edge 1\r\n"
    "property int vertex1\r\n"
    "property int vertex2\r\n"
    "end_header\r\n"
    "0 9 0 0 255\r\n"
    "1 9 0 0 255\r\n"
    "1 9 1 0 255\r\n"
    "0 9 1 0.5 255\r\n"
    "2.5 9 -1e-1 +3 255\r\n"
    "4 0 1 2 3 7\r\n"
    "3 1 4 2 7\r\n"
    "0 1\r\n";

TEST_F(MeshFiles, ReadsAsciiPly) {
  const Mesh mesh = loadMeshFile(write("a.ply", kAsciiPly));
  ASSERT_EQ(mesh.vertices.size(), 5u);
  ASSERT_EQ(mesh.triangles.size(), 3u);  // the quad is split into two
  expectVertex(mesh, 0, 0, 0, 0);
  expectVertex(mesh, 3, 0, 1, 0.5f);
  expectVertex(mesh, 4, 2.5f, -0.1f, 3);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(mesh.triangles[2], Eigen::Vector3i(1, 4, 2));
}

TEST_F(MeshFiles, ReadsBinaryPlyWithFloatsAndExtraProperties) {
  Bytes b;
  b.text(
      "ply\nformat binary_little_endian 1.0\n"
      "element vertex 4\n"
      "property float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty short extra\n"
      "element material 1\nproperty list uchar float coefficients\n"
      "element face 2\nproperty uchar kind\nproperty list uchar int vertex_indices\n"
      "end_header\n");
  const float vertices[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 2, 0}, {0, 2, -3.25f}};
  for (const auto& v : vertices) {
    b.put(v[0]).put(v[1]).put(v[2]).put<uint8_t>(1).put<uint8_t>(2).put<uint8_t>(3);
    b.put<int16_t>(-7);
  }
  b.put<uint8_t>(3).put(0.5f).put(0.25f).put(1.0f);
  b.put<uint8_t>(9).put<uint8_t>(3).put<int32_t>(0).put<int32_t>(1).put<int32_t>(2);
  b.put<uint8_t>(9).put<uint8_t>(3).put<int32_t>(0).put<int32_t>(2).put<int32_t>(3);
  const Mesh mesh = loadMeshFile(write("b.ply", b.str()));
  ASSERT_EQ(mesh.vertices.size(), 4u);
  ASSERT_EQ(mesh.triangles.size(), 2u);
  expectVertex(mesh, 2, 1, 2, 0);
  expectVertex(mesh, 3, 0, 2, -3.25f);
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(0, 2, 3));
}

TEST_F(MeshFiles, ReadsBinaryPlyWithDoublesAndIntCounts) {
  Bytes b;
  b.text(
      "ply\nformat binary_little_endian 1.0\n"
      "element vertex 4\n"
      "property double z\nproperty double y\nproperty float confidence\nproperty double x\n"
      "element face 1\nproperty list int uint vertex_index\n"
      "end_header\n");
  const double vertices[4][3] = {{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.2, 0.3}, {0, 0.2, 0.3}};
  for (const auto& v : vertices) b.put(v[2]).put(v[1]).put(0.9f).put(v[0]);
  b.put<int32_t>(4).put<uint32_t>(3).put<uint32_t>(2).put<uint32_t>(1).put<uint32_t>(0);
  const Mesh mesh = loadMeshFile(write("d.PLY", b.str()));
  ASSERT_EQ(mesh.vertices.size(), 4u);
  ASSERT_EQ(mesh.triangles.size(), 2u);
  expectVertex(mesh, 2, 0.1f, 0.2f, 0.3f);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(3, 2, 1));
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(3, 1, 0));
}

TEST_F(MeshFiles, ReadsAsciiStl) {
  const Mesh mesh = loadMeshFile(write("a.stl",
                                       "solid my part\n"
                                       "  facet normal 0 0 1\n"
                                       "    outer loop\n"
                                       "      vertex 0 0 0\n"
                                       "      vertex 1 0 0\n"
                                       "      vertex 1 1 0\n"
                                       "    endloop\n"
                                       "  endfacet\n"
                                       "  facet normal 0 0 1\n"
                                       "    outer loop\n"
                                       "      vertex 0 0 0\n"
                                       "      vertex 1 1 0\n"
                                       "      vertex -1.5e-1 1 2.5E+0\n"
                                       "    endloop\n"
                                       "  endfacet\n"
                                       "endsolid my part\n"));
  ASSERT_EQ(mesh.vertices.size(), 6u);
  ASSERT_EQ(mesh.triangles.size(), 2u);
  expectVertex(mesh, 1, 1, 0, 0);
  expectVertex(mesh, 5, -0.15f, 1, 2.5f);
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(3, 4, 5));
}

Bytes binaryStl(const std::vector<std::array<float, 9>>& triangles) {
  Bytes b;
  // Many exporters start the binary header with "solid" too; the size decides.
  std::string header = "solid exported as binary";
  header.resize(80, ' ');
  b.text(header).put<uint32_t>(static_cast<uint32_t>(triangles.size()));
  for (const auto& t : triangles) {
    b.put(0.0f).put(0.0f).put(1.0f);
    for (float f : t) b.put(f);
    b.put<uint16_t>(0);
  }
  return b;
}

TEST_F(MeshFiles, ReadsBinaryStl) {
  const Bytes b = binaryStl({{0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 4.5f}});
  ASSERT_EQ(b.str().size(), 84u + 2 * 50u);
  const Mesh mesh = loadMeshFile(write("b.stl", b.str()));
  ASSERT_EQ(mesh.vertices.size(), 6u);
  ASSERT_EQ(mesh.triangles.size(), 2u);
  expectVertex(mesh, 2, 1, 1, 0);
  expectVertex(mesh, 5, 0, 1, 4.5f);
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(3, 4, 5));
}

TEST_F(MeshFiles, RejectsTruncatedFiles) {
  const std::string ascii_ply(kAsciiPly);
  const std::string cut_ply = write("cut.ply", ascii_ply.substr(0, ascii_ply.find("3 1 4 2")));
  std::string error = loadError(cut_ply);
  EXPECT_NE(error.find(cut_ply + ": the file is truncated"), std::string::npos) << error;
  EXPECT_NE(error.find("element 'face' 1"), std::string::npos) << error;

  Bytes b;
  b.text("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
         "property float y\nproperty float z\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n");
  for (int i = 0; i < 8; ++i) b.put(1.0f);  // one float short of three vertices
  error = loadError(write("cut_binary.ply", b.str()));
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  EXPECT_NE(error.find("element 'vertex' 2"), std::string::npos) << error;

  const std::string stl =
      binaryStl({{0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 0}}).str();
  error = loadError(write("cut.stl", stl.substr(0, stl.size() - 10)));
  EXPECT_NE(error.find("declares 2 triangles, which take 184 bytes, but the file has 174"),
            std::string::npos)
      << error;

  error = loadError(write("cut_ascii.stl",
                          "solid s\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n"
                          "  vertex 1 0 0\n"));
  EXPECT_NE(error.find("truncated: it ends inside facet 0"), std::string::npos) << error;
  error = loadError(write("no_end.stl",
                          "solid s\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n"
                          "  vertex 1 0 0\n vertex 1 1 0\n endloop\nendfacet\n"));
  EXPECT_NE(error.find("without 'endsolid'"), std::string::npos) << error;

  error = loadError(write("header_only.ply", "ply\nformat ascii 1.0\nelement vertex 3\n"));
  EXPECT_NE(error.find("no 'end_header'"), std::string::npos) << error;
}

TEST_F(MeshFiles, RejectsBadContents) {
  const std::string out_of_range = write("range.ply",
                                         "ply\nformat ascii 1.0\nelement vertex 3\n"
                                         "property float x\nproperty float y\nproperty float z\n"
                                         "element face 1\nproperty list uchar int vertex_indices\n"
                                         "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  std::string error = loadError(out_of_range);
  EXPECT_NE(error.find(out_of_range + ": face 0 uses vertex index 3, but there are only 3"),
            std::string::npos)
      << error;

  error = loadError(write("big_endian.ply",
                          "ply\nformat binary_big_endian 1.0\nelement vertex 0\nend_header\n"));
  EXPECT_NE(error.find("'binary_big_endian' is not supported"), std::string::npos) << error;

  error = loadError(write("no_faces.ply",
                          "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                          "property float y\nproperty float z\nend_header\n0 0 0\n"));
  EXPECT_NE(error.find("no 'face' element"), std::string::npos) << error;

  error = loadError(write("word.ply",
                          "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                          "property float y\nproperty float z\nelement face 0\n"
                          "property list uchar int vertex_indices\nend_header\n0 zero 0\n"));
  EXPECT_NE(error.find("'zero' at line 10"), std::string::npos) << error;

  error = loadError(write("bad.stl", "solid s\nfacet normal 0 0 1\n inner loop\n"));
  EXPECT_NE(error.find("line 3: expected 'outer' but found 'inner'"), std::string::npos) << error;

  const std::string missing = (dir_ / "missing.stl").string();
  error = loadError(missing);
  EXPECT_NE(error.find(missing + ": cannot open"), std::string::npos) << error;

  error = loadError(write("part.obj", "v 0 0 0\n"));
  EXPECT_NE(error.find("unsupported mesh format '.obj'"), std::string::npos) << error;

  error = loadError(write("empty.stl", binaryStl({}).str()));
  EXPECT_NE(error.find("contains no triangles"), std::string::npos) << error;
}

// The unit cube [lo, lo + 1]^3, wound counter-clockwise seen from outside.
Mesh unitCube(const Eigen::Vector3f& lo) {
  Mesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.push_back(lo + Eigen::Vector3f(i & 1, (i >> 1) & 1, (i >> 2) & 1));
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.emplace_back(q[0], q[1], q[2]);
    mesh.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return mesh;
}

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(MeshIntersector, HitsTheCubeAtTheRightDistanceAndNormal) {
  const Mesh empty;
  const Mesh cube = unitCube(Eigen::Vector3f(1.5f, -0.5f, -0.5f));  // x from 1.5 to 2.5
  const MeshIntersector intersector({&empty, &cube});
  ASSERT_FALSE(intersector.empty());

  int index = -7;
  const Ray along_x{Point3::Zero(), Vector3::UnitX()};
  auto hit = intersector.intersect(along_x, 0.0, kInf, &index);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, 1.5, 1e-12);
  EXPECT_NEAR((hit->normal - Vector3(-1, 0, 0)).norm(), 0.0, 1e-12);
  EXPECT_EQ(index, 1);  // the empty mesh keeps its place in the list

  // From inside, the far face; its normal still faces the ray's origin.
  hit = intersector.intersect(Ray{Point3(2.0, 0.1, 0.2), Vector3::UnitX()}, 0.0, kInf, nullptr);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, 0.5, 1e-12);
  EXPECT_NEAR((hit->normal - Vector3(-1, 0, 0)).norm(), 0.0, 1e-12);

  // t_min past the near face finds the far one; t_max before the near face finds nothing.
  hit = intersector.intersect(along_x, 1.6, kInf, nullptr);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, 2.5, 1e-12);
  EXPECT_FALSE(intersector.intersect(along_x, 0.0, 1.4, &index).has_value());
  EXPECT_EQ(index, -1);

  // An oblique ray onto the top face z = 0.5, reached at the point (2.0, 0.3, 0.5).
  const Point3 origin(0.2, -0.3, 1.4);
  const Vector3 direction = (Point3(2.0, 0.3, 0.5) - origin).normalized();
  hit = intersector.intersect(Ray{origin, direction}, 0.0, kInf, nullptr);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, (Point3(2.0, 0.3, 0.5) - origin).norm(), 1e-9);
  EXPECT_NEAR((hit->normal - Vector3::UnitZ()).norm(), 0.0, 1e-12);

  // Aimed away, or passing beside.
  EXPECT_FALSE(intersector.intersect(Ray{Point3::Zero(), -Vector3::UnitX()}, 0.0, kInf, nullptr));
  EXPECT_FALSE(
      intersector.intersect(Ray{Point3(0, 0.6, 0), Vector3::UnitX()}, 0.0, kInf, nullptr));
}

TEST(MeshIntersector, ReportsWhichMeshWasHit) {
  const Mesh near_cube = unitCube(Eigen::Vector3f(1.0f, -0.5f, -0.5f));
  const Mesh far_cube = unitCube(Eigen::Vector3f(4.0f, -0.5f, -0.5f));
  const MeshIntersector intersector({&far_cube, &near_cube});
  int index = -1;
  const Ray along_x{Point3::Zero(), Vector3::UnitX()};
  ASSERT_TRUE(intersector.intersect(along_x, 0.0, kInf, &index));
  EXPECT_EQ(index, 1);
  const auto hit = intersector.intersect(along_x, 2.5, kInf, &index);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->t, 4.0, 1e-12);
  EXPECT_EQ(index, 0);
}

TEST(MeshIntersector, Occluded) {
  const Mesh cube = unitCube(Eigen::Vector3f(1.5f, -0.5f, -0.5f));
  const MeshIntersector intersector({&cube});
  const Ray along_x{Point3::Zero(), Vector3::UnitX()};
  EXPECT_TRUE(intersector.occluded(along_x, 0.0, 2.0));
  EXPECT_TRUE(intersector.occluded(along_x, 0.0, kInf));
  EXPECT_FALSE(intersector.occluded(along_x, 0.0, 1.4));
  EXPECT_FALSE(intersector.occluded(along_x, 2.6, kInf));
  EXPECT_FALSE(intersector.occluded(Ray{Point3::Zero(), -Vector3::UnitX()}, 0.0, kInf));
  EXPECT_FALSE(intersector.occluded(Ray{Point3(0, 0, 0.6), Vector3::UnitX()}, 0.0, kInf));
}

TEST(MeshIntersector, EmptyListHitsNothing) {
  const MeshIntersector intersector({});
  EXPECT_TRUE(intersector.empty());
  int index = 3;
  EXPECT_FALSE(intersector.intersect(Ray{}, 0.0, kInf, &index).has_value());
  EXPECT_EQ(index, -1);
  EXPECT_FALSE(intersector.occluded(Ray{}, 0.0, kInf));
}

TEST(MeshIntersector, RejectsIndicesOutOfRange) {
  Mesh bad = unitCube(Eigen::Vector3f::Zero());
  bad.triangles.back() = Eigen::Vector3i(0, 1, 8);
  EXPECT_THROW(MeshIntersector({&bad}), std::invalid_argument);
}

// Queries on the committed scene from several threads give the single-threaded answers.
TEST(MeshIntersector, ConcurrentQueriesAgree) {
  const Mesh cube = unitCube(Eigen::Vector3f(1.5f, -0.5f, -0.5f));
  const MeshIntersector intersector({&cube});
  auto distance = [&](int i) {
    const double angle = 0.4 * (i % 101) / 100.0 - 0.2;
    const Ray ray{Point3::Zero(), Vector3(std::cos(angle), std::sin(angle), 0.0)};
    const auto hit = intersector.intersect(ray, 0.0, kInf, nullptr);
    return hit ? hit->t : -1.0;
  };
  std::vector<double> expected(2000);
  for (int i = 0; i < 2000; ++i) expected[i] = distance(i);
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k) {
    threads.emplace_back([&, k] {
      for (int i = 0; i < 2000; ++i) mismatches[k] += distance(i) != expected[i];
    });
  }
  for (auto& t : threads) t.join();
  for (int k = 0; k < 4; ++k) EXPECT_EQ(mismatches[k], 0);
  EXPECT_NEAR(expected[50], 1.5, 1e-12);  // angle 0
}

}  // namespace
}  // namespace sim
}  // namespace scanner
