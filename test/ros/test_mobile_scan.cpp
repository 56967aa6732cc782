// mobile_scan.launch end to end (mobile_scan.test): a 1.5 m tow at 10 frames a second through the
// towing tank, its navigation faulty on purpose (test/ros/data/mobile_faulty_navigation.yaml).
// One scan, every assertion on it: the frames the accumulator could not place are counted by
// cause, the others are placed where the navigation put the base at their exposure's middle, and
// the cloud, moved to where the base truly stood, matches what its camera truly saw.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "scanner/ScanEnd.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/ros/topics.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "../support/bags.h"
#include "../support/diagnostics.h"
#include "../support/processes.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 150;  // 15 s at 10 Hz

// The odometry's pose at t, interpolated between the samples around it (as tf does).
Rigid3 interpolate(const std::vector<PathPose>& samples, double t) {
  const auto after = std::lower_bound(samples.begin(), samples.end(), t,
                                      [](const PathPose& p, double v) { return p.time_s < v; });
  if (after == samples.begin() || after == samples.end()) return samples.front().world_T_base;
  const PathPose& a = *std::prev(after);
  const PathPose& b = *after;
  const double w = (t - a.time_s) / (b.time_s - a.time_s);
  Rigid3 pose = Rigid3::Identity();
  pose.linear() = Eigen::Quaterniond(a.world_T_base.linear())
                      .slerp(w, Eigen::Quaterniond(b.world_T_base.linear()))
                      .toRotationMatrix();
  pose.translation() =
      (1 - w) * a.world_T_base.translation() + w * b.world_T_base.translation();
  return pose;
}

TEST(MobileScan, FaultyNavigationIsCountedAndEveryOtherFrameIsPlacedWhereItWas) {
  ros::NodeHandle nh, pnh("~");
  std::string dir, scene_path, rig_path, mount_path;
  ASSERT_TRUE(pnh.getParam("dir", dir));
  ASSERT_TRUE(pnh.getParam("scene", scene_path));
  ASSERT_TRUE(pnh.getParam("rig", rig_path));
  ASSERT_TRUE(pnh.getParam("mount", mount_path));
  const std::string cloud_path = dir + "/mobile.ply";

  std::vector<PathPose> odometry;  // as it came, in order of arrival
  auto nav_sub = nh.subscribe<nav_msgs::Odometry>(
      topics::kNavOdometry, 1000, [&](const nav_msgs::Odometry::ConstPtr& m) {
        Rigid3 pose = Rigid3::Identity();
        const auto& q = m->pose.pose.orientation;
        pose.linear() = Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix();
        pose.translation() =
            Vector3(m->pose.pose.position.x, m->pose.pose.position.y, m->pose.pose.position.z);
        odometry.push_back({m->header.stamp.toSec(), pose});
      });
  ScanEnd::ConstPtr end;
  auto end_sub = nh.subscribe<ScanEnd>(topics::kScanEnd, 1,
                                       [&](const ScanEnd::ConstPtr& e) { end = e; });
  test_support::DiagnosticsCollector collector(nh);
  const auto count = [&](const std::string& key) {
    return std::stol(collector.value("accumulator: scan", key, "-1"));
  };

  // Rendering takes about 0.4 s a frame here.
  ASSERT_TRUE(test_support::spinUntil(
      [&] { return fs::exists(trajectoryPathFor(cloud_path)); }, 360.0))
      << "no trajectory saved beside " << cloud_path;
  test_support::spinUntil([] { return false; }, 3.0);  // the save's last bytes, a diagnostics round
  ASSERT_TRUE(end) << "no scan_end";
  EXPECT_TRUE(end->complete);
  EXPECT_EQ(end->node, "scanner_sim");
  EXPECT_NE(end->reason.find("the trajectory ended after 15 s"), std::string::npos) << end->reason;

  const std::vector<ScanPoint> cloud = loadPly(cloud_path);
  const std::vector<PlacedFrame> frames = loadFrames(framesPathFor(cloud_path));
  const std::vector<PathPose> path = loadPoses(trajectoryPathFor(cloud_path));
  const std::vector<PathPose> truth = loadPoses(dir + "/truth/base_truth.csv");
  const Rigid3 mount = loadMount(mount_path);
  ASSERT_EQ(truth.size(), static_cast<size_t>(kFrames)) << "frames rendered";
  ASSERT_EQ(path.size(), frames.size());

  // Every frame is accounted for: placed, or counted by its cause.
  const long before = count("frames before the navigation (left out)");
  const long late = count("dropped: navigation late or stopped");
  const long fault = count("dropped: navigation gap, jump or backwards");
  std::printf("frames: %zu placed, %ld before the navigation, %ld late, %ld in a fault; "
              "navigation: %ld gaps, %ld jumps, %ld backwards\n",
              frames.size(), before, late, fault, count("navigation gaps"),
              count("navigation jumps"), count("navigation samples backwards in time"));
  EXPECT_EQ(before, 10);  // the navigation starts 1 s after the camera
  EXPECT_EQ(late, 15);    // it stops 1.5 s before the end
  // The dropout's 10 and the jump's 1 (the sample stamped back lands where frames were placed).
  EXPECT_EQ(fault, 11);
  EXPECT_EQ(static_cast<long>(frames.size()) + before + late + fault, kFrames);
  EXPECT_EQ(count("navigation gaps"), 1);
  EXPECT_EQ(count("navigation jumps"), 1);
  EXPECT_EQ(count("navigation samples backwards in time"), 1);

  // Placed with the navigation at the middle of each exposure, never its latest sample: the
  // odometry (the one sample stamped back left out) interpolated there, times the mount.
  std::vector<PathPose> ordered;
  for (const PathPose& p : odometry) {
    if (ordered.empty() || p.time_s > ordered.back().time_s) ordered.push_back(p);
  }
  ASSERT_GT(ordered.size(), 500u);
  double worst_m = 0.0, worst_deg = 0.0;
  for (const PathPose& p : path) {
    const Rigid3 expected = interpolate(ordered, p.time_s) * mount;
    worst_m = std::max(worst_m, (expected.translation() - p.world_T_base.translation()).norm());
    worst_deg = std::max(
        worst_deg, radToDeg(Eigen::AngleAxisd(expected.linear().transpose() *
                                              p.world_T_base.linear()).angle()));
  }
  EXPECT_LT(worst_m, 1e-4);  // the navigation moves 2 mm in one sample's latency
  EXPECT_LT(worst_deg, 1e-3);

  // Scored by what the camera truly saw from where the base truly stood.
  const sim::Scene scene = sim::loadScene(scene_path);
  const sim::RigConfig rig = sim::loadRig(rig_path);
  sim::EvaluationOptions options;
  options.coverage = false;
  const sim::MovingBase as_placed{path, truth};
  const sim::ScanEvaluation placed = sim::evaluateScan(scene, &rig, cloud, options, &frames,
                                                       &as_placed);
  // The same points moved to where the base truly stood: the navigation's error taken out.
  std::vector<ScanPoint> moved = cloud;
  std::vector<PlacedFrame> moved_frames = frames;
  std::vector<PathPose> true_path;
  for (size_t k = 0; k < frames.size(); ++k) {
    const auto it = std::find_if(truth.begin(), truth.end(), [&](const PathPose& t) {
      return std::abs(t.time_s - path[k].time_s) < 1e-4;
    });
    ASSERT_NE(it, truth.end()) << "no true pose at " << path[k].time_s;
    const Rigid3 fix = it->world_T_base * path[k].world_T_base.inverse();
    moved_frames[k].base_T_camera = fix * frames[k].base_T_camera;
    true_path.push_back({path[k].time_s, it->world_T_base});
    for (ScanPoint& p : moved) {
      if (std::abs(p.time - frames[k].time_s) > 1e-6) continue;
      const Point3 q = fix * Point3(p.x, p.y, p.z);
      p.x = static_cast<float>(q.x());
      p.y = static_cast<float>(q.y());
      p.z = static_cast<float>(q.z());
    }
  }
  const sim::MovingBase at_truth{true_path, truth};
  const sim::ScanEvaluation fixed =
      sim::evaluateScan(scene, &rig, moved, options, &moved_frames, &at_truth);
  std::printf("as placed: %zu points, %.2f %% outliers, inliers RMS %.2f mm; at the true base: "
              "%.3f %% outliers, %zu on a wrong surface, inliers RMS %.3f mm\n",
              placed.total_points, placed.outlier_percent, placed.inliers.rms_mm,
              fixed.outlier_percent, fixed.wrong_surface, fixed.inliers.rms_mm);
  EXPECT_GT(placed.total_points, 150000u);
  // The navigation's errors (its drift, the jump) and the boresight's degree put many points more
  // than 10 mm off what their camera saw (most of them move along the wall, which a distance to
  // the surface does not see); from the true base they are as good as a static scan's.
  EXPECT_GT(placed.outlier_percent, 5.0);
  EXPECT_GT(placed.outlier_percent, 20.0 * fixed.outlier_percent);
  EXPECT_LT(fixed.outlier_percent, 0.5);
  EXPECT_LT(fixed.inliers.rms_mm, 1.0);
  // Both lasers, each point with its frame's time.
  size_t laser0 = 0, laser1 = 0;
  for (const ScanPoint& p : cloud) (p.laser_id == 0 ? laser0 : laser1)++;
  EXPECT_GT(laser0, 0.3 * cloud.size());
  EXPECT_GT(laser1, 0.3 * cloud.size());
}

// The worst difference, in metres and degrees, between two paths of the same frames.
std::pair<double, double> pathDifference(const std::vector<PathPose>& a,
                                         const std::vector<PathPose>& b) {
  double m = 0.0, deg = 0.0;
  if (a.size() != b.size()) return {1e9, 1e9};
  for (size_t k = 0; k < a.size(); ++k) {
    if (std::abs(a[k].time_s - b[k].time_s) > 1e-6) return {1e9, 1e9};
    m = std::max(m, (a[k].world_T_base.translation() - b[k].world_T_base.translation()).norm());
    deg = std::max(deg, radToDeg(Eigen::AngleAxisd(a[k].world_T_base.linear().transpose() *
                                                   b[k].world_T_base.linear()).angle()));
  }
  return {m, deg};
}

// The same scan from its bag (mobile_scan.launch record:=BAG): reconstruct_bag places the frames
// from the navigation and the mount the bag recorded, counting the same frames out for the same
// causes, at the same poses, into the same cloud; offline_reconstruct.launch's replay too. A bag
// without the navigation is refused, naming it.
TEST(MobileScan, TheBagRebuildsTheSameScanAndABagWithoutNavigationIsNamed) {
  ros::NodeHandle pnh("~");
  std::string dir;
  ASSERT_TRUE(pnh.getParam("dir", dir));
  const std::string bag = dir + "/mobile.bag", cloud_path = dir + "/mobile.ply";
  // The recorder closes the bag at the scan's end, after a moment for the last messages.
  ASSERT_TRUE(test_support::spinUntil([&] { return fs::exists(bag); }, 60.0)) << "no " << bag;
  const std::vector<PathPose> live_path = loadPoses(trajectoryPathFor(cloud_path));
  const std::vector<PlacedFrame> live_frames = loadFrames(framesPathFor(cloud_path));

  std::string out;
  const std::string rebuilt = dir + "/rebuilt.ply";
  ASSERT_EQ(test_support::run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + bag + " -o " + rebuilt,
                              &out),
            0)
      << out;
  std::printf("%s", out.c_str());
  EXPECT_NE(out.find("mobile, in odom: the mount recorded in"), std::string::npos) << out;
  // With hindsight: the frame the live scan placed before the sample stamped back into its
  // stretch came is left out too.
  EXPECT_NE(out.find("frames 10 before the navigation, 15 late, 12 in a navigation fault"),
            std::string::npos)
      << out;
  const std::vector<PathPose> path = loadPoses(trajectoryPathFor(rebuilt));
  ASSERT_EQ(path.size() + 1, live_path.size());
  // The sample stamped back in the bag: its stamp, and the newest before it.
  std::pair<double, double> back{-1.0, -1.0};
  {
    rosbag::Bag b(bag);
    double newest = -1.0;
    for (const rosbag::MessageInstance& m :
         rosbag::View(b, rosbag::TopicQuery(std::string("/") + topics::kNavOdometry))) {
      const double t = m.instantiate<nav_msgs::Odometry>()->header.stamp.toSec();
      if (t < newest) back = {t, newest};
      newest = std::max(newest, t);
    }
  }
  ASSERT_GT(back.first, 0.0) << "no sample stamped back in " << bag;
  std::vector<PathPose> live_kept;  // the live path without the frame left out
  for (const PathPose& p : live_path) {
    if (std::any_of(path.begin(), path.end(),
                    [&](const PathPose& q) { return std::abs(q.time_s - p.time_s) < 1e-6; })) {
      live_kept.push_back(p);
    } else {
      std::printf("left out with hindsight: the frame at %.3f s, the sample stamped back to "
                  "%.3f s after one of %.3f s\n", p.time_s, back.first, back.second);
      EXPECT_GT(p.time_s, back.first);
      EXPECT_LT(p.time_s, back.second + 0.05);
    }
  }
  ASSERT_EQ(live_kept.size(), path.size());
  const auto [m, deg] = pathDifference(path, live_kept);
  std::printf("reconstruct_bag against the live scan: %zu poses, worst %.3g m, %.3g deg\n",
              path.size(), m, deg);
  EXPECT_LT(m, 1e-6);
  EXPECT_LT(deg, 1e-5);
  // The cloud: the live one's points but for that frame's.
  const std::vector<ScanPoint> live_cloud = loadPly(cloud_path), rebuilt_cloud = loadPly(rebuilt);
  size_t kept = 0;
  for (const ScanPoint& p : live_cloud) {
    if (std::any_of(path.begin(), path.end(),
                    [&](const PathPose& q) { return std::abs(q.time_s - p.time) < 1e-6; })) {
      ++kept;
    }
  }
  EXPECT_EQ(rebuilt_cloud.size(), kept);
  EXPECT_LT(rebuilt_cloud.size(), live_cloud.size());

  // A mount given instead of the recorded one moves every frame by it.
  const std::string tilted = dir + "/tilted_mount.yaml";
  {
    std::FILE* f = std::fopen(tilted.c_str(), "w");
    ASSERT_TRUE(f);
    std::fprintf(f, "translation_m: [0.0, 0.0, -0.3]\nrpy_deg: [0.0, 20.0, 0.0]\n");
    std::fclose(f);
  }
  ASSERT_EQ(test_support::run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + bag + " -o " + dir +
                                  "/tilted.ply --mount " + tilted, &out),
            0)
      << out;
  EXPECT_NE(out.find("the mount " + tilted), std::string::npos) << out;
  const auto [tilted_m, tilted_deg] =
      pathDifference(loadPoses(trajectoryPathFor(dir + "/tilted.ply")), path);
  EXPECT_GT(tilted_deg, 19.9);  // the same frames, each turned by the mount's 20 degrees
  EXPECT_LT(tilted_deg, 20.1);
  EXPECT_LT(tilted_m, 1e-6);    // about scanner_base's origin, which the mount leaves in place

  // optimize_trajectory from the bag: rebuilt with the recorded mount, every frame's pose
  // corrected (one round of association: the optimisation itself is test_sim's).
  ASSERT_EQ(test_support::run(std::string(SCANNER_OPTIMIZE_TRAJECTORY) + " --bag " + bag +
                                  " --radii-mm 30 --output " + dir + "/corrected.ply", &out),
            0)
      << out;
  EXPECT_NE(out.find("rebuilt " + std::to_string(loadPly(rebuilt).size()) +
                     " points in 113 frames from " + bag + ", the mount recorded in"),
            std::string::npos)
      << out;
  EXPECT_EQ(loadPoses(trajectoryPathFor(dir + "/corrected.ply")).size(), path.size()) << out;
  EXPECT_EQ(test_support::run(std::string(SCANNER_OPTIMIZE_TRAJECTORY) + " --bag " + dir +
                                  "/missing.bag --output " + dir + "/x.ply", &out),
            2);
  EXPECT_NE(out.find("no bag file"), std::string::npos) << out;

  // Without the navigation: refused, naming the topic and how to record it; nothing written.
  const std::string blind = dir + "/no_navigation.bag";
  test_support::copyBagWithout(bag, blind, {"/nav/odometry"});
  EXPECT_EQ(test_support::run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + blind + " -o " + dir +
                                  "/blind.ply", &out),
            2)
      << out;
  EXPECT_NE(out.find("holds no /nav/odometry"), std::string::npos) << out;
  EXPECT_NE(out.find("record:=FILE records it"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/blind.ply"));

  // The replay through the nodes, on a master of its own (this one's nodes are still up).
  const std::string port = std::to_string(test_support::freePort());
  const test_support::TimedRun replay = test_support::runTimed(
      "ROS_MASTER_URI=http://localhost:" + port + " timeout 200 stdbuf -oL -eL roslaunch -p " +
      port + " scanner offline_reconstruct.launch bag:=" + bag + " output:=" + dir +
      "/replay.ply");
  EXPECT_EQ(replay.status, 0) << replay.tail();
  for (const char* bad : {"[ERROR]", "[FATAL]", "escalating", "has died"}) {
    EXPECT_EQ(replay.timeOf(bad), -1.0) << bad << "\n" << replay.tail();
  }
  ASSERT_TRUE(fs::exists(trajectoryPathFor(dir + "/replay.ply"))) << replay.tail();
  const std::vector<PathPose> replayed = loadPoses(trajectoryPathFor(dir + "/replay.ply"));
  std::printf("offline_reconstruct.launch: %zu poses of the live scan's %zu\n", replayed.size(),
              live_path.size());
  // The replay places frames as they come, like the live scan: the frame left out with
  // hindsight above is placed when its lines reach the accumulator before that sample does.
  EXPECT_GE(replayed.size() + 1, live_path.size()) << replay.tail();
  EXPECT_LE(replayed.size(), live_path.size()) << replay.tail();
  size_t matched = 0;
  for (const PathPose& p : replayed) {
    for (const PathPose& q : live_path) {
      if (std::abs(q.time_s - p.time_s) > 1e-6) continue;
      const auto [pm, pdeg] = pathDifference({p}, {q});
      EXPECT_LT(pm, 1e-6) << "at " << p.time_s;
      EXPECT_LT(pdeg, 1e-5) << "at " << p.time_s;
      ++matched;
    }
  }
  EXPECT_EQ(matched, replayed.size());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_mobile_scan");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
