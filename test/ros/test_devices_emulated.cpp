// rostest: the device nodes over serial against the emulated microcontroller (devices_emulated.test).
#include <gtest/gtest.h>

#include <signal.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/JointState.h>
#include <std_srvs/Trigger.h>

#include "scanner/JointCommand.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/topics.h"
#include "../support/processes.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::spinUntil;

double realtimeNow() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// One line of the emulator's log: host_time_s,device_us,event,value.
struct LogEvent {
  double host_s = 0;
  uint64_t device_us = 0;
  std::string event;
  long long value = 0;
};

std::vector<LogEvent> readLog(const std::string& path) {
  std::vector<LogEvent> events;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    LogEvent e;
    std::string field;
    try {
      std::getline(s, field, ',');
      e.host_s = std::stod(field);
      std::getline(s, field, ',');
      e.device_us = std::stoull(field);
      std::getline(s, e.event, ',');
      std::getline(s, field, ',');
      e.value = std::stoll(field);
    } catch (const std::exception&) {
      continue;  // the header, or a line being written
    }
    events.push_back(e);
  }
  return events;
}

class DevicesEmulatedTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ros::NodeHandle pnh("~");
    ASSERT_TRUE(pnh.getParam("log", log_path_));
    ASSERT_TRUE(pnh.getParam("calibration", calibration_));
    pnh.param("duration_s", duration_s_, 10.0);
    trigger_sub_ = nh_.subscribe<TriggerEvent>(topics::kTriggerEvents, 500,
        [this](const TriggerEvent::ConstPtr& m) { triggers_.push_back(*m); });
    joint_sub_ = nh_.subscribe<sensor_msgs::JointState>(topics::kJointStates, 2000,
        [this](const sensor_msgs::JointState::ConstPtr& m) {
          joints_.push_back(*m);
          joint_wall_.push_back(realtimeNow());
        });
    diag_sub_ = nh_.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 100,
        [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
          for (const auto& s : m->status) diagnostics_[s.name] = s;
        });
    command_pub_ = nh_.advertise<JointCommand>(topics::kJointCommand, 10);
  }

  // Waits until the lasers fire (the log shows a lasers-on change within the last 0.5 s).
  bool lasersFiring(double timeout_s) {
    return spinUntil([&] {
      const auto log = readLog(log_path_);
      const double now = realtimeNow();
      for (auto it = log.rbegin(); it != log.rend() && it->host_s > now - 0.5; ++it) {
        if (it->event == "lasers" && it->value != 0) return true;
      }
      return false;
    }, timeout_s);
  }

  std::string diagnosticsText() {
    std::string text;
    for (const auto& [name, s] : diagnostics_) {
      text += name + ": " + std::to_string(s.level) + " " + s.message + "\n";
    }
    return text;
  }

  ros::NodeHandle nh_;
  std::string log_path_, calibration_;
  double duration_s_ = 10.0;
  ros::Subscriber trigger_sub_, joint_sub_, diag_sub_;
  ros::Publisher command_pub_;
  std::vector<TriggerEvent> triggers_;
  std::vector<sensor_msgs::JointState> joints_;
  std::vector<double> joint_wall_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> diagnostics_;
};

TEST_F(DevicesEmulatedTest, TriggerRateClockAndScheduleHold) {
  ASSERT_TRUE(lasersFiring(30.0)) << "the lasers never fired; diagnostics:\n" << diagnosticsText();
  // Let the clock estimate gather its exchanges, then measure over duration_s.
  spinUntil([] { return false; }, 3.0);
  triggers_.clear();
  const double from = realtimeNow();
  spinUntil([] { return false; }, duration_s_);
  const double to = realtimeNow();
  spinUntil([] { return false; }, 0.5);
  ASSERT_GT(triggers_.size(), 10u);

  // The emulator's rising trigger edges in host time are the truth of each exposure start.
  std::vector<double> edges;
  for (const LogEvent& e : readLog(log_path_)) {
    if (e.event == "trigger" && e.value == 1 && e.host_s > from - 1.0 && e.host_s < to + 1.0) {
      edges.push_back(e.host_s);
    }
  }
  ASSERT_GT(edges.size(), triggers_.size() / 2);
  std::vector<double> errors_us;
  size_t gaps = 0;
  for (size_t i = 0; i < triggers_.size(); ++i) {
    const double stamp = triggers_[i].header.stamp.toSec();
    const auto it = std::lower_bound(edges.begin(), edges.end(), stamp);
    double nearest = 1e9;
    if (it != edges.end()) nearest = *it - stamp;
    if (it != edges.begin() && std::abs(*(it - 1) - stamp) < std::abs(nearest)) {
      nearest = *(it - 1) - stamp;
    }
    errors_us.push_back(-nearest * 1e6);  // stamp - truth
    if (i > 0 && triggers_[i].sequence != triggers_[i - 1].sequence + 1) ++gaps;
    // alternate: laser 0, then laser 1, by the device's pulse number.
    EXPECT_EQ(triggers_[i].laser_ids, std::vector<int>{static_cast<int>(triggers_[i].sequence % 2)})
        << "pulse " << triggers_[i].sequence;
  }
  std::vector<double> abs_errors;
  double mean = 0;
  for (double e : errors_us) {
    abs_errors.push_back(std::abs(e));
    mean += e / errors_us.size();
  }
  std::sort(abs_errors.begin(), abs_errors.end());
  const double span = triggers_.back().header.stamp.toSec() - triggers_.front().header.stamp.toSec();
  const double rate = (triggers_.size() - 1) / span;
  std::vector<double> periods;
  for (size_t i = 1; i < triggers_.size(); ++i) {
    periods.push_back((triggers_[i].header.stamp - triggers_[i - 1].header.stamp).toSec());
  }
  const auto [pmin, pmax] = std::minmax_element(periods.begin(), periods.end());
  std::printf("trigger over %.1f s of wall time: %zu events, %.3f Hz from their stamps (41 asked), "
              "%zu sequence gaps, periods %.3f..%.3f ms\n",
              to - from, triggers_.size(), rate, gaps, *pmin * 1e3, *pmax * 1e3);
  std::printf("clock mapping: stamp - true exposure start: mean %+.1f us, median |.| %.1f us, "
              "p95 %.1f us, max %.1f us\n",
              mean, abs_errors[abs_errors.size() / 2], abs_errors[abs_errors.size() * 95 / 100],
              abs_errors.back());
  EXPECT_NEAR(rate, 41.0, 0.05);
  EXPECT_EQ(gaps, 0u);
  EXPECT_NEAR(static_cast<double>(triggers_.size()), 41.0 * (to - from), 41.0 * 0.5 + 3);
  // With 2 ms of reply jitter the fastest exchanges still bound the error to well under a ms.
  EXPECT_LT(abs_errors[abs_errors.size() / 2], 300.0);
  EXPECT_LT(abs_errors.back(), 1000.0);

  for (const char* name : {"trigger_sync: device link", "laser_controller: device link",
                           "joint_driver: device link", "laser_controller: lasers",
                           "trigger_sync: trigger_events topic status"}) {
    ASSERT_TRUE(diagnostics_.count(name)) << name << "\n" << diagnosticsText();
    EXPECT_EQ(diagnostics_[name].level, diagnostic_msgs::DiagnosticStatus::OK)
        << name << ": " << diagnostics_[name].message;
  }
}

// trigger_sync pairs the camera's frames (camera_info) with its pulses: a frame lost by the camera
// leaves its trigger without a frame, a frame no pulse exposed is a frame without a trigger, and
// the diagnostics count both.
TEST_F(DevicesEmulatedTest, FramesArePairedWithTheirTriggersAndTheMisfitsCounted) {
  ASSERT_TRUE(lasersFiring(30.0)) << diagnosticsText();
  ros::Publisher info_pub = nh_.advertise<sensor_msgs::CameraInfo>(topics::kCameraInfo, 100);
  ASSERT_TRUE(spinUntil([&] { return info_pub.getNumSubscribers() > 0; }, 10.0));
  auto value = [&](const std::string& key) {
    const auto& s = diagnostics_["trigger_sync: frame pairing"];
    for (const auto& kv : s.values) {
      if (kv.key == key) return std::stoll(kv.value);
    }
    return -1LL;
  };
  const size_t first = triggers_.size();
  size_t published = 0, lost = 0, extra = 0, next = first;
  uint32_t seq = 0;
  spinUntil([&] {
    for (; next < triggers_.size(); ++next) {
      const TriggerEvent& t = triggers_[next];
      sensor_msgs::CameraInfo info;
      info.header.seq = seq++;
      // The camera's own stamp: the end of the exposure plus readout and transfer.
      info.header.stamp = t.header.stamp + ros::Duration(t.exposure_s + 0.015);
      if ((next - first) % 7 == 3) {
        ++lost;  // the camera dropped this frame
      } else {
        info_pub.publish(info);
        ++published;
      }
      if ((next - first) % 11 == 5 && (next - first) % 7 != 3) {
        // A frame no trigger exposed (e.g. a software trigger), 5 ms after the last one.
        info.header.stamp += ros::Duration(0.005);
        info.header.seq = seq++;
        info_pub.publish(info);
        ++extra;
      }
    }
    return next - first >= 200;
  }, 20.0);
  // The first report after the last frames are decided, before the pulses that follow (the
  // camera has stopped, so they do lack frames) overflow the 64 kept.
  const double last_frame = realtimeNow();
  ASSERT_TRUE(spinUntil([&] {
    if (realtimeNow() < last_frame + 0.2) diagnostics_.erase("trigger_sync: frame pairing");
    return diagnostics_.count("trigger_sync: frame pairing") > 0;
  }, 5.0));
  std::printf("pairing: %zu frames published, %zu lost, %zu extra; trigger_sync counts %lld with "
              "a trigger, %lld without, %lld triggers without a frame\n",
              published, lost, extra, value("frames with a trigger"),
              value("frames without a trigger"), value("triggers without a frame"));
  EXPECT_EQ(value("frames without a trigger"), static_cast<long long>(extra));
  EXPECT_EQ(value("frames with a trigger"), static_cast<long long>(published));
  // The last pulses of the run may still wait for their frame.
  EXPECT_NEAR(value("triggers without a frame"), static_cast<long long>(lost), 1);
  EXPECT_EQ(diagnostics_["trigger_sync: frame pairing"].level,
            diagnostic_msgs::DiagnosticStatus::WARN);
}

TEST_F(DevicesEmulatedTest, JointStreamsAtTwoHundredHertzAndFollowsCommands) {
  ASSERT_TRUE(spinUntil([&] { return joints_.size() > 50; }, 30.0)) << diagnosticsText();
  joints_.clear();
  joint_wall_.clear();
  JointCommand velocity;
  velocity.mode = JointCommand::VELOCITY;
  velocity.velocity_rad_s = degToRad(30.0);
  command_pub_.publish(velocity);
  spinUntil([] { return false; }, 3.0);
  ASSERT_GT(joints_.size(), 300u);
  const double rate = (joints_.size() - 1) / (joint_wall_.back() - joint_wall_.front());
  const size_t n = joints_.size();
  const double speed = (joints_[n - 1].position[0] - joints_[n - 101].position[0]) /
                       (joints_[n - 1].header.stamp - joints_[n - 101].header.stamp).toSec();
  std::printf("joint_states: %.1f Hz (wall clock), speed %.3f deg/s (30 commanded)\n", rate,
              radToDeg(speed));
  EXPECT_GT(rate, 100.0);
  EXPECT_NEAR(radToDeg(speed), 30.0, 0.3);

  // A position 90 deg on, then homing: the encoder's zero, counted from there.
  JointCommand position;
  position.mode = JointCommand::POSITION;
  position.position_rad = joints_.back().position[0] + degToRad(90.0);
  position.max_speed_rad_s = degToRad(45.0);
  command_pub_.publish(position);
  ASSERT_TRUE(spinUntil([&] {
    return std::abs(joints_.back().position[0] - position.position_rad) < 2 * kPi / 4096 &&
           joints_.back().velocity[0] == 0.0;
  }, 10.0)) << "at " << radToDeg(joints_.back().position[0]) << " deg, asked "
            << radToDeg(position.position_rad);
  ros::ServiceClient home = nh_.serviceClient<std_srvs::Trigger>("/joint_driver/home");
  std_srvs::Trigger call;
  ASSERT_TRUE(home.call(call));
  EXPECT_TRUE(call.response.success) << call.response.message;
  ASSERT_TRUE(spinUntil([&] {
    return std::abs(joints_.back().position[0]) < 1.5 * 2 * kPi / 4096 &&
           joints_.back().velocity[0] == 0.0;
  }, 20.0)) << "at " << radToDeg(joints_.back().position[0]) << " deg after homing";

  // Too fast: refused, and said so in the diagnostics.
  velocity.velocity_rad_s = degToRad(500.0);
  command_pub_.publish(velocity);
  ASSERT_TRUE(spinUntil([&] {
    return diagnostics_.count("joint_driver: joint") &&
           diagnostics_["joint_driver: joint"].message.find("exceeds the limit") != std::string::npos;
  }, 5.0)) << diagnosticsText();
}

TEST_F(DevicesEmulatedTest, StoppingTheTriggerDarkensTheLasers) {
  ASSERT_TRUE(lasersFiring(30.0));
  ros::ServiceClient stop = nh_.serviceClient<std_srvs::Trigger>("/trigger_sync/stop");
  ros::ServiceClient start = nh_.serviceClient<std_srvs::Trigger>("/trigger_sync/start");
  std_srvs::Trigger call;
  ASSERT_TRUE(stop.call(call));
  ASSERT_TRUE(call.response.success) << call.response.message;
  const double stopped = realtimeNow();
  spinUntil([] { return false; }, 1.0);
  for (const LogEvent& e : readLog(log_path_)) {
    if (e.host_s > stopped + 0.05) {
      EXPECT_FALSE(e.event == "lasers" && e.value != 0) << "a laser fired " << e.host_s - stopped
                                                        << " s after the trigger stopped";
      EXPECT_FALSE(e.event == "trigger" && e.value == 1) << "a pulse after the stop";
    }
  }
  ASSERT_TRUE(start.call(call));
  EXPECT_TRUE(call.response.success) << call.response.message;
  EXPECT_TRUE(lasersFiring(5.0));
}

// A device whose replies stop (its transmit line broken): the nodes report it in their
// diagnostics, fall back to a probe a second, and the firmware's watchdog switches the lasers off.
// When it answers again the lasers are armed again.
TEST_F(DevicesEmulatedTest, ADeviceThatStopsAnsweringIsReportedAndItsLasersGoOff) {
  ASSERT_TRUE(lasersFiring(30.0)) << diagnosticsText();
  // The emulator is no ROS node: found by its command line.
  std::string pids;
  test_support::run("pgrep -f 'firmware_emulator --link-dir'", &pids);
  const int emulator = std::atoi(pids.c_str());
  ASSERT_GT(emulator, 0);
  ASSERT_EQ(::kill(emulator, SIGUSR1), 0);
  const double muted = realtimeNow();
  const char* link = "laser_controller: device link";
  ASSERT_TRUE(spinUntil([&] {
    return diagnostics_.count(link) &&
           diagnostics_[link].level == diagnostic_msgs::DiagnosticStatus::ERROR &&
           diagnostics_[link].message.find("stopped answering") != std::string::npos;
  }, 5.0)) << diagnosticsText();
  spinUntil([] { return false; }, 1.5);
  double trip = 0, last_on = 0;
  for (const LogEvent& e : readLog(log_path_)) {
    if (e.event == "watchdog" && e.value == 1 && e.host_s > muted && trip == 0) trip = e.host_s;
    if (e.event == "lasers" && e.value != 0) last_on = e.host_s;
  }
  std::printf("muted device: the laser watchdog tripped %.0f ms after the replies stopped; the "
              "last laser pulse began %.0f ms after\n", (trip - muted) * 1e3, (last_on - muted) * 1e3);
  ASSERT_GT(trip, 0.0) << "the lasers stayed armed on a device that does not answer";
  // The host notices after stale_after_s (0.5 s) and stops its heartbeats; 200 ms later it trips.
  EXPECT_LT(trip - muted, 0.5 + 0.2 + 0.15);
  EXPECT_LE(last_on, trip);
  ASSERT_EQ(::kill(emulator, SIGUSR1), 0);
  EXPECT_TRUE(lasersFiring(10.0)) << "not armed again after the device answered\n"
                                  << diagnosticsText();
}

// Ctrl-C: the node disarms the lasers itself before it exits. SIGKILL: nothing of the node runs,
// and the firmware's 200 ms watchdog switches them off. (The launch respawns the node.)
TEST_F(DevicesEmulatedTest, LasersGoOffWhenTheControllerStopsOrIsKilled) {
  for (int sig : {SIGINT, SIGKILL}) {
    ASSERT_TRUE(lasersFiring(30.0)) << "signal " << sig << "\n" << diagnosticsText();
    const int pid = test_support::pidOf("/laser_controller");
    ASSERT_GT(pid, 0);
    const double sent = realtimeNow();
    ASSERT_EQ(::kill(pid, sig), 0);
    spinUntil([] { return false; }, 0.7);  // the respawn waits 1 s
    double last_on = 0, trip = 0, first_off_after = 0;
    for (const LogEvent& e : readLog(log_path_)) {
      if (e.event == "lasers" && e.value != 0) last_on = e.host_s;
      if (e.event == "watchdog" && e.value == 1 && e.host_s > sent && trip == 0) trip = e.host_s;
      if (e.event == "lasers" && e.value == 0 && e.host_s > sent && first_off_after == 0) {
        first_off_after = e.host_s;
      }
    }
    std::printf("signal %d: the last laser pulse began %.1f ms after the signal; laser "
                "watchdog %s\n", sig, (last_on - sent) * 1e3,
                trip ? ("tripped " + std::to_string((trip - sent) * 1e3) + " ms after it").c_str()
                     : "did not trip");
    if (sig == SIGKILL) {
      ASSERT_GT(trip, 0.0) << "the watchdog did not trip after SIGKILL";
      EXPECT_LE(trip - sent, 0.2 + 0.03);  // the emulator's loop may run late on a loaded machine
      EXPECT_LE(last_on, trip);
    } else {
      // Disarmed by the node before a watchdog could act: the last heartbeat went out at most
      // 50 ms before the signal, so the watchdog cannot trip before 150 ms. (Locally the last
      // pulse begins 52-90 ms after the signal; a loaded CI machine has taken 102 ms.) The
      // channel's watchdog trips later anyway, once the node has closed its port.
      EXPECT_LT(last_on - sent, 0.15) << "the lasers kept firing after Ctrl-C";
      if (trip > 0) {
        EXPECT_LT(last_on, trip - 0.05);
      }
    }
  }
}

// Bad input: a missing port is reported and retried without flooding the log; a schedule that
// names a laser the calibration lacks stops the node at start-up.
TEST_F(DevicesEmulatedTest, BadPortAndBadScheduleAreReportedClearly) {
  std::string out;
  const int missing = test_support::run(
      // roscpp takes no lists on the command line: the outputs go to the parameter server.
      "rosparam set /trigger_missing/outputs '[0, 1]' && "
      "timeout 4 rosrun scanner trigger_sync __name:=trigger_missing _device:=serial "
      "_port:=/dev/scanner_no_such_port _retry_period_s:=0.25 "
      "trigger_events:=/unused_trigger_events camera/camera_info:=/unused_info",
      &out);
  EXPECT_EQ(missing, 124) << "it should keep running and retrying:\n" << out;
  size_t mentions = 0;
  for (size_t at = out.find("does not exist"); at != std::string::npos;
       at = out.find("does not exist", at + 1)) {
    ++mentions;
  }
  EXPECT_EQ(mentions, 1u) << "logged once, not on every retry:\n" << out;
  EXPECT_NE(out.find("/dev/scanner_no_such_port"), std::string::npos) << out;

  const int bad = test_support::run(
      "rosparam set /laser_bad/outputs '[0, 1]' && "
      "timeout 20 rosrun scanner laser_controller __name:=laser_bad _device:=sim _calibration:=" +
          calibration_ + " '_schedule:=0 | 5'",
      &out);
  EXPECT_EQ(bad, 1) << out;
  EXPECT_NE(out.find("laser 5, which is wired to no output"), std::string::npos) << out;
  const int uncalibrated = test_support::run(
      "rosparam set /laser_bad2/outputs '[0, 7]' && "
      "timeout 20 rosrun scanner laser_controller __name:=laser_bad2 _device:=sim _calibration:=" +
          calibration_,
      &out);
  EXPECT_EQ(uncalibrated, 1) << out;
  EXPECT_NE(out.find("drives laser 7, which the calibration"), std::string::npos) << out;
}

// An output may name a colour: every calibrated laser of it (both of the cross-line projector's
// lasers are green). trigger_sync needs the calibration for that; a colour no laser has is refused.
TEST_F(DevicesEmulatedTest, ColourOutputsAreResolvedThroughTheCalibration) {
  std::string out;
  const int no_calibration = test_support::run(
      "rosparam set /trigger_colour/outputs '[green]' && "
      "timeout 20 rosrun scanner trigger_sync __name:=trigger_colour _device:=sim",
      &out);
  EXPECT_EQ(no_calibration, 1) << out;
  EXPECT_NE(out.find("parameter 'outputs' entry 'green' is no laser id; to wire a colour, set "
                     "the parameter 'calibration'"),
            std::string::npos)
      << out;
  const int green = test_support::run(
      "rosparam set /laser_colour/outputs '[green]' && "
      "timeout 4 rosrun scanner laser_controller __name:=laser_colour _device:=sim _calibration:=" +
          calibration_ + " laser_settings:=/unused_laser_settings",
      &out);
  EXPECT_EQ(green, 124) << "it should run:\n" << out;
  EXPECT_NE(out.find("outputs [[0, 1]], schedule 0 1"), std::string::npos) << out;
  const int cyan = test_support::run(
      "rosparam set /laser_cyan/outputs '[0, cyan]' && "
      "timeout 20 rosrun scanner laser_controller __name:=laser_cyan _device:=sim _calibration:=" +
          calibration_,
      &out);
  EXPECT_EQ(cyan, 1) << out;
  EXPECT_NE(out.find("laser output 1 drives every cyan laser, but the calibration"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("(its colours: green)"), std::string::npos) << out;
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_devices_emulated");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
