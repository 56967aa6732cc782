// compare_to_reference end to end: the built binary (SCANNER_COMPARE_TO_REFERENCE) on PLY files,
// the reference placed by its pose, the figures as JSON, the distance map, and bad input.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "scanner/core/scan_cloud.h"
#include "../support/tool_run.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

class CompareToReferenceTool : public test_support::ToolTest {
 protected:
  CompareToReferenceTool() : ToolTest(SCANNER_COMPARE_TO_REFERENCE, "compare_to_reference_test") {}
  void SetUp() override {
    ToolTest::SetUp();
    // The reference: a 1 m square of the floor in its own frame, 1 m below where it was seen;
    // its pose puts it 2 m along x. The scan: the same floor in the scan's frame, 2 mm above it,
    // but one point in ten 8 mm above.
    std::vector<ScanPoint> reference, scan;
    for (int i = 0; i < 100; ++i) {
      for (int j = 0; j < 100; ++j) {
        ScanPoint p;
        p.x = 0.01f * static_cast<float>(i);
        p.y = 0.01f * static_cast<float>(j);
        p.z = -1.0f;
        reference.push_back(p);
        p.x += 2.005f;
        p.y += 0.005f;
        p.z = -1.0f + ((i * 100 + j) % 10 == 0 ? 0.008f : 0.002f);
        if (i > 5 && i < 95 && j > 5 && j < 95) scan.push_back(p);
      }
    }
    savePly(path("reference.ply"), reference);
    savePly(path("scan.ply"), scan);
    std::ofstream(path("pose.yaml")) << "translation_m: [2.0, 0.0, 0.0]\nrpy_deg: [0.0, 0.0, 0.0]\n";
  }
};

TEST_F(CompareToReferenceTool, TheFiguresCountTheWrongPointsAndTheMapIsWritten) {
  std::string out;
  ASSERT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("reference.ply") +
                    " --reference-pose " + path("pose.yaml") + " --align none --json --output " +
                    path("map.ply"), &out),
            0)
      << out;
  // 7,921 points scored, 801 of them (one in ten) 8 mm off: they fail the 5 mm figure
  // (7,120 / 7,921 = 0.89888), all pass 1 cm.
  EXPECT_NE(out.find("\"all\": {\"points\": 7921, \"mean_mm\": 2.60"), std::string::npos) << out;
  EXPECT_NE(out.find("\"below_5mm\": 0.89888, \"below_1cm\": 1.00000"), std::string::npos) << out;
  // The headline figures at the top: the points scored (all 7,921 of the scan's).
  EXPECT_EQ(out.rfind("{\"points\": 7921, \"mean_mm\": 2.6", 0), 0u) << out;
  EXPECT_NE(out.find("\"median_abs_mm\": 2.0000, \"rms_mm\": "), std::string::npos) << out;
  std::ifstream map(path("map.ply"), std::ios::binary);
  std::string header((std::istreambuf_iterator<char>(map)), {});
  EXPECT_NE(header.find("element vertex 7921"), std::string::npos);
  EXPECT_NE(header.find("property float distance"), std::string::npos);
  // Without the reference's pose the floors lie 2 m apart: nothing is scored.
  ASSERT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("reference.ply") +
                    " --align none --json", &out),
            0)
      << out;
  EXPECT_NE(out.find("\"all\": {\"points\": 0"), std::string::npos) << out;
}

TEST_F(CompareToReferenceTool, BadInputIsNamed) {
  std::string out;
  EXPECT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("missing.ply"), &out), 2);
  EXPECT_NE(out.find("no reference file '" + path("missing.ply") + "'"), std::string::npos) << out;
  EXPECT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("reference.ply") +
                    " --reference " + path("reference.ply") + " --reference-pose " +
                    path("pose.yaml"), &out),
            2);
  EXPECT_NE(out.find("one --reference-pose per --reference"), std::string::npos) << out;
  EXPECT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("reference.ply") +
                    " --align best", &out),
            2);
  EXPECT_NE(out.find("--align takes none or icp"), std::string::npos) << out;
}

// A mesh as the reference: the floor's square as two triangles wound counter-clockwise seen from
// above, the exact distance to them signed by their normal: the same figures as the cloud's.
TEST_F(CompareToReferenceTool, AMeshReferenceIsMeasuredToItsTrianglesWithTheirSide) {
  std::ofstream(path("floor.ply")) << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                                      "property float y\nproperty float z\nelement face 2\n"
                                      "property list uchar int vertex_indices\nend_header\n"
                                      "0 0 -1\n0.99 0 -1\n0.99 0.99 -1\n0 0.99 -1\n3 0 1 2\n3 0 2 3\n";
  std::string out;
  ASSERT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("floor.ply") +
                    " --reference-pose " + path("pose.yaml") + " --align none --json --histogram " +
                    path("hist.png") + " --range 0.01",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("\"all\": {\"points\": 7921, \"mean_mm\": 2.60"), std::string::npos) << out;
  EXPECT_NE(out.find("\"below_5mm\": 0.89888, \"below_1cm\": 1.00000"), std::string::npos) << out;
  const cv::Mat histogram = cv::imread(path("hist.png"));
  EXPECT_EQ(histogram.cols, 960);
  // Wound the other way, the floor faces down: the scan lies below it.
  std::ofstream(path("floor_down.ply")) << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                                           "property float y\nproperty float z\nelement face 2\n"
                                           "property list uchar int vertex_indices\nend_header\n"
                                           "0 0 -1\n0.99 0 -1\n0.99 0.99 -1\n0 0.99 -1\n3 0 2 1\n3 0 3 2\n";
  ASSERT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("floor_down.ply") +
                    " --reference-pose " + path("pose.yaml") + " --align none --json", &out),
            0)
      << out;
  EXPECT_NE(out.find("\"all\": {\"points\": 7921, \"mean_mm\": -2.60"), std::string::npos) << out;
}

// A simulator scene as the reference (scene_mesh writes its surfaces as an STL): the scan 2 mm
// above the scene's floor, but one point in ten 8 mm, scores as against the floor's own mesh. A
// scene with a calibration target is refused, nothing written.
TEST_F(CompareToReferenceTool, ASimulatorSceneAsAMeshIsAReference) {
  std::ofstream(path("scene.yaml"))
      << "medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
         "ambient: [0.02, 0.03, 0.04]\n"
         "objects:\n"
         "  - {name: floor, type: plane, point: [0, 0, -1.0], normal: [0, 0, 1],\n"
         "     albedo: [0.3, 0.3, 0.3]}\n"
         "  - {name: ball, type: sphere, center: [0, 0, -0.5], radius: 0.1,\n"
         "     albedo: [0.8, 0.8, 0.8]}\n";
  std::string out;
  const std::string scene_mesh = std::string(SCANNER_SCENE_MESH) + " ";
  ASSERT_EQ(std::system((scene_mesh + path("scene.yaml") + " -o " + path("scene.stl") + " >" +
                         path("mesh.txt") + " 2>&1").c_str()),
            0);
  ASSERT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("scene.stl") +
                    " --align none --json",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("\"all\": {\"points\": 7921, \"mean_mm\": 2.60"), std::string::npos) << out;
  const int status = std::system((scene_mesh + std::string(SCANNER_SOURCE_DIR) +
                                  "/config/scenes/calib_tank.yaml -o " + path("calib.stl") + " >" +
                                  path("calib.txt") + " 2>&1").c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2);
  std::stringstream text;
  text << std::ifstream(path("calib.txt")).rdbuf();
  EXPECT_NE(text.str().find("is a target"), std::string::npos) << text.str();
  EXPECT_FALSE(fs::exists(path("calib.stl")));
}

TEST_F(CompareToReferenceTool, AMeshWithoutFacesAndAScanInOtherUnitsAreRefused) {
  std::string out;
  std::ofstream(path("empty.stl")) << "solid empty\nendsolid empty\n";
  EXPECT_EQ(run("--cloud " + path("scan.ply") + " --reference " + path("empty.stl"), &out), 2);
  EXPECT_NE(out.find("empty.stl"), std::string::npos) << out;
  // The scan in millimetres against the reference in metres.
  std::vector<ScanPoint> mm = loadPly(path("scan.ply"));
  for (ScanPoint& p : mm) {
    p.x *= 1000.0f;
    p.y *= 1000.0f;
    p.z *= 1000.0f;
  }
  savePly(path("scan_mm.ply"), mm);
  EXPECT_EQ(run("--cloud " + path("scan_mm.ply") + " --reference " + path("reference.ply") +
                    " --align none", &out),
            2);
  EXPECT_NE(out.find("Their units differ"), std::string::npos) << out;
  EXPECT_NE(out.find("the scan is 1"), std::string::npos) << out;
}

}  // namespace
}  // namespace scanner
