// register_scans end to end: the built binary (SCANNER_REGISTER_SCANS) on PCL's two real bunny
// PCDs: the poses file and the merged cloud written; bad input refused with exit status 2 and
// nothing written.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "scanner/core/scan_files.h"
#include "../support/real_data.h"
#include "../support/tool_run.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;
using test_support::realData;

// --quiet: no progress bar in the captured output.
class RegisterScansTool : public test_support::ToolTest {
 protected:
  RegisterScansTool()
      : ToolTest(std::string(SCANNER_REGISTER_SCANS) + " --quiet", "register_scans_test") {}
};

TEST_F(RegisterScansTool, ThePosesAndTheMergedCloudAreWritten) {
  SCANNER_NEEDS_REAL_DATA(realData("pcl_bunny"));
  const std::string scans = realData("pcl_bunny") + "/bun0.pcd " + realData("pcl_bunny") + "/bun4.pcd";
  std::string out;
  ASSERT_EQ(run(scans + " --poses-out " + path("poses.yaml") + " --cloud-out " + path("merged.ply"),
                &out),
            0)
      << out;
  const std::vector<NamedPose> poses = loadScanPoses(path("poses.yaml"));
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].scan, "bun0.pcd");
  EXPECT_TRUE(poses[0].pose.isApprox(Rigid3::Identity()));
  // bun4 is bun045: about 34 degrees about y and 5 cm along -x from bun0.
  EXPECT_NEAR(poses[1].pose.translation().x(), -0.052, 0.002);
  EXPECT_NEAR(Eigen::AngleAxisd(poses[1].pose.linear()).angle(), 34.3 * M_PI / 180, 0.01);
  std::ifstream merged(path("merged.ply"), std::ios::binary);
  std::string header((std::istreambuf_iterator<char>(merged)), {});
  EXPECT_NE(header.find("element vertex 758"), std::string::npos);
  EXPECT_NE(header.find("property int scan"), std::string::npos);
  // The poses it wrote start it again where it ended.
  ASSERT_EQ(run(scans + " --initial " + path("poses.yaml") + " --max-offset-m 0.005", &out), 0) << out;
  // A spacing given makes the gates: three of it the finest but for the nearest neighbours'.
  ASSERT_EQ(run(scans + " --initial " + path("poses.yaml") + " --max-offset-m 0.02 --spacing-m 0.004",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("point spacing 4.000 mm"), std::string::npos) << out;
  EXPECT_NE(out.find("ICP gates 20.0 to"), std::string::npos) << out;
}

// The progress bar: drawn on a terminal (script(1) gives the tool one), each stage redrawn in
// place up to its total; not drawn into a file or a pipe.
TEST(RegisterScansToolBar, AProgressBarOnATerminalAndNoneInAFile) {
  SCANNER_NEEDS_REAL_DATA(realData("pcl_bunny"));
  const std::string scans = realData("pcl_bunny") + "/bun0.pcd " + realData("pcl_bunny") + "/bun4.pcd";
  const fs::path dir = fs::temp_directory_path() / ("register_scans_bar_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string terminal = (dir / "terminal.txt").string(), file = (dir / "file.txt").string();
  const std::string command = std::string(SCANNER_REGISTER_SCANS) + " " + scans;
  ASSERT_EQ(std::system(("script -qec '" + command + "' " + terminal + " >/dev/null 2>&1").c_str()), 0);
  ASSERT_EQ(std::system((command + " >" + file + " 2>&1").c_str()), 0);
  const auto read = [](const std::string& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  const std::string on = read(terminal), off = read(file);
  fs::remove_all(dir);
  for (const char* stage : {"normals", "features", "pairs", "pairs again"}) {
    const std::string done = std::string("\r") + stage;
    EXPECT_NE(on.find(done), std::string::npos) << stage << " not drawn:\n" << on;
  }
  EXPECT_NE(on.find("[" + std::string(30, '#') + "] 1/1"), std::string::npos) << on;  // the pair, done
  EXPECT_NE(on.find("] 0/2"), std::string::npos) << on;  // the normals, begun
  EXPECT_EQ(off.find('\r'), std::string::npos) << off;
  EXPECT_EQ(off.find("] 1/1"), std::string::npos) << off;
  EXPECT_NE(off.find("pairs (overlap"), std::string::npos) << off;  // the report itself
}

TEST_F(RegisterScansTool, BadInputIsRefusedAndNothingIsWritten) {
  SCANNER_NEEDS_REAL_DATA(realData("pcl_bunny"));
  const std::string scans = realData("pcl_bunny") + "/bun0.pcd " + realData("pcl_bunny") + "/bun4.pcd";
  std::string out;
  std::ofstream(path("other.yaml")) << "poses:\n  - scan: bun9.pcd\n    translation: [0, 0, 0]\n"
                                       "    quaternion_xyzw: [0, 0, 0, 1]\n";
  EXPECT_EQ(run(scans + " --initial " + path("other.yaml") + " --poses-out " + path("p.yaml"), &out), 2);
  EXPECT_NE(out.find("names scan 'bun9.pcd', which is not among the scans given"), std::string::npos)
      << out;
  std::ofstream(path("typo.yaml")) << "poses:\n  - scan: bun4.pcd\n    translaton: [0, 0, 0]\n"
                                      "    quaternion_xyzw: [0, 0, 0, 1]\n";
  EXPECT_EQ(run(scans + " --initial " + path("typo.yaml"), &out), 2);
  EXPECT_NE(out.find("'poses[0].translation' is missing"), std::string::npos) << out;
  std::ofstream(path("not_a_cloud.ply")) << "hello\n";
  EXPECT_EQ(run(realData("pcl_bunny") + "/bun0.pcd " + path("not_a_cloud.ply") + " --poses-out " +
                    path("p.yaml"), &out),
            2);
  EXPECT_NE(out.find("not_a_cloud.ply"), std::string::npos) << out;
  std::ofstream(path("nan.ply")) << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                                    "property float y\nproperty float z\nend_header\n0 0 0\nnan 0 0\n";
  EXPECT_EQ(run(realData("pcl_bunny") + "/bun0.pcd " + path("nan.ply"), &out), 2);
  EXPECT_NE(out.find("not finite"), std::string::npos) << out;
  EXPECT_EQ(run(realData("pcl_bunny") + "/bun0.pcd", &out), 2);
  EXPECT_FALSE(fs::exists(path("p.yaml")));
}

}  // namespace
}  // namespace scanner
