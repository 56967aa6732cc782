// rotate_scan.launch projector:=coded end to end: the simulator fires all 54 coloured sheets in
// every frame through the firmware's colour outputs, the line extractor decodes each line's sheet,
// the triangulator meets it with that sheet's plane, and the accumulator sweeps the joint over
// the paper's white block. The saved cloud is measured against the true scene, and the block as
// the coded-projector paper measured it (points, length, width, depth); reconstruct_bag rebuilds
// the same cloud from the recorded bag.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <map>

#include <ros/ros.h>

#include "scanner/ScanProgress.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/ros/topics.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "../support/diagnostics.h"
#include "../support/processes.h"
#include "../support/rostest_cleanup.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

TEST(RotateScanCoded, ASweepOverTheWhiteBlockMeasuresIt) {
  ros::NodeHandle nh, pnh("~");
  std::string output, scene_path, rig_path, bag, coded_config;
  ASSERT_TRUE(pnh.getParam("output", output));
  ASSERT_TRUE(pnh.getParam("rig", rig_path));
  ASSERT_TRUE(pnh.getParam("scene", scene_path));
  ASSERT_TRUE(pnh.getParam("bag", bag));
  ASSERT_TRUE(pnh.getParam("coded_config", coded_config));

  ScanProgress::ConstPtr last;
  auto progress_sub = nh.subscribe<ScanProgress>(
      topics::kScanProgress, 100, [&](const ScanProgress::ConstPtr& p) { last = p; });
  test_support::DiagnosticsCollector collector(nh);
  auto& diagnostics = collector.statuses();
  auto value = [&](const std::string& status, const std::string& key) {
    return collector.value(status, key, "0");
  };

  // Each frame of 54 sheets takes the simulator about 6 s to render.
  ASSERT_TRUE(test_support::spinUntil([&] { return last && last->complete; }, 900.0))
      << "the scan did not complete; last progress: "
      << (last ? std::to_string(last->fraction) : std::string("none"));
  EXPECT_EQ(last->dropped_frames, 0u);
  EXPECT_GE(last->frames, 20u);  // 10.8 degrees at 0.5 a frame
  test_support::spinUntil([] { return false; }, 2.0);  // the diagnostics after the scan
  for (const char* name : {"laser_controller: lasers", "line_extractor: frames",
                           "triangulator: points", "trigger_sync: device link"}) {
    ASSERT_TRUE(diagnostics.count(name)) << "no diagnostics '" << name << "'";
    EXPECT_EQ(diagnostics[name].level, diagnostic_msgs::DiagnosticStatus::OK)
        << name << ": " << diagnostics[name].message;
  }
  EXPECT_EQ(value("line_extractor: frames", "frames without a trigger"), "0");
  const double centres = std::stod(value("triangulator: points", "centres"));
  const double undecoded =
      std::stod(value("triangulator: points", "centres of undecoded lines (coded projector)"));
  std::printf("%lu frames, %lu points; the triangulator had %.0f centres of decoded lines and "
              "%.0f of undecoded ones (%.2f %%)\n", static_cast<unsigned long>(last->frames),
              static_cast<unsigned long>(last->points), centres, undecoded,
              100.0 * undecoded / std::max(1.0, centres + undecoded));
  EXPECT_GT(centres, 0.0);
  EXPECT_LT(undecoded, 0.05 * (centres + undecoded));

  struct stat st;
  ASSERT_TRUE(test_support::spinUntil([&] { return stat(output.c_str(), &st) == 0; }, 60.0))
      << "no saved cloud at " << output;
  const std::vector<ScanPoint> points = loadPly(output);
  const sim::Scene scene = sim::loadScene(scene_path);
  // Scored by what the camera saw (the frames saved beside the cloud).
  const std::vector<PlacedFrame> frames = loadFrames(framesPathFor(output));
  const sim::RigConfig rig = sim::loadRig(rig_path);
  sim::EvaluationOptions options;
  options.coverage = false;
  options.bin_edges_m = {};
  options.bin_labels = {"about 1 m"};
  const sim::ScanEvaluation eval = sim::evaluateScan(scene, &rig, points, options, &frames);
  std::printf("%s\n", sim::toTable(eval).c_str());
  ASSERT_TRUE(eval.scored_by_sight);
  EXPECT_LT(eval.outlier_percent, 1.0);
  ASSERT_EQ(eval.bins.size(), 1u);
  EXPECT_LT(eval.bins[0].distance.rms_mm, 1.0);

  // The block as the paper measured it, from the points on what the camera saw; its bound is
  // 1.4 % of the range (14 mm at 1 m).
  std::vector<Point3> base;
  for (size_t i = 0; i < points.size(); ++i) {
    if (eval.verdicts[i] >= 0) base.emplace_back(points[i].x, points[i].y, points[i].z);
  }
  const sim::SceneObject* block = nullptr;
  const sim::SceneObject* board = nullptr;
  for (const sim::SceneObject& o : scene.objects) {
    if (o.name == "white_block") block = &o;
    if (o.name == "white_board") board = &o;
  }
  ASSERT_TRUE(block && board);
  const sim::BlockMeasurement m = sim::measureBlock(*block, *board, base);
  const sim::ObjectStats& block_stats = eval.objects[block - &scene.objects[0]];
  std::printf("white block from the scan: %zu points (paper: 14166), length %.1f mm, width %.1f "
              "mm, depth %.1f mm (truth 140 x 20 x 20); %zu points its camera saw it for lie on "
              "another surface (%.2f %%)\n", m.points, m.length_m * 1e3, m.width_m * 1e3,
              m.depth_m * 1e3, block_stats.wrong_surface, block_stats.wrong_surface_percent);
  // The paper's figure to beat: 14,166 points. (The frames taken before the joint starts repeat
  // the first view; the accumulator leaves them out.) Issue 16's targets: under 0.5 % of the
  // block's points on a wrong surface (lines on the block decoded with the board's sheets put
  // 10.5 % there), length within 5 mm, width and depth within 2 mm.
  EXPECT_GT(m.points, 14166u);
  EXPECT_GT(block_stats.distance.points, 0u);
  EXPECT_LT(block_stats.wrong_surface_percent, 0.5);
  EXPECT_NEAR(m.length_m, 0.140, 0.005);
  EXPECT_NEAR(m.width_m, 0.020, 0.002);
  ASSERT_TRUE(m.has_depth);
  EXPECT_NEAR(m.depth_m, 0.020, 0.002);

  // The offline tool decodes the recorded frames as the live chain did: the same cloud. The
  // recorder closes the bag on SIGINT, as at the end of a launch.
  const int recorder = test_support::pidOf("/recorder");
  ASSERT_GT(recorder, 0);
  ASSERT_EQ(kill(recorder, SIGINT), 0);
  ASSERT_TRUE(test_support::spinUntil(
      [&] { return stat(bag.c_str(), &st) == 0 && stat((bag + ".active").c_str(), &st) != 0; },
      60.0));
  std::string out;
  const std::string offline = output.substr(0, output.size() - 4) + "_offline.ply";
  const int status = test_support::run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + bag + " -o " +
                                           offline + " --coded-config " + coded_config, &out);
  EXPECT_EQ(status, 0) << out;
  EXPECT_TRUE(test_support::fileBytes(output) == test_support::fileBytes(offline)) << "the offline cloud differs from the live one: "
                                               << out;
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_rotate_scan_coded");
  ros::NodeHandle nh;
  return scanner::test_support::runTestsThenRemoveTheScan();
}
