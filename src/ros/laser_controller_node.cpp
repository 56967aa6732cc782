#include "scanner/ros/laser_controller_node.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "scanner/LaserSettings.h"
#include "scanner/core/calibration.h"
#include "scanner/devices/device_commands.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

LaserControllerOptions readLaserControllerOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  LaserControllerOptions o;
  o.link = readDeviceLinkOptions(&p);
  o.calibration_path = p.required<std::string>("calibration");
  const Calibration calibration = loadCalibration(o.calibration_path);
  o.wiring = parseLaserWiring(p.requiredIdsOrNames("outputs"), calibration.lasers,
                              o.calibration_path);
  o.schedule = parseLaserSchedule(p.optional<std::string>("schedule", "alternate"), o.wiring);
  o.power_percent = p.optional<std::vector<double>>(
      "power_percent", std::vector<double>(o.wiring.size(), 100.0));
  if (o.power_percent.size() != o.wiring.size()) {
    throw std::invalid_argument("parameter 'power_percent' has " +
                                std::to_string(o.power_percent.size()) + " entries; give one per "
                                "output (" + std::to_string(o.wiring.size()) + ": " +
                                wiringToString(o.wiring) + ")");
  }
  for (double v : o.power_percent) {
    if (!(v >= 0.0 && v <= 100.0)) {
      throw std::invalid_argument("parameter 'power_percent' must lie in 0..100, got " +
                                  std::to_string(v));
    }
  }
  o.enable = p.optional<bool>("enable", o.enable);
  o.watchdog_s = p.inRange("watchdog_s", o.watchdog_s, 0.05, 5.0);
  if (o.link.heartbeat_period_s > 0.5 * o.watchdog_s) {
    throw std::invalid_argument("parameter 'heartbeat_period_s' must be at most half of "
                                "'watchdog_s' or the lasers' watchdog trips between heartbeats");
  }
  p.rejectUnknown();
  return o;
}

LaserControllerNode::LaserControllerNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                         const LaserControllerOptions& options)
    : options_(options),
      nh_(nh),
      want_enabled_(options.enable) {
  settings_pub_ = nh_.advertise<LaserSettings>(topics::kLaserSettings, 1, true);
  enable_srv_ = private_nh.advertiseService("enable", &LaserControllerNode::onEnable, this);
  disable_srv_ = private_nh.advertiseService("disable", &LaserControllerNode::onDisable, this);
  power_srv_ = private_nh.advertiseService("set_power", &LaserControllerNode::onSetPower, this);
  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, describeDevice(options_.link));
  DeviceChannel::Handlers handlers;
  handlers.supervise = [this](const LinkStatus& status, bool fresh) { supervise(status, fresh); };
  handlers.lost = [this]() { configured_ = false; };
  handlers.error = [this](const std::string& code, uint64_t) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++faults_;
    fault_ = code;
  };
  channel_ = std::make_unique<DeviceChannel>(nh_, options_.link, scanner_fw::kLaserChannel,
                                             "laser_controller", diagnostics_.get(), 0.05,
                                             handlers, "it switched the lasers off");
  diagnostics_->add("lasers", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    lasersDiagnostics(stat);
  });
  settings_timer_ = nh_.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) {
    publishSettings();
  });
  publishSettings();
  ROS_INFO_STREAM("laser_controller: " << describeDevice(options_.link) << ", outputs "
                                       << wiringToString(options_.wiring) << ", schedule "
                                       << scheduleToString(options_.schedule) << ", watchdog "
                                       << options_.watchdog_s * 1e3 << " ms"
                                       << (options_.enable ? "" : "; disarmed until ~enable"));
}

LaserControllerNode::~LaserControllerNode() {
  diagnostics_->stop();  // its tasks read the channel
  settings_timer_.stop();
  want_enabled_ = false;
  std::ostringstream watchdog;
  watchdog << "switches the lasers off within " << options_.watchdog_s * 1e3 << " ms";
  channel_->leaveSafe(&laserDisable, "lasers disarmed", watchdog.str());
  channel_->close();  // no event comes after it
}

bool LaserControllerNode::configure(std::string* error) {
  FirmwareLink& link = channel_->link();
  if (!setWatchdog(link, options_.watchdog_s, error)) return false;
  for (size_t i = 0; i < options_.wiring.size(); ++i) {
    if (!laserPower(link, static_cast<uint8_t>(i), options_.power_percent[i], error)) return false;
  }
  return laserSchedule(link, scheduleMasks(options_.schedule, options_.wiring), error);
}

void LaserControllerNode::supervise(const LinkStatus& status, bool fresh) {
  if (fresh) configured_ = false;
  std::string error;
  if (!configured_) {
    if (!configure(&error)) {
      ROS_WARN_STREAM_THROTTLE(5.0, "laser_controller: cannot configure the lasers: " << error);
      return;
    }
    configured_ = true;
  }
  const bool armed = status.state_flags & scanner_fw::kFlagLasersArmed;
  bool was_armed;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    was_armed = armed_;
    armed_ = armed;
  }
  if (was_armed != armed) publishSettings();
  if (!channel_->flagsCurrent(status)) return;
  if (want_enabled_ && !armed) {
    const bool fault = status.state_flags & scanner_fw::kFlagLaserFault;
    channel_->markCommand();
    if (laserEnable(channel_->link(), &error)) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (fault) {
        ++rearms_;
        ROS_WARN_STREAM("laser_controller: the device disarmed the lasers ("
                        << (fault_.empty() ? "a fault it could not report" : fault_)
                        << "); armed again");
      } else {
        ROS_INFO_STREAM("laser_controller: lasers armed");
      }
      armed_ = true;
    } else {
      ROS_WARN_STREAM_THROTTLE(5.0, "laser_controller: cannot arm the lasers: " << error);
    }
  } else if (!want_enabled_ && armed) {
    channel_->markCommand();
    if (!laserDisable(channel_->link(), &error)) {
      ROS_WARN_STREAM_THROTTLE(5.0, "laser_controller: cannot disarm the lasers: " << error);
    }
  }
}

void LaserControllerNode::publishSettings() {
  LaserSettings msg;
  msg.header.stamp = ros::Time::now();
  msg.enabled = want_enabled_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    msg.armed = armed_;
    msg.fault = fault_;
  }
  // Per laser, at its output's power.
  for (int id : laserIdsOfMask(0xFFFF, options_.wiring)) {
    msg.laser_ids.push_back(id);
    msg.power_percent.push_back(
        static_cast<float>(options_.power_percent[outputOfLaser(options_.wiring, id)]));
  }
  msg.schedule_steps = static_cast<uint32_t>(options_.schedule.steps.size());
  for (size_t k = 0; k < options_.schedule.steps.size(); ++k) {
    for (int id : options_.schedule.steps[k]) {
      msg.schedule_step.push_back(static_cast<uint32_t>(k));
      msg.schedule_laser_ids.push_back(id);
    }
  }
  settings_pub_.publish(msg);
}

void LaserControllerNode::lasersDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  using diagnostic_msgs::DiagnosticStatus;
  const LinkStatus link = channel_->status();
  std::lock_guard<std::mutex> lock(mutex_);
  const bool armed = link.state_flags & scanner_fw::kFlagLasersArmed;
  if (want_enabled_ && !armed) {
    stat.summary(DiagnosticStatus::WARN,
                 "lasers wanted but not armed" + (fault_.empty() ? "" : " (last fault: " + fault_ + ")"));
  } else {
    stat.summary(DiagnosticStatus::OK, armed ? "armed" : "disarmed");
  }
  stat.add("enabled", static_cast<bool>(want_enabled_));
  stat.add("armed", armed);
  stat.add("schedule", scheduleToString(options_.schedule));
  stat.add("watchdog (ms)", options_.watchdog_s * 1e3);
  stat.add("faults reported", faults_);
  stat.add("re-armed after a fault", rearms_);
  stat.add("last fault", fault_);
}

bool LaserControllerNode::onEnable(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  want_enabled_ = true;
  channel_->markCommand();
  std::string error;
  res.success = configured_ && laserEnable(channel_->link(), &error);
  res.message = res.success ? "armed"
                            : configured_ ? "cannot arm the lasers: " + error
                                          : "the device is not configured yet; the lasers are "
                                            "armed as soon as it answers";
  publishSettings();
  return true;
}

bool LaserControllerNode::onDisable(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  want_enabled_ = false;
  channel_->markCommand();
  std::string error;
  res.success = laserDisable(channel_->link(), &error);
  res.message = res.success ? "disarmed" : "cannot disarm the lasers: " + error;
  publishSettings();
  return true;
}

bool LaserControllerNode::onSetPower(SetLaserPower::Request& req, SetLaserPower::Response& res) {
  const int output = outputOfLaser(options_.wiring, req.laser_id);
  if (output < 0) {
    res.success = false;
    res.message = "laser " + std::to_string(req.laser_id) + " is wired to no output (outputs: " +
                  wiringToString(options_.wiring) + ")";
    return true;
  }
  if (!(req.percent >= 0.0f && req.percent <= 100.0f)) {
    res.success = false;
    res.message = "percent must lie in 0..100";
    return true;
  }
  // The power is the output's: every laser on it changes.
  const std::vector<int>& shared = options_.wiring[output];
  std::string lasers;
  for (int id : shared) lasers += (lasers.empty() ? "" : ", ") + std::to_string(id);
  const std::string which = "output " + std::to_string(output) +
                            (shared.size() == 1 ? " (laser " + lasers + " alone)"
                                                : " (lasers " + lasers + " share it)");
  std::string error;
  res.success = laserPower(channel_->link(), static_cast<uint8_t>(output), req.percent, &error);
  if (res.success) options_.power_percent[output] = req.percent;
  std::ostringstream percent;
  percent << req.percent;
  res.message = res.success ? "set " + which + " to " + percent.str() + " %"
                            : "cannot set the power of " + which + ": " + error;
  publishSettings();
  return true;
}

}  // namespace scanner
