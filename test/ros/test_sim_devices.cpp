// rostest: trigger_sync, laser_controller and joint_driver against the firmware inside scanner_sim.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include "scanner/FrameTruth.h"
#include "scanner/LaserSettings.h"
#include "scanner/LaserState.h"
#include "scanner/SetLaserPower.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/topics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::spinUntil;

class SimDevicesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    trigger_sub_ = nh_.subscribe<TriggerEvent>(topics::kTriggerEvents, 200,
        [this](const TriggerEvent::ConstPtr& m) { triggers_[m->sequence] = *m; });
    truth_sub_ = nh_.subscribe<FrameTruth>(topics::kFrameTruth, 200,
        [this](const FrameTruth::ConstPtr& m) { truths_[m->sequence] = *m; });
    joint_sub_ = nh_.subscribe<sensor_msgs::JointState>(topics::kJointStates, 2000,
        [this](const sensor_msgs::JointState::ConstPtr& m) { joints_.push_back(*m); });
    settings_sub_ = nh_.subscribe<LaserSettings>(topics::kLaserSettings, 10,
        [this](const LaserSettings::ConstPtr& m) { settings_ = *m; });
    state_sub_ = nh_.subscribe<LaserState>(topics::kLaserState, 200,
        [this](const LaserState::ConstPtr& m) { states_.push_back(*m); });
    diag_sub_ = nh_.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 100,
        [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
          for (const auto& s : m->status) diagnostics_[s.name] = s;
        });
  }

  // The recorded joint angle at a time, linearly between the samples around it.
  double jointAt(double t) const {
    for (size_t i = 1; i < joints_.size(); ++i) {
      const double t0 = joints_[i - 1].header.stamp.toSec(), t1 = joints_[i].header.stamp.toSec();
      if (t0 <= t && t <= t1) {
        const double a = (t - t0) / (t1 - t0);
        return (1 - a) * joints_[i - 1].position[0] + a * joints_[i].position[0];
      }
    }
    return NAN;
  }

  ros::NodeHandle nh_;
  ros::Subscriber trigger_sub_, truth_sub_, joint_sub_, settings_sub_, state_sub_, diag_sub_;
  std::vector<LaserState> states_;  // what the simulated lasers emitted, per frame
  std::map<uint64_t, TriggerEvent> triggers_;
  std::map<uint64_t, FrameTruth> truths_;
  std::vector<sensor_msgs::JointState> joints_;
  LaserSettings settings_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics_;
};

// First: the launch tells trigger_sync to wait for a stage that only this test stands for. Until
// it announces, the devices run (the encoder is heard) but the camera is not fired; then it is.
ros::Publisher stage_ready;  // kept for the later tests: its latched message starts the trigger

TEST_F(SimDevicesTest, TheTriggerWaitsForTheStagesOfTheChain) {
  ASSERT_TRUE(spinUntil([&] { return joints_.size() >= 20; }, 60.0)) << "no encoder";
  spinUntil([] { return false; }, 3.0);
  EXPECT_TRUE(triggers_.empty()) << triggers_.size() << " trigger events before the stage was ready";
  stage_ready = nh_.advertise<std_msgs::String>(topics::stageReadyTopic("test_stage"), 1, true);
  std_msgs::String name;
  name.data = "test_stage";
  stage_ready.publish(name);
  EXPECT_TRUE(spinUntil([&] { return triggers_.size() >= 5; }, 30.0))
      << triggers_.size() << " trigger events after the stage announced";
}

TEST_F(SimDevicesTest, TriggerEventsCarryTheTrueExposureTimesAndLasers) {
  // 6 s of simulated time: the clock estimate has settled after the first seconds.
  ASSERT_TRUE(spinUntil([&] { return truths_.size() >= 120; }, 200.0))
      << "only " << truths_.size() << " frames rendered and " << triggers_.size()
      << " trigger events";
  spinUntil([] { return false; }, 1.0);  // the last events and diagnostics

  std::vector<double> errors_us;
  size_t checked_lasers = 0;
  for (const auto& [sequence, truth] : truths_) {
    const auto it = triggers_.find(sequence);
    if (it == triggers_.end()) continue;
    const TriggerEvent& event = it->second;
    // Skip the first second while the clock estimate settles.
    if (truth.header.stamp.toSec() < truths_.begin()->second.header.stamp.toSec() + 1.0) continue;
    errors_us.push_back((event.header.stamp - truth.header.stamp).toSec() * 1e6);
    EXPECT_EQ(event.laser_ids, truth.laser_ids_on) << "sequence " << sequence;
    // alternate_ambient: laser 0, laser 1, none, in turn from the trigger's start (sequence 0,
    // before this test subscribed).
    const std::vector<std::vector<int>> cycle = {{0}, {1}, {}};
    EXPECT_EQ(truth.laser_ids_on, cycle[sequence % 3]) << "sequence " << sequence;
    ++checked_lasers;
  }
  ASSERT_GE(errors_us.size(), 80u);
  std::vector<double> abs_errors;
  for (double e : errors_us) abs_errors.push_back(std::abs(e));
  std::sort(abs_errors.begin(), abs_errors.end());
  double mean = 0;
  for (double e : errors_us) mean += e / errors_us.size();
  const double median = abs_errors[abs_errors.size() / 2];
  const double p95 = abs_errors[abs_errors.size() * 95 / 100];
  std::printf("trigger stamp - true exposure start over %zu frames: mean %+.1f us, median |.| "
              "%.1f us, p95 %.1f us, max %.1f us\n",
              errors_us.size(), mean, median, p95, abs_errors.back());
  // ROS time in the simulator moves in 1 ms steps of /clock: the host's half of the exchange is
  // quantised to it (about -0.5 ms of bias; the encoder's stamps carry the same).
  EXPECT_LT(abs_errors.back(), 2500.0);
  EXPECT_LT(median, 800.0);
  EXPECT_GE(checked_lasers, 80u);

  // The encoder: at least 100 Hz, and its angle at the exposure matches the true encoder reading.
  ASSERT_GT(joints_.size(), 200u);
  const double span = joints_.back().header.stamp.toSec() - joints_.front().header.stamp.toSec();
  const double rate = (joints_.size() - 1) / span;
  std::printf("joint_states: %zu samples at %.1f Hz (simulated time)\n", joints_.size(), rate);
  EXPECT_GT(rate, 100.0);
  std::vector<double> angle_errors;
  for (const auto& [sequence, truth] : truths_) {
    const auto it = triggers_.find(sequence);
    if (it == triggers_.end()) continue;
    const double mid = it->second.header.stamp.toSec() + 0.5 * it->second.exposure_s;
    const double angle = jointAt(mid + 0.002);  // the simulated encoder's 2 ms latency
    if (std::isnan(angle)) continue;
    const double wrapped = std::remainder(angle - truth.encoder_angle_rad, 2 * kPi);
    angle_errors.push_back(std::abs(wrapped));
  }
  ASSERT_GT(angle_errors.size(), 50u);
  std::sort(angle_errors.begin(), angle_errors.end());
  const double count = 2 * kPi / 4096;
  std::printf("encoder at exposure vs truth: median %.2f counts, max %.2f counts\n",
              angle_errors[angle_errors.size() / 2] / count, angle_errors.back() / count);
  EXPECT_LT(angle_errors[angle_errors.size() / 2], 1.0 * count);

  // The joint turned at the sweep's 30 deg/s.
  const double turned = joints_.back().position[0] - joints_[joints_.size() - 201].position[0];
  const double dt = joints_.back().header.stamp.toSec() - joints_[joints_.size() - 201].header.stamp.toSec();
  EXPECT_NEAR(radToDeg(turned / dt), 30.0, 0.5);

  // What laser_controller set, and the diagnostics of all three nodes.
  EXPECT_TRUE(settings_.enabled);
  EXPECT_TRUE(settings_.armed);
  EXPECT_EQ(settings_.schedule_steps, 3u);
  for (const char* name : {"trigger_sync: device link", "laser_controller: device link",
                           "joint_driver: device link", "laser_controller: lasers",
                           "scanner_sim: simulation"}) {
    ASSERT_TRUE(diagnostics_.count(name)) << "no diagnostics '" << name << "'";
    EXPECT_EQ(diagnostics_[name].level, diagnostic_msgs::DiagnosticStatus::OK)
        << name << ": " << diagnostics_[name].message;
  }
  for (const auto& [name, status] : diagnostics_) {
    std::printf("diagnostics %s: %d %s\n", name.c_str(), status.level, status.message.c_str());
  }
}

// ~set_power sets a laser's output: laser_controller reports it per laser, and the simulated
// laser emits at it (the firmware's per-output power, mapped to the lasers by the rig's wiring).
TEST_F(SimDevicesTest, SetPowerReachesTheLaserOnItsOutput) {
  ASSERT_TRUE(spinUntil([&] { return settings_.armed && states_.size() >= 3; }, 60.0));
  EXPECT_EQ(settings_.laser_ids, (std::vector<int>{0, 1}));
  EXPECT_EQ(settings_.power_percent, (std::vector<float>{100.0f, 100.0f}));
  ros::ServiceClient client = nh_.serviceClient<SetLaserPower>("/laser_controller/set_power");
  ASSERT_TRUE(client.waitForExistence(ros::Duration(10.0)));
  SetLaserPower srv;
  srv.request.laser_id = 5;
  srv.request.percent = 50.0f;
  ASSERT_TRUE(client.call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_EQ(srv.response.message, "laser 5 is wired to no output (outputs: [0, 1])");
  srv.request.laser_id = 1;
  ASSERT_TRUE(client.call(srv));
  EXPECT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_EQ(srv.response.message, "set output 1 (laser 1 alone) to 50 %");
  ASSERT_TRUE(spinUntil([&] { return settings_.power_percent == std::vector<float>{100.0f, 50.0f}; },
                        5.0));
  // Frames exposed from now on: laser 1 at 50 %, laser 0 still at 100 %.
  const size_t from = states_.size() + 3;  // past the frames already on their way
  ASSERT_TRUE(spinUntil([&] { return states_.size() >= from + 6; }, 60.0));
  size_t lit[2] = {0, 0};
  for (size_t k = from; k < states_.size(); ++k) {
    const LaserState& s = states_[k];
    ASSERT_EQ(s.laser_ids, (std::vector<int>{0, 1}));
    for (size_t i = 0; i < 2; ++i) {
      if (!s.on[i]) continue;
      EXPECT_EQ(s.power_percent[i], i == 1 ? 50.0f : 100.0f) << "sequence " << s.sequence;
      ++lit[i];
    }
  }
  EXPECT_GE(lit[0], 1u);
  EXPECT_GE(lit[1], 1u);
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_sim_devices");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
