// The accumulator node with a known answer: every frame's single point must land where the
// interpolated encoder angle and the calibration put it, bad frames are counted, not placed, and
// SIGINT saves what the scan had.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>

#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>

#include "scanner/SaveCloud.h"
#include "scanner/core/cloud_files.h"
#include "scanner/core/las_file.h"
#include "scanner/ScanProgress.h"
#include "scanner/core/calibration.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/topics.h"
#include "../support/processes.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::pidOf;

constexpr double kTwoPi = 2 * kPi;
const double kSpeed = degToRad(20.0);   // rad/s
const double kStart = degToRad(350.0);  // the encoder wraps 0.5 s in


class AccumulatorNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ros::NodeHandle pnh("~");
    std::string calibration_path;
    ASSERT_TRUE(pnh.getParam("calibration", calibration_path));
    ASSERT_TRUE(pnh.getParam("output", output_));
    calibration_ = loadCalibration(calibration_path);
    joints_ = nh_.advertise<sensor_msgs::JointState>(topics::kJointStates, 1000);
    frames_ = nh_.advertise<sensor_msgs::PointCloud2>(topics::kFramePoints, 100);
    progress_sub_ = nh_.subscribe<ScanProgress>(
        topics::kScanProgress, 100, [this](const ScanProgress::ConstPtr& p) { progress_ = p; });
    ASSERT_TRUE(test_support::spinUntil(
        [this] {
          return joints_.getNumSubscribers() > 0 && frames_.getNumSubscribers() > 0 &&
                 progress_sub_.getNumPublishers() > 0;
        },
        20.0));
    t0_ = ros::Time::now().toSec() - 30.0;  // stamps in the past: nothing waits on the clock
  }
  double angleAt(double t) const { return kStart + kSpeed * (t - t0_); }
  // Encoder samples at 200 Hz over [from, to] s after t0, wrapped to [0, 2 pi) as an absolute
  // encoder reads them.
  void publishEncoder(double from, double to) {
    for (double dt = from; dt <= to + 1e-9; dt += 0.005) {
      sensor_msgs::JointState js;
      js.header.stamp = ros::Time(t0_ + dt);
      js.name = {"scanner_joint"};
      js.position = {std::fmod(angleAt(t0_ + dt), kTwoPi)};
      joints_.publish(js);
    }
  }
  void publishFrame(double dt, const Point3& p_camera,
                    const std::string& frame = "camera_optical") {
    ScanPoint p;
    p.x = static_cast<float>(p_camera.x());
    p.y = static_cast<float>(p_camera.y());
    p.z = static_cast<float>(p_camera.z());
    p.laser_id = 0;
    p.time = t0_ + dt;
    std_msgs::Header h;
    h.frame_id = frame;
    h.stamp = ros::Time(t0_ + dt);
    frames_.publish(toPointCloud2({p}, h));
  }
  Point3 expected(double dt, const Point3& p_camera) const {
    return rotationAboutZ(angleAt(t0_ + dt) - calibration_.encoder_offset_rad) *
           (calibration_.rotor_T_camera * p_camera);
  }

  ros::NodeHandle nh_;
  ros::Publisher joints_, frames_;
  ros::Subscriber progress_sub_;
  ScanProgress::ConstPtr progress_;
  Calibration calibration_;
  std::string output_;
  double t0_ = 0;
};

TEST_F(AccumulatorNodeTest, PlacesFramesCountsBadOnesAndSavesOnSigint) {
  // The camera started before the encoder: that frame has no angle; it is left out, not dropped.
  const Point3 p_early(0.1, -0.05, 1.5);
  publishFrame(-0.2, p_early);
  ros::WallDuration(0.1).sleep();
  publishEncoder(0.0, 1.0);
  ros::WallDuration(0.3).sleep();
  // 19 frames between the samples, across the encoder's wrap at 0.5 s.
  std::vector<Point3> truth;
  const Point3 p_camera(0.1, -0.05, 1.5);
  for (int i = 0; i < 19; ++i) {
    const double dt = 0.0523 + 0.05 * i;
    publishFrame(dt, p_camera);
    truth.push_back(expected(dt, p_camera));
  }
  publishFrame(0.0523, p_camera);                   // a duplicate of the first
  publishFrame(0.99, p_camera, "no_such_camera");   // no tf: dropped after max_wait_s
  sensor_msgs::PointCloud2 foreign;                 // x y z only: not our layout
  foreign.header.stamp = ros::Time(t0_ + 0.97);
  foreign.header.frame_id = "camera_optical";
  foreign.width = foreign.height = 1;
  frames_.publish(foreign);
  publishFrame(3.0, p_camera);                      // the encoder stops at 1 s: stalled
  ASSERT_TRUE(test_support::spinUntil(
      [this] { return progress_ && progress_->frames == 19 && progress_->dropped_frames == 4; },
      10.0))
      << "frames " << (progress_ ? progress_->frames : 0) << ", dropped "
      << (progress_ ? progress_->dropped_frames : 0);
  // 19 frames over 0.9 s at 20 deg/s: 18 deg plus a frame step, of 10 revolutions.
  EXPECT_NEAR(progress_->turned_rad, kSpeed * 0.9, 1e-6);
  EXPECT_FALSE(progress_->complete);

  // The save service writes what there is, now.
  ros::ServiceClient save = nh_.serviceClient<SaveCloud>("accumulator/save_cloud");
  ASSERT_TRUE(save.waitForExistence(ros::Duration(5.0)));
  SaveCloud srv;
  srv.request.path = output_ + ".service.ply";
  ASSERT_TRUE(save.call(srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_EQ(srv.response.points, 19u);
  const auto saved = loadPly(srv.request.path);
  ASSERT_EQ(saved.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    // Exact linear motion between samples: only float storage limits the agreement.
    EXPECT_NEAR((Point3(saved[i].x, saved[i].y, saved[i].z) - truth[i]).norm(), 0.0, 2e-6) << i;
    EXPECT_EQ(saved[i].laser_id, 0);
  }
  // The name's extension says the format: LAS 1.4 here, the same points to its 0.1 mm.
  SaveCloud las;
  las.request.path = output_ + ".service.las";
  ASSERT_TRUE(save.call(las));
  ASSERT_TRUE(las.response.success) << las.response.message;
  EXPECT_EQ(readLasHeader(las.request.path).points, 19u);
  const auto from_las = loadCloud(las.request.path);
  ASSERT_EQ(from_las.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_NEAR((Point3(from_las[i].x, from_las[i].y, from_las[i].z) - truth[i]).norm(), 0.0,
                0.5e-4 * std::sqrt(3.0) + 1e-6) << i;
    EXPECT_EQ(from_las[i].time, saved[i].time) << i;
  }
  // A name it cannot write is refused, with the ones it can, and nothing is written.
  SaveCloud unknown;
  unknown.request.path = output_ + ".service.xyz";
  ASSERT_TRUE(save.call(unknown));
  EXPECT_FALSE(unknown.response.success);
  EXPECT_NE(unknown.response.message.find(".las"), std::string::npos) << unknown.response.message;
  struct stat none;
  EXPECT_NE(stat(unknown.request.path.c_str(), &none), 0);
  SaveCloud nowhere;
  nowhere.request.path = "/dev/null/x.ply";  // under a file: no folder can be made
  ASSERT_TRUE(save.call(nowhere));
  EXPECT_FALSE(nowhere.response.success);
  EXPECT_NE(nowhere.response.message.find("/dev/null"), std::string::npos)
      << nowhere.response.message;

  // A scan interrupted half way saves the half it has.
  std::remove(output_.c_str());
  publishEncoder(1.005, 2.0);
  for (int i = 0; i < 5; ++i) publishFrame(1.0523 + 0.05 * i, p_camera);
  ASSERT_TRUE(test_support::spinUntil([this] { return progress_->frames == 24; }, 10.0));
  const int pid = pidOf("/accumulator");
  ASSERT_GT(pid, 0);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  struct stat st;
  ASSERT_TRUE(test_support::spinUntil([&] { return stat(output_.c_str(), &st) == 0; }, 20.0))
      << "nothing saved at " << output_ << " after SIGINT";
  EXPECT_EQ(loadPly(output_).size(), 24u);
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_accumulator");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
