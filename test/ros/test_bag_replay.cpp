// Bag recording and offline reconstruction: the same cloud from the bag as from the live scan,
// both ways, and clear messages (with the cloud up to the damage) for bad bags.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "scanner/ScanProgress.h"
#include "scanner/core/calibration.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/ros/topics.h"
#include "../support/processes.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::run;
using test_support::pidOf;
using test_support::fileBytes;

bool exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}




class BagReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ros::NodeHandle pnh("~");
    pnh.getParam("dir", dir_);
    pnh.getParam("calibration", calibration_);
    ros::NodeHandle nh;
    ScanProgress::ConstPtr last;
    auto sub = nh.subscribe<ScanProgress>(topics::kScanProgress, 100,
                                          [&](const ScanProgress::ConstPtr& p) { last = p; });
    ok_ = test_support::spinUntil([&] { return last && last->complete; }, 240.0) &&
          test_support::spinUntil([&] { return exists(dir_ + "/live.ply"); }, 30.0);
    if (!ok_) return;
    // The recorder closes the bag on SIGINT, as at the end of a launch.
    const int pid = pidOf("/recorder");
    ok_ = pid > 0 && kill(pid, SIGINT) == 0 &&
          test_support::spinUntil(
              [&] { return exists(dir_ + "/scan.bag") && !exists(dir_ + "/scan.bag.active"); },
              60.0);
  }
  std::string reconstruct(const std::string& args, int* status) {
    std::string out;
    *status = run(std::string(SCANNER_RECONSTRUCT_BAG) + " " + args, &out);
    return out;
  }
  static std::string dir_, calibration_;
  static bool ok_;
};
std::string BagReplay::dir_, BagReplay::calibration_;
bool BagReplay::ok_ = false;

TEST_F(BagReplay, ReconstructBagGivesTheLiveCloudBitForBit) {
  ASSERT_TRUE(ok_) << "the live scan or its bag did not complete";
  int status = 0;
  const std::string out = reconstruct(dir_ + "/scan.bag -o " + dir_ + "/offline.ply", &status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("times faster than real time"), std::string::npos) << out;
  const std::string live = fileBytes(dir_ + "/live.ply");
  EXPECT_GT(loadPly(dir_ + "/live.ply").size(), 10000u);
  EXPECT_TRUE(live == fileBytes(dir_ + "/offline.ply")) << "the clouds differ";
  EXPECT_TRUE(fileBytes(dir_ + "/live.pcd") == fileBytes(dir_ + "/offline.pcd"));
  // One extraction thread or several: the same.
  reconstruct(dir_ + "/scan.bag -o " + dir_ + "/offline1.ply --threads 1", &status);
  EXPECT_TRUE(live == fileBytes(dir_ + "/offline1.ply"));
}

TEST_F(BagReplay, TheLaunchReplayGivesTheLiveCloudBitForBit) {
  ASSERT_TRUE(ok_);
  // Its own master on another port: this test's master has the live scan's nodes.
  std::string out;
  const int status = run("ROS_MASTER_URI=http://localhost:11497 timeout 200 roslaunch -p 11497 "
                         "scanner offline_reconstruct.launch bag:=" + dir_ + "/scan.bag output:=" +
                             dir_ + "/replay.ply",
                         &out);
  EXPECT_EQ(status, 0) << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  ASSERT_TRUE(exists(dir_ + "/replay.ply"))
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  EXPECT_TRUE(fileBytes(dir_ + "/live.ply") == fileBytes(dir_ + "/replay.ply"));
}

// A bad file given to a nodelet stops the launch with the reason, not only the manager's "Failed
// to load nodelet".
TEST_F(BagReplay, ANodeletsBadFileStopsTheLaunchSayingWhy) {
  std::string out;
  run("ROS_MASTER_URI=http://localhost:11498 timeout 60 roslaunch -p 11498 scanner "
      "rotate_scan.launch rviz:=false rig:=no/such_rig.yaml output:=" + dir_ + "/never.ply",
      &out);
  EXPECT_NE(out.find("scanner_sim: no/such_rig.yaml: cannot open the rig file; check the path"),
            std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0);
  // The accumulator still saves what it had on the way out: nothing.
  if (exists(dir_ + "/never.ply")) EXPECT_EQ(loadPly(dir_ + "/never.ply").size(), 0u);
}

TEST_F(BagReplay, ADamagedBagKeepsWhatCameBeforeTheDamage) {
  ASSERT_TRUE(ok_);
  const std::string bytes = fileBytes(dir_ + "/scan.bag");
  const size_t full = loadPly(dir_ + "/live.ply").size();
  // Bytes overwritten two thirds of the way in: a chunk that no longer decompresses.
  std::string damaged = bytes;
  for (size_t i = damaged.size() * 2 / 3; i < damaged.size() * 2 / 3 + 4096; ++i) damaged[i] = 'x';
  std::ofstream(dir_ + "/damaged.bag", std::ios::binary) << damaged;
  int status = 0;
  std::string out = reconstruct(dir_ + "/damaged.bag -o " + dir_ + "/damaged.ply", &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("damaged"), std::string::npos) << out;
  const size_t kept = loadPly(dir_ + "/damaged.ply").size();
  EXPECT_GT(kept, full / 3) << out;
  EXPECT_LT(kept, full) << out;

  // Cut off (the recorder killed): no index. It is reindexed into a copy and read.
  std::ofstream(dir_ + "/cut.bag", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  out = reconstruct(dir_ + "/cut.bag -o " + dir_ + "/cut.ply", &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("reindex"), std::string::npos) << out;
  ASSERT_TRUE(exists(dir_ + "/cut.ply")) << out;
  const size_t cut = loadPly(dir_ + "/cut.ply").size();
  EXPECT_GT(cut, 0u) << out;
  EXPECT_LT(cut, full) << out;

  // Not a bag at all.
  std::ofstream(dir_ + "/not.bag") << "hello";
  out = reconstruct(dir_ + "/not.bag -o " + dir_ + "/not.ply", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("not.bag"), std::string::npos) << out;
}

TEST_F(BagReplay, MissingTopicsAndAMismatchedCalibrationAreNamed) {
  ASSERT_TRUE(ok_);
  // Without the encoder.
  {
    rosbag::Bag in(dir_ + "/scan.bag"), out(dir_ + "/no_joints.bag", rosbag::bagmode::Write);
    rosbag::View view(in);
    for (const rosbag::MessageInstance& m : view) {
      if (m.getTopic() != "/joint_states") {
        out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
      }
    }
  }
  int status = 0;
  std::string out = reconstruct(dir_ + "/no_joints.bag -o " + dir_ + "/x.ply", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("/joint_states"), std::string::npos) << out;

  // A calibration that lacks laser 1.
  Calibration one = loadCalibration(calibration_);
  one.lasers.resize(1);
  saveCalibration(one, dir_ + "/one_laser.yaml");
  out = reconstruct(dir_ + "/scan.bag -o " + dir_ + "/one.ply --calibration " + dir_ +
                        "/one_laser.yaml",
                    &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("laser 1"), std::string::npos) << out;
  EXPECT_TRUE(exists(dir_ + "/one.ply"));

  // A calibration for another image size.
  Calibration small = loadCalibration(calibration_);
  small.camera.width = 640;
  small.camera.height = 480;
  small.camera.cx = 319.5;
  small.camera.cy = 239.5;
  saveCalibration(small, dir_ + "/small.yaml");
  out = reconstruct(dir_ + "/scan.bag -o " + dir_ + "/small.ply --calibration " + dir_ +
                        "/small.yaml",
                    &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("1920x1200"), std::string::npos) << out;
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_bag_replay");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
