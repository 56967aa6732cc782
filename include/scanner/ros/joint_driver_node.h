// joint_driver: the rotating joint on the microcontroller's joint channel: velocity and position
// commands to the stepper (topics::kJointCommand), speed and acceleration limits, optional
// position limits, homing to the encoder's zero, an optional sweep (turn N revolutions at a speed,
// as a scan does) or, for mobile mapping, a held angle or a swing back and forth from it, and
// sensor_msgs/JointState from every encoder sample (200 Hz from the reference
// firmware), stamped with the sample's device time mapped to ROS time.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include "scanner/JointCommand.h"
#include "scanner/ros/device_link.h"
#include "scanner/ros/node_diagnostics.h"

namespace scanner {

struct JointDriverOptions {
  DeviceLinkOptions link;
  std::string joint_name = "scanner_joint";
  int encoder_bits = 12;               // counts per revolution = 2^bits
  double max_speed_deg_s = 60.0;
  double max_accel_deg_s2 = 100.0;
  bool position_limited = false;       // position commands outside [min, max] are refused
  double min_position_deg = -1e9, max_position_deg = 1e9;
  bool home_on_start = false;
  double sweep_speed_deg_s = 0.0;      // != 0: turn sweep_revolutions at this speed, then stop
  double sweep_revolutions = 1.0;      // 0: turn until stopped
  double sweep_extra_deg = 2.0;        // beyond the revolutions, so the last frames are complete
  double sweep_start_delay_s = 1.0;    // after the first encoder sample (ROS time)
  // Mobile mapping: the joint held at an angle (after homing, when home_on_start), or swung
  // back and forth between hold_deg and hold_deg + swing_deg at swing_speed_deg_s, as long as
  // the node runs.
  std::optional<double> hold_deg;
  double swing_deg = 0.0;
  double swing_speed_deg_s = 10.0;
  double min_rate_hz = 100.0;          // the encoder stream's diagnostics threshold
};

// Reads and validates the private parameters; throws std::invalid_argument naming the parameter.
JointDriverOptions readJointDriverOptions(const ros::NodeHandle& private_nh);

// The joint's multi-turn angle of an encoder sample, rad.
double encoderAngleRad(int32_t turns, uint16_t count, int encoder_bits);

class JointDriverNode {
 public:
  JointDriverNode(ros::NodeHandle nh, ros::NodeHandle private_nh, const JointDriverOptions& options);
  // Stops the joint (best effort; the firmware's link watchdog stops it otherwise).
  ~JointDriverNode();
  JointDriverNode(const JointDriverNode&) = delete;
  JointDriverNode& operator=(const JointDriverNode&) = delete;

 private:
  void onDeviceEvent(const scanner_fw::Frame& frame);
  void onCommand(const JointCommand::ConstPtr& command);
  void supervise(bool fresh);
  // hold_deg: to the held angle, then between the swing's ends each time one is reached; the
  // move again when the joint rests elsewhere. A command or service of the operator's ends it.
  void hold(double position, uint8_t flags);
  void takeOver(const std::string& by);
  bool execute(const JointCommand& command, std::string* error);
  bool home(std::string* error);  // to the encoder's zero at the joint's speed limit
  bool onHome(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  void jointDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat);

  JointDriverOptions options_;
  ros::NodeHandle nh_;
  ros::Publisher joint_pub_;
  ros::Subscriber command_sub_;
  ros::ServiceServer home_srv_, stop_srv_;

  std::atomic<bool> limits_sent_{false};
  std::atomic<bool> start_done_{false};  // homing / sweep issued
  // Holding or swinging (the supervision's timer alone): the end of the swing last commanded
  // (0: hold_deg, 1: the far one), and whether homing, when asked, is done.
  std::optional<int> swing_end_;
  bool hold_homed_ = false;
  std::optional<double> resting_since_s_;  // wall time the joint came to rest off its target
  std::atomic<bool> operator_took_over_{false};
  // note: shared by the link thread (samples) and the spinner (commands, timers).
  std::mutex mutex_;
  std::optional<double> first_sample_s_;
  double position_rad_ = 0.0;
  double speed_rad_s_ = 0.0;
  uint8_t flags_ = 0;
  uint64_t samples_ = 0, unmapped_ = 0, refused_ = 0;
  std::string last_refusal_;

  // Last, so that they stop first: their timers and the link's thread call the tasks and
  // handlers, which read the members above. The destructor stops the diagnostics' tasks, leaves
  // the device safe and closes the channel, in this order.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* joint_diag_ = nullptr;
  std::unique_ptr<DeviceChannel> channel_;
};

}  // namespace scanner
