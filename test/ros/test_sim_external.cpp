// rostest for scanner_sim in external trigger mode, loaded as a nodelet.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include "scanner/FrameTruth.h"
#include "scanner/LaserState.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/topics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::spinUntil;

class SimExternalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    image_sub_ = nh_.subscribe(topics::kImage, 20, &SimExternalTest::onImage, this);
    truth_sub_ = nh_.subscribe(topics::kFrameTruth, 20, &SimExternalTest::onTruth, this);
    laser_sub_ = nh_.subscribe(topics::kLaserState, 20, &SimExternalTest::onLaser, this);
    trigger_pub_ = nh_.advertise<TriggerEvent>(topics::kTriggerEvents, 20);
  }
  void onImage(const sensor_msgs::ImageConstPtr& m) { images_.push_back(m); }
  void onTruth(const FrameTruthConstPtr& m) { truths_.push_back(m); }
  void onLaser(const LaserStateConstPtr& m) { lasers_.push_back(m); }


  ros::NodeHandle nh_;
  ros::Subscriber image_sub_, truth_sub_, laser_sub_;
  ros::Publisher trigger_pub_;
  std::vector<sensor_msgs::ImageConstPtr> images_;
  std::vector<FrameTruthConstPtr> truths_;
  std::vector<LaserStateConstPtr> lasers_;
};

TEST_F(SimExternalTest, RendersWhatEachTriggerAsksFor) {
  // Simulated time runs once the simulator is up; wait until the joint is turning.
  ASSERT_TRUE(spinUntil([] { return ros::Time::now().toSec() > 1.5; }, 60.0))
      << "no /clock from scanner_sim";
  ASSERT_TRUE(spinUntil([&] { return trigger_pub_.getNumSubscribers() > 0; }, 30.0));

  const std::vector<std::vector<int>> schedule = {{0}, {1}, {}, {0, 1}};
  std::vector<TriggerEvent> sent;
  for (size_t k = 0; k < schedule.size(); ++k) {
    TriggerEvent t;
    t.header.stamp = ros::Time::now() + ros::Duration(0.05 * (k + 1));
    t.sequence = 100 + k;
    t.exposure_s = 0.0004;
    t.laser_ids = schedule[k];
    trigger_pub_.publish(t);
    sent.push_back(t);
  }
  ASSERT_TRUE(spinUntil([&] { return truths_.size() >= sent.size() && images_.size() >= sent.size(); },
                        120.0))
      << "got " << truths_.size() << " truths and " << images_.size() << " images";
  ASSERT_EQ(truths_.size(), sent.size()) << "one frame per trigger, no more";

  std::vector<double> max_values;
  for (size_t k = 0; k < sent.size(); ++k) {
    const FrameTruth& truth = *truths_[k];
    EXPECT_EQ(truth.sequence, sent[k].sequence);
    EXPECT_EQ(truth.header.stamp, sent[k].header.stamp);
    EXPECT_EQ(truth.laser_ids_on, sent[k].laser_ids);
    // 10 deg at rest until 1.2 s, then 30 deg/s; the angle is taken at mid-exposure.
    const double mid = sent[k].header.stamp.toSec() + 0.5 * sent[k].exposure_s;
    EXPECT_NEAR(truth.joint_angle_rad, degToRad(10.0 + 30.0 * (mid - 1.2)), 1e-9);
    // Images come stamped after their exposure, in the encoding asked for.
    EXPECT_GT(images_[k]->header.stamp, sent[k].header.stamp);
    EXPECT_EQ(images_[k]->encoding, "mono8");
    double max_value = 0.0;
    cv::minMaxLoc(cv_bridge::toCvShare(images_[k])->image, nullptr, &max_value);
    max_values.push_back(max_value);
    // What the lasers emitted matches the trigger.
    ASSERT_GE(lasers_.size(), k + 1);
    const LaserState& state = *lasers_[k];
    ASSERT_EQ(state.laser_ids.size(), 2u);
    for (size_t i = 0; i < state.laser_ids.size(); ++i) {
      const bool asked = std::find(sent[k].laser_ids.begin(), sent[k].laser_ids.end(),
                                   state.laser_ids[i]) != sent[k].laser_ids.end();
      EXPECT_EQ(static_cast<bool>(state.on[i]), asked);
    }
  }
  // The frame with every laser off holds only ambient light; the others show a line.
  EXPECT_LT(max_values[2], 20.0);
  for (size_t k : {0, 1, 3}) EXPECT_GT(max_values[k], max_values[2] + 20.0) << "frame " << k;
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_sim_external");
  return RUN_ALL_TESTS();
}
