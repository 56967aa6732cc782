// rostest for scanner_sim: images, camera_info, joint states, trigger events and ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <mutex>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>

#include "scanner/FrameTruth.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/params.h"
#include "scanner/ros/sim_node.h"
#include "scanner/ros/topics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

class SimNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    image_sub_ = nh_.subscribe(topics::kImage, 10, &SimNodeTest::onImage, this);
    info_sub_ = nh_.subscribe(topics::kCameraInfo, 10, &SimNodeTest::onInfo, this);
    joint_sub_ = nh_.subscribe(topics::kJointStates, 1000, &SimNodeTest::onJoint, this);
    trigger_sub_ = nh_.subscribe(topics::kTriggerEvents, 100, &SimNodeTest::onTrigger, this);
    truth_sub_ = nh_.subscribe(topics::kFrameTruth, 100, &SimNodeTest::onTruth, this);
  }
  void onImage(const sensor_msgs::ImageConstPtr& m) { images_.push_back(m); }
  void onInfo(const sensor_msgs::CameraInfoConstPtr& m) { infos_.push_back(m); }
  void onJoint(const sensor_msgs::JointStateConstPtr& m) { joints_.push_back(m); }
  void onTrigger(const TriggerEventConstPtr& m) { triggers_.push_back(m); }
  void onTruth(const FrameTruthConstPtr& m) { truths_.push_back(m); }

  // Subscriptions connect at different moments: wait for enough images, truths and triggers.
  void waitForFrames(size_t count, double timeout_wall_s) {
    test_support::spinUntil([&] {
      return images_.size() >= count && truths_.size() >= count && triggers_.size() >= count;
    }, timeout_wall_s);
  }

  ros::NodeHandle nh_;
  ros::Subscriber image_sub_, info_sub_, joint_sub_, trigger_sub_, truth_sub_;
  std::vector<sensor_msgs::ImageConstPtr> images_;
  std::vector<sensor_msgs::CameraInfoConstPtr> infos_;
  std::vector<sensor_msgs::JointStateConstPtr> joints_;
  std::vector<TriggerEventConstPtr> triggers_;
  std::vector<FrameTruthConstPtr> truths_;
};

TEST_F(SimNodeTest, PublishesFramesEncoderAndTruthInSimulatedTime) {
  waitForFrames(8, 180.0);
  ASSERT_GE(images_.size(), 8u) << "scanner_sim published too few images";

  // Images: the reference camera, in camera_optical, stamped after their exposure.
  for (const auto& image : images_) {
    EXPECT_EQ(image->width, 1920u);
    EXPECT_EQ(image->height, 1200u);
    EXPECT_EQ(image->encoding, "bgr8");
    EXPECT_EQ(image->header.frame_id, "camera_optical");
  }
  ASSERT_FALSE(infos_.empty());
  EXPECT_NEAR(infos_.front()->K[0], 12.5 / 5.86e-3, 1e-6);
  EXPECT_EQ(infos_.front()->distortion_model, "plumb_bob");

  // The laser line is in the frames: the green channel reaches well above the ambient level.
  int brightest = 0;
  for (const auto& image : images_) {
    cv::Mat channels[3];
    cv::split(cv_bridge::toCvShare(image)->image, channels);
    double max_green = 0.0;
    cv::minMaxLoc(channels[1], nullptr, &max_green);
    brightest = std::max(brightest, static_cast<int>(max_green));
  }
  EXPECT_GT(brightest, 60);

  // Trigger events and truth: one per frame, lasers alternating, images stamped later.
  ASSERT_GE(truths_.size(), 8u);
  for (size_t i = 1; i < truths_.size(); ++i) {
    EXPECT_EQ(truths_[i]->sequence, truths_[i - 1]->sequence + 1);
    ASSERT_EQ(truths_[i]->laser_ids_on.size(), 1u);
    EXPECT_NE(truths_[i]->laser_ids_on[0], truths_[i - 1]->laser_ids_on[0]);
    // 10 fps in simulated time, and the joint turns at 30 deg/s between exposures.
    const double dt = (truths_[i]->header.stamp - truths_[i - 1]->header.stamp).toSec();
    EXPECT_NEAR(dt, 0.1, 1e-6);
    const double dangle = truths_[i]->joint_angle_rad - truths_[i - 1]->joint_angle_rad;
    if (truths_[i - 1]->header.stamp.toSec() > 1.3) {
      EXPECT_NEAR(dangle, degToRad(30.0) * dt, 1e-9);
    }
    // The encoder is within a count and its noise of the truth.
    EXPECT_NEAR(truths_[i]->encoder_angle_rad,
                std::fmod(truths_[i]->joint_angle_rad, 2 * kPi), 2 * kPi / 4096 + 0.002);
  }
  // Subscriptions connect at different moments, so frames and triggers are paired by sequence.
  int paired = 0;
  for (const auto& image : images_) {
    for (const auto& trigger : triggers_) {
      if (trigger->sequence != image->header.seq) continue;
      EXPECT_GT(image->header.stamp, trigger->header.stamp);
      ++paired;
    }
  }
  EXPECT_GE(paired, 5);

  // Joint states at 200 Hz of simulated time, quantised to 12-bit counts.
  ASSERT_GT(joints_.size(), 100u);
  const double span = (joints_.back()->header.stamp - joints_.front()->header.stamp).toSec();
  EXPECT_NEAR((joints_.size() - 1) / span, 200.0, 2.0);
  const double count = 2 * kPi / 4096;
  for (const auto& js : joints_) {
    ASSERT_EQ(js->position.size(), 1u);
    EXPECT_EQ(js->name[0], topics::kJointName);
    const double counts = js->position[0] / count;
    EXPECT_NEAR(counts, std::round(counts), 1e-6);
  }
}

TEST_F(SimNodeTest, BadParametersAreRejectedWithTheirNames) {
  ros::NodeHandle pnh("~bad");
  pnh.setParam("scene", "x.yaml");
  auto message = [&]() -> std::string {
    try {
      readSimNodeOptions(pnh);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message().find("/rig'"), std::string::npos) << message();  // required, missing
  pnh.setParam("rig", "r.yaml");
  pnh.setParam("speed_deg_s_typo", 3.0);
  EXPECT_NE(message().find("speed_deg_s_typo"), std::string::npos) << message();
  pnh.deleteParam("speed_deg_s_typo");
  pnh.setParam("encoding", "yuv422");
  EXPECT_NE(message().find("yuv422"), std::string::npos) << message();
  pnh.deleteParam("encoding");
  pnh.setParam("frame_rate_hz", -5.0);
  EXPECT_NE(message().find("frame_rate_hz"), std::string::npos) << message();
  pnh.deleteParam("frame_rate_hz");
  EXPECT_EQ(message(), "");
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_sim_node");
  return RUN_ALL_TESTS();
}
