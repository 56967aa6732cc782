// The cloud files: PLY and PCD written and read back bit for bit, foreign PLYs, damaged files.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "scanner/core/scan_cloud.h"

namespace scanner {
namespace {

std::vector<ScanPoint> randomPoints(size_t n) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-4.f, 4.f);
  std::vector<ScanPoint> points(n);
  for (size_t i = 0; i < n; ++i) {
    points[i] = {u(rng), u(rng), u(rng), 10.f + u(rng), 0.5f + u(rng) / 10, static_cast<int32_t>(i % 2),
                 1797133188.25 + 0.05 * static_cast<double>(i)};
  }
  return points;
}

std::string tempPath(const std::string& name) {
  return ::testing::TempDir() + "/scanner_test_" + name;
}

TEST(ScanCloud, PlyRoundTripIsExact) {
  const auto points = randomPoints(1000);
  const std::string path = tempPath("cloud.ply");
  savePly(path, points);
  const auto back = loadPly(path);
  ASSERT_EQ(back.size(), points.size());
  EXPECT_EQ(std::memcmp(back.data(), points.data(), points.size() * sizeof(ScanPoint)), 0);
  std::ifstream part(path + ".part");
  EXPECT_FALSE(part.good()) << "the temporary file is renamed, not left behind";
}

TEST(ScanCloud, PcdHasTheDeclaredLayout) {
  const auto points = randomPoints(10);
  const std::string path = tempPath("cloud.pcd");
  savePcd(path, points);
  std::ifstream in(path, std::ios::binary);
  std::string line, header;
  while (std::getline(in, line)) {
    header += line + "\n";
    if (line.rfind("DATA", 0) == 0) break;
  }
  EXPECT_NE(header.find("FIELDS x y z intensity quality laser_id time"), std::string::npos);
  EXPECT_NE(header.find("POINTS 10\n"), std::string::npos);
  std::vector<ScanPoint> back(10);
  in.read(reinterpret_cast<char*>(back.data()), 10 * sizeof(ScanPoint));
  ASSERT_TRUE(in.good());
  EXPECT_EQ(back[7].time, points[7].time);
  EXPECT_EQ(back[3].x, points[3].x);
  in.get();
  EXPECT_TRUE(in.eof());
}

TEST(ScanCloud, ReadsAForeignAsciiPlyWithDoubleCoordinates) {
  const std::string path = tempPath("ascii.ply");
  std::ofstream(path) << "ply\nformat ascii 1.0\ncomment other tool\nelement vertex 2\n"
                         "property double x\nproperty double y\nproperty double z\n"
                         "property uchar red\nelement face 0\nproperty list uchar int vertex_indices\n"
                         "end_header\n1.5 2 3 255\n-1 0.25 7 0\n";
  const auto points = loadPly(path);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_FLOAT_EQ(points[1].y, 0.25f);
  EXPECT_FLOAT_EQ(points[0].z, 3.f);
  EXPECT_EQ(points[0].laser_id, -1);  // absent: the default
}

TEST(ScanCloud, ATruncatedOrForeignFileIsAClearError) {
  const auto points = randomPoints(100);
  const std::string path = tempPath("trunc.ply");
  savePly(path, points);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    bytes = ss.str();
  }
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() - 100);
  try {
    loadPly(path);
    FAIL() << "a truncated file was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ends after 96 of 100 vertices"), std::string::npos)
        << e.what();
  }
  std::ofstream(tempPath("not.ply")) << "solid cube\n";
  EXPECT_THROW(loadPly(tempPath("not.ply")), std::runtime_error);
  EXPECT_THROW(loadPly(tempPath("missing.ply")), std::runtime_error);
  EXPECT_THROW(savePly("/dev/null/x.ply", points), std::runtime_error);  // under a file
}

}  // namespace
}  // namespace scanner
