// laser_controller: the lasers' firing schedule (cross-line: A, B alternating, optionally a frame
// with every laser off; coded: all sheets at once), their PWM power, and arming them, on the
// microcontroller's laser channel. Its heartbeats feed the firmware's laser watchdog: if this node
// dies, however it dies, the lasers are off within the watchdog's timeout (200 ms). It disarms the
// lasers when it shuts down. Publishes what the lasers are set to do (topics::kLaserSettings).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include "scanner/SetLaserPower.h"
#include "scanner/core/laser_schedule.h"
#include "scanner/ros/device_link.h"
#include "scanner/ros/node_diagnostics.h"

namespace scanner {

struct LaserControllerOptions {
  DeviceLinkOptions link;
  std::string calibration_path;        // required: the lasers must be calibrated
  // Required (parameter `outputs`): the lasers each output drives, one entry per output, a laser
  // id or a colour of the calibration's lasers (laser_schedule.h parseLaserWiring).
  LaserWiring wiring;
  LaserSchedule schedule;              // parsed from the `schedule` parameter (laser_schedule.h)
  std::vector<double> power_percent;   // per output, 0..100 (default 100 each)
  bool enable = true;                  // arm the lasers as soon as the device answers
  double watchdog_s = 0.2;             // the firmware's laser watchdog
};

// Reads and validates the private parameters, and the calibration's lasers; throws
// std::invalid_argument naming the parameter (an output or a schedule naming a laser the
// calibration lacks, a colour none of its lasers has).
LaserControllerOptions readLaserControllerOptions(const ros::NodeHandle& private_nh);

class LaserControllerNode {
 public:
  LaserControllerNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                      const LaserControllerOptions& options);
  // Disarms the lasers (best effort; the watchdog covers a failure) and closes the link.
  ~LaserControllerNode();
  LaserControllerNode(const LaserControllerNode&) = delete;
  LaserControllerNode& operator=(const LaserControllerNode&) = delete;

 private:
  void supervise(const LinkStatus& status, bool fresh);
  bool configure(std::string* error);  // watchdog, power, schedule
  void publishSettings();
  bool onEnable(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onDisable(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onSetPower(SetLaserPower::Request& req, SetLaserPower::Response& res);
  void lasersDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat);

  LaserControllerOptions options_;
  ros::NodeHandle nh_;
  ros::Publisher settings_pub_;
  ros::ServiceServer enable_srv_, disable_srv_, power_srv_;
  ros::WallTimer settings_timer_;

  std::atomic<bool> want_enabled_;
  std::atomic<bool> configured_{false};  // since the last connect
  // note: the strings and counters are shared by the link thread, the timers and the services.
  std::mutex mutex_;
  std::string fault_;           // the last fault the device reported
  uint64_t faults_ = 0;         // device error events (protocol errors, watchdog trips)
  uint64_t rearms_ = 0;         // re-armed after the device disarmed on a fault
  bool armed_ = false;          // last known from the device

  // Last, so that they stop first: their timers and the link's thread call the tasks and
  // handlers, which read the members above. The destructor stops the diagnostics' tasks, leaves
  // the device safe and closes the channel, in this order.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  std::unique_ptr<DeviceChannel> channel_;
};

}  // namespace scanner
