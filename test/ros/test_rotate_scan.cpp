// rotate_scan.launch end to end: waits for the scan to complete, then checks the progress it
// reported, the tf it published and the saved cloud's accuracy against the true scene.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdio>
#include <fstream>

#include <map>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "scanner/ScanProgress.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/ros/topics.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "../support/diagnostics.h"
#include "../support/rostest_cleanup.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

TEST(RotateScan, OneRevolutionGivesAnAccurateSavedCloud) {
  ros::NodeHandle nh, pnh("~");
  std::string output, scene_path, rig_path;
  ASSERT_TRUE(pnh.getParam("output", output));
  ASSERT_TRUE(pnh.getParam("scene", scene_path));
  ASSERT_TRUE(pnh.getParam("rig", rig_path));

  ScanProgress::ConstPtr last;
  size_t progress_msgs = 0;
  auto progress_sub = nh.subscribe<ScanProgress>(
      topics::kScanProgress, 100, [&](const ScanProgress::ConstPtr& p) {
        last = p;
        ++progress_msgs;
      });
  sensor_msgs::PointCloud2::ConstPtr cloud;
  auto cloud_sub = nh.subscribe<sensor_msgs::PointCloud2>(
      topics::kCloud, 1, [&](const sensor_msgs::PointCloud2::ConstPtr& c) { cloud = c; });
  tf2_ros::Buffer tf;
  tf2_ros::TransformListener listener(tf);
  test_support::DiagnosticsCollector collector(nh);
  auto& diagnostics = collector.statuses();
  auto value = [&](const std::string& status, const std::string& key) {
    return collector.value(status, key, "(none)");
  };

  // One revolution at 20 deg/s is 18 s of simulated time; rendering takes a few minutes at most.
  ASSERT_TRUE(test_support::spinUntil([&] { return last && last->complete; }, 360.0))
      << "the scan did not complete; last progress: "
      << (last ? std::to_string(last->fraction) : std::string("none"));
  EXPECT_GE(last->frames, 360u);
  EXPECT_EQ(last->dropped_frames, 0u);
  EXPECT_NEAR(last->fraction, 1.0, 1e-9);
  EXPECT_GT(progress_msgs, 300u);

  // Every node of the chain reports on /diagnostics: the device links, the trigger's rate, and
  // each stage's frames. The scan ran through trigger_sync, laser_controller and joint_driver.
  // The reports come once a second: the next one covers the whole scan.
  test_support::spinUntil([] { return false; }, 2.0);
  ASSERT_TRUE(diagnostics.count("accumulator: scan"));
  for (const auto& kv : diagnostics["accumulator: scan"].values) {  // why frames were dropped
    std::printf("accumulator: %s: %s\n", kv.key.c_str(), kv.value.c_str());
  }
  for (const char* name : {"trigger_sync: device link", "laser_controller: device link",
                           "joint_driver: device link", "laser_controller: lasers",
                           "line_extractor: frames", "triangulator: points",
                           "line_extractor: laser_lines topic status",
                           "trigger_sync: trigger_events topic status",
                           "joint_driver: joint_states topic status"}) {
    ASSERT_TRUE(diagnostics.count(name)) << "no diagnostics '" << name << "'";
    EXPECT_EQ(diagnostics[name].level, diagnostic_msgs::DiagnosticStatus::OK)
        << name << ": " << diagnostics[name].message;
  }
  EXPECT_EQ(value("line_extractor: frames", "frames without a trigger"), "0");
  // The reports come once a second of simulated time: the last one seen may have been made up to
  // a second (20 frames) before the scan's 360th frame. (CI once saw 359.)
  EXPECT_GE(std::stoul(value("line_extractor: frames", "frames with a trigger")), 340u);
  EXPECT_GE(std::stoul(value("trigger_sync: frame pairing", "frames with a trigger")), 340u);
  EXPECT_EQ(value("accumulator: scan", "dropped: encoder stalled"), "0");
  for (const auto& [name, st] : diagnostics) {
    std::printf("diagnostics %s: %d %s\n", name.c_str(), st.level, st.message.c_str());
  }
  // The final cloud is published latched once saved; the file is renamed into place whole.
  struct stat st;
  ASSERT_TRUE(test_support::spinUntil(
      [&] { return cloud && cloud->width == last->points && stat(output.c_str(), &st) == 0; },
      60.0))
      << "no saved cloud at " << output;
  EXPECT_EQ(cloud->header.frame_id, topics::kBaseFrame);
  // Both transforms the accumulator publishes are in tf.
  EXPECT_TRUE(tf.canTransform(topics::kRotorFrame, topics::kCameraFrame, ros::Time(0)));
  EXPECT_TRUE(tf.canTransform(topics::kBaseFrame, topics::kRotorFrame, ros::Time(0)));

  const std::vector<ScanPoint> points = loadPly(output);
  ASSERT_EQ(points.size(), last->points);
  std::ifstream pcd(output.substr(0, output.size() - 4) + ".pcd");
  EXPECT_TRUE(pcd.good());

  // Scored by what the camera saw: the frames saved beside the cloud trace each point to its ray.
  const std::vector<PlacedFrame> frames = loadFrames(framesPathFor(output));
  size_t framed_points = 0;
  for (const PlacedFrame& f : frames) framed_points += f.points;
  EXPECT_GE(framed_points, points.size());  // the outlier filter on save takes a few out
  EXPECT_GE(frames.size(), 300u);
  const sim::Scene scene = sim::loadScene(scene_path);
  const sim::RigConfig rig = sim::loadRig(rig_path);
  const sim::ScanEvaluation eval =
      sim::evaluateScan(scene, &rig, points, sim::EvaluationOptions(), &frames);
  std::printf("%s\n", sim::toTable(eval).c_str());
  ASSERT_TRUE(eval.scored_by_sight);
  EXPECT_GT(eval.total_points, 150000u);
  EXPECT_LT(eval.outlier_percent, 1.0);
  EXPECT_LT(eval.wrong_surface, 0.001 * eval.total_points);
  EXPECT_EQ(eval.unseen, 0u);
  // The targets of issue 4 (true calibration, clear water, default noise).
  ASSERT_EQ(eval.bins.size(), 3u);
  const double targets_mm[] = {0.5, 1.5, 3.0};
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_GT(eval.bins[i].distance.points, 10000u) << eval.bins[i].label;
    EXPECT_LE(eval.bins[i].distance.rms_mm, targets_mm[i]) << eval.bins[i].label;
  }
  // Every target that is not a near-black sphere at 3.5 m is measured and well covered.
  for (const auto& o : eval.objects) {
    if (o.is_plane || o.name == "dark_sphere") continue;
    EXPECT_GT(o.distance.points, 1000u) << o.name;
    EXPECT_GT(o.coverage, 0.45) << o.name;
  }
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_rotate_scan");
  ros::NodeHandle nh;
  return scanner::test_support::runTestsThenRemoveTheScan();
}
