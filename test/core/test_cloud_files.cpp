// The cloud files: each name written in the format its extension says (PLY, PCD, LAS 1.4), LAS
// read back by our reader and by an independent one (laspy, from PyPI, in the venv
// scripts/python_deps.sh makes), a real cloud converted, and names that cannot be written.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "scanner/core/cloud_files.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/las_file.h"
#include "scanner/core/scan_files.h"
#include "scanner/core/scan_frames.h"
#include "../support/cloud_agreement.h"
#include "../support/real_data.h"
#include "../support/tool_run.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;
using test_support::realData;

// Points spread over a few metres with every field set; times from `t0` (a wall clock or a
// simulated one).
std::vector<ScanPoint> somePoints(double t0, size_t n = 5000) {
  std::vector<ScanPoint> points(n);
  for (size_t i = 0; i < n; ++i) {
    ScanPoint& p = points[i];
    const double a = 0.0037 * static_cast<double>(i);
    p.x = static_cast<float>(-1.2 + 2.5 * std::cos(a) + 1e-5 * static_cast<double>(i % 7));
    p.y = static_cast<float>(0.4 + 1.7 * std::sin(1.3 * a));
    p.z = static_cast<float>(-3.05 + 0.001 * static_cast<double>(i));
    p.intensity = static_cast<float>(2.0 + 0.37 * static_cast<double>(i % 400));
    p.quality = static_cast<float>((i % 101) / 100.0);
    p.laser_id = static_cast<int32_t>(i % 54);
    p.time = t0 + 0.0243902 * static_cast<double>(i / 100);
  }
  return points;
}

std::string firstBytes(const std::string& path, size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string s(n, '\0');
  in.read(&s[0], static_cast<std::streamsize>(n));
  return s.substr(0, static_cast<size_t>(in.gcount()));
}

void writeCsv(const std::string& path, const std::vector<ScanPoint>& points) {
  FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr) << path;
  for (const ScanPoint& p : points) {
    std::fprintf(f, "%.9g,%.9g,%.9g,%.9g,%.9g,%d,%.17g\n", p.x, p.y, p.z, p.intensity, p.quality,
                 p.laser_id, p.time);
  }
  std::fclose(f);
}

// The venv's python (scripts/python_deps.sh), or "" when it is not there.
std::string venvPython() {
  const char* venv = std::getenv("SCANNER_PYVENV");
  std::string folder;
  if (venv) {
    folder = venv;
  } else if (const char* cache = std::getenv("XDG_CACHE_HOME")) {
    folder = std::string(cache) + "/scanner/pyvenv";
  } else if (const char* home = std::getenv("HOME")) {
    folder = std::string(home) + "/.cache/scanner/pyvenv";
  }
  const std::string python = folder + "/bin/python3";
  return fs::exists(python) ? python : "";
}

class CloudFiles : public test_support::ToolTest {
 protected:
  CloudFiles() : ToolTest(SCANNER_CONVERT_CLOUD, "cloud_files_test") {}
  // laspy's verdict on a LAS file and the points written into it: check_las.py's exit status.
  void expectLaspyAgrees(const std::string& las, const std::vector<ScanPoint>& points) {
    const std::string python = venvPython();
    ASSERT_FALSE(python.empty())
        << "no venv with laspy: run scripts/python_deps.sh (scripts/test.sh does)";
    writeCsv(path("points.csv"), points);
    const std::string script = std::string(SCANNER_SOURCE_DIR) + "/test/core/check_las.py";
    const std::string out = path("laspy.txt");
    const int status = std::system((python + " " + script + " " + las + " " + path("points.csv") +
                                    " >" + out + " 2>&1").c_str());
    std::stringstream said;
    said << std::ifstream(out).rdbuf();
    EXPECT_EQ(status, 0) << said.str();
    EXPECT_NE(said.str().find("every field as written"), std::string::npos) << said.str();
  }
};

TEST_F(CloudFiles, LasHeaderAndPointsReadBackToTheFilesPrecision) {
  const std::vector<ScanPoint> points = somePoints(12.5);  // simulated time
  const std::string file = path("scan.las");
  saveLas(file, points);
  const LasHeader h = readLasHeader(file);
  EXPECT_EQ(h.version_major, 1);
  EXPECT_EQ(h.version_minor, 4);
  EXPECT_EQ(h.point_format, 6);
  EXPECT_EQ(h.record_length, 42);  // format 6's 30 bytes and three extra bytes attributes
  EXPECT_EQ(h.points, points.size());
  EXPECT_EQ(h.legacy_points, 0u);  // as format 6 requires
  EXPECT_EQ(h.global_encoding & 1, 0);  // scan time, not GPS time
  EXPECT_NE(h.global_encoding & 16, 0);  // WKT, as format 6 requires
  EXPECT_EQ(fs::file_size(file), h.offset_to_points + points.size() * 42);
  const std::vector<ScanPoint> back = loadLas(file);
  ASSERT_EQ(back.size(), points.size());
  double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
  for (size_t i = 0; i < points.size(); ++i) {
    const double a[3] = {points[i].x, points[i].y, points[i].z};
    const double b[3] = {back[i].x, back[i].y, back[i].z};
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(b[k], a[k], 0.5e-4 + 1e-6) << i;  // half the 0.1 mm scale, and float storage
      lo[k] = std::min(lo[k], b[k]);
      hi[k] = std::max(hi[k], b[k]);
    }
    EXPECT_EQ(back[i].intensity, points[i].intensity);
    EXPECT_EQ(back[i].quality, points[i].quality);
    EXPECT_EQ(back[i].laser_id, points[i].laser_id);
    EXPECT_EQ(back[i].time, points[i].time);
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(h.min[k], lo[k], 1e-6);
    EXPECT_NEAR(h.max[k], hi[k], 1e-6);
    EXPECT_EQ(h.scale[k], 1e-4);
    EXPECT_EQ(h.offset[k], std::floor(h.min[k] + 0.5e-4));  // whole metres below the cloud
  }
}

TEST_F(CloudFiles, LaspyReadsTheSamePointsAndHeader) {
  // A wall clock (ROS time in 2026): written as adjusted standard GPS time.
  const std::vector<ScanPoint> wall = somePoints(1766663000.25);
  saveLas(path("wall.las"), wall);
  EXPECT_NE(readLasHeader(path("wall.las")).global_encoding & 1, 0);
  EXPECT_EQ(loadLas(path("wall.las"))[4321].time, wall[4321].time);
  expectLaspyAgrees(path("wall.las"), wall);
  const std::vector<ScanPoint> simulated = somePoints(3.0);
  saveLas(path("sim.las"), simulated);
  expectLaspyAgrees(path("sim.las"), simulated);
  saveLas(path("empty.las"), {});
  EXPECT_EQ(readLasHeader(path("empty.las")).points, 0u);
  expectLaspyAgrees(path("empty.las"), {});
}

// Real clouds from other scanners: PCL's bunny (PCD) and a Stanford range scan (ascii PLY with
// its range grid), each converted to LAS by the tool and read by laspy, then back to PLY.
TEST_F(CloudFiles, RealCloudsConvertedToLasReadTheSameInLaspy) {
  SCANNER_NEEDS_REAL_DATA(realData("pcl_bunny"));
  SCANNER_NEEDS_REAL_DATA(realData("stanford_bunny"));
  const std::string sources[] = {realData("pcl_bunny") + "/bun0.pcd",
                                 realData("stanford_bunny") + "/scans/bun000.ply"};
  const size_t least[] = {300, 30000};
  for (int s = 0; s < 2; ++s) {
    SCOPED_TRACE(sources[s]);
    std::string out;
    ASSERT_EQ(run(sources[s] + " " + path("real.las"), &out), 0) << out;
    const std::vector<ScanPoint> original = loadCloud(sources[s]);
    ASSERT_GT(original.size(), least[s]);
    EXPECT_NE(out.find(std::to_string(original.size()) + " points"), std::string::npos) << out;
    expectLaspyAgrees(path("real.las"), original);
    // And back: LAS to PLY keeps the points to the LAS file's precision.
    ASSERT_EQ(run(path("real.las") + " " + path("back.ply"), &out), 0) << out;
    EXPECT_LE(test_support::largestCoordinateDifference(loadPly(path("back.ply")), original),
              0.5e-4 + 1e-6);
  }
}

// The tools that take others' scans (register_scans, compare_to_reference) read LAS as well.
TEST_F(CloudFiles, ALasScanIsReadWhereverAPlyOrPcdIs) {
  SCANNER_NEEDS_REAL_DATA(realData("pcl_bunny"));
  const std::string bunny = realData("pcl_bunny") + "/bun4.pcd";
  std::string out;
  ASSERT_EQ(run(bunny + " " + path("bun4.las"), &out), 0) << out;
  const ScanFile pcd = loadScanFile(bunny), las = loadScanFile(path("bun4.las"));
  EXPECT_EQ(las.format, "LAS");
  ASSERT_EQ(las.points.size(), pcd.points.size());
  for (size_t i = 0; i < las.points.size(); ++i) {
    EXPECT_LE((las.points[i] - pcd.points[i]).cwiseAbs().maxCoeff(), 0.5e-4 + 1e-6) << i;
  }
}

TEST_F(CloudFiles, EachNameIsWrittenInTheFormatItsExtensionSays) {
  const std::vector<ScanPoint> points = somePoints(1.0, 100);
  saveCloud(path("a.ply"), points);
  saveCloud(path("a.pcd"), points);
  saveCloud(path("a.las"), points);
  saveCloud(path("b.LAS"), points);
  EXPECT_EQ(firstBytes(path("a.ply"), 3), "ply");
  EXPECT_EQ(firstBytes(path("a.pcd"), 6), "# .PCD");
  EXPECT_EQ(firstBytes(path("a.las"), 4), "LASF");
  EXPECT_EQ(firstBytes(path("b.LAS"), 4), "LASF");
  for (const char* name : {"a.ply", "a.pcd", "a.las"}) {
    const std::vector<ScanPoint> back = loadCloud(path(name));
    ASSERT_EQ(back.size(), points.size()) << name;
    EXPECT_NEAR(back[57].z, points[57].z, 0.5e-4 + 1e-6) << name;
    EXPECT_EQ(back[57].laser_id, points[57].laser_id) << name;
    EXPECT_EQ(back[57].time, points[57].time) << name;
  }
  // What the accumulator and reconstruct_bag save: the LAS, a PCD beside it and the frames.
  const std::string message = saveScanCloud(path("scan.las"), points, {}, {}, true);
  EXPECT_EQ(firstBytes(path("scan.las"), 4), "LASF");
  EXPECT_EQ(firstBytes(path("scan.pcd"), 6), "# .PCD");
  EXPECT_TRUE(fs::exists(framesPathFor(path("scan.las"))));
  EXPECT_NE(message.find("saved 100 points to " + path("scan.las")), std::string::npos) << message;
}

TEST_F(CloudFiles, NamesThatCannotBeWrittenSayWhyBeforeAnythingIsWritten) {
  for (const std::string name : {"scan.xyz", "scan", "scan.laz"}) {
    try {
      prepareCloudOutput(path(name), "the cloud");
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path(name)), std::string::npos) << what;
      for (const char* ext : {".ply", ".pcd", ".las"}) {
        EXPECT_NE(what.find(ext), std::string::npos) << what;
      }
    }
    EXPECT_THROW(saveScanCloud(path(name), somePoints(1.0, 10), {}, {}, true),
                 std::invalid_argument);
    EXPECT_FALSE(fs::exists(path(name))) << name;
  }
  // A LAS path under a file: no folder can be made there.
  try {
    saveScanCloud("/dev/null/scan.las", somePoints(1.0, 10), {}, {}, true);
    ADD_FAILURE() << "saved under /dev/null";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/null"), std::string::npos) << e.what();
  }
  std::string out;
  EXPECT_EQ(run(realData("pcl_bunny") + "/bun0.pcd " + path("bun0.xyz"), &out), 2);
  EXPECT_NE(out.find(".las"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(path("bun0.xyz")));
  EXPECT_EQ(run(path("missing.ply") + " " + path("out.las"), &out), 2);
  EXPECT_NE(out.find("missing.ply"), std::string::npos) << out;
  // Not LAS at all, and LAS cut off before its points.
  saveLas(path("cut.las"), somePoints(1.0, 100));
  fs::resize_file(path("cut.las"), fs::file_size(path("cut.las")) - 100);
  EXPECT_THROW(loadLas(path("cut.las")), std::runtime_error);
  savePly(path("a.ply"), somePoints(1.0, 10));
  EXPECT_THROW(loadLas(path("a.ply")), std::runtime_error);
}

}  // namespace
}  // namespace scanner
