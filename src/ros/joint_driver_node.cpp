#include "scanner/ros/joint_driver_node.h"

#include <cmath>
#include <sstream>

#include <sensor_msgs/JointState.h>

#include "scanner/core/geometry.h"
#include "scanner/devices/device_commands.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

JointDriverOptions readJointDriverOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  JointDriverOptions o;
  o.link = readDeviceLinkOptions(&p);
  o.joint_name = p.optional<std::string>("joint_name", o.joint_name);
  o.encoder_bits = p.integer("encoder_bits", o.encoder_bits, 4, 16);
  o.max_speed_deg_s = p.inRange("max_speed_deg_s", o.max_speed_deg_s, 0.1, 360.0);
  o.max_accel_deg_s2 = p.inRange("max_accel_deg_s2", o.max_accel_deg_s2, 0.1, 3600.0);
  const auto limits = p.optional<std::vector<double>>("position_limits_deg", {});
  if (!limits.empty()) {
    if (limits.size() != 2 || !(limits[0] < limits[1])) {
      throw std::invalid_argument("parameter 'position_limits_deg' must be [min, max] with min < "
                                  "max, or absent for a joint that turns freely");
    }
    o.position_limited = true;
    o.min_position_deg = limits[0];
    o.max_position_deg = limits[1];
  }
  o.home_on_start = p.optional<bool>("home_on_start", o.home_on_start);
  o.sweep_speed_deg_s = p.inRange("sweep_speed_deg_s", o.sweep_speed_deg_s, -360.0, 360.0);
  if (std::abs(o.sweep_speed_deg_s) > o.max_speed_deg_s) {
    throw std::invalid_argument("parameter 'sweep_speed_deg_s' exceeds 'max_speed_deg_s' (" +
                                std::to_string(o.max_speed_deg_s) + ")");
  }
  o.sweep_revolutions = p.inRange("sweep_revolutions", o.sweep_revolutions, 0.0, 1000.0);
  o.sweep_extra_deg = p.inRange("sweep_extra_deg", o.sweep_extra_deg, 0.0, 360.0);
  o.sweep_start_delay_s = p.inRange("sweep_start_delay_s", o.sweep_start_delay_s, 0.0, 3600.0);
  if (o.position_limited && o.sweep_speed_deg_s != 0.0) {
    throw std::invalid_argument("a sweep turns the joint freely; it cannot be combined with "
                                "'position_limits_deg'");
  }
  const double hold = p.inRange("hold_deg", std::nan(""), -3600.0, 3600.0);
  if (!std::isnan(hold)) o.hold_deg = hold;
  o.swing_deg = p.inRange("swing_deg", o.swing_deg, 0.0, 360.0);
  o.swing_speed_deg_s = p.inRange("swing_speed_deg_s", o.swing_speed_deg_s, 0.01, 360.0);
  if (o.swing_deg > 0.0 && o.swing_speed_deg_s > o.max_speed_deg_s) {
    throw std::invalid_argument("parameter 'swing_speed_deg_s' exceeds 'max_speed_deg_s' (" +
                                std::to_string(o.max_speed_deg_s) + ")");
  }
  if (o.hold_deg && o.sweep_speed_deg_s != 0.0) {
    throw std::invalid_argument("'hold_deg' holds the joint (or swings it, with 'swing_deg') and "
                                "'sweep_speed_deg_s' turns it round: give one of them");
  }
  if (o.swing_deg > 0.0 && !o.hold_deg) {
    throw std::invalid_argument("'swing_deg' swings the joint from 'hold_deg': give 'hold_deg' "
                                "too");
  }
  if (o.hold_deg && o.position_limited &&
      (*o.hold_deg < o.min_position_deg || *o.hold_deg + o.swing_deg > o.max_position_deg)) {
    throw std::invalid_argument("'hold_deg' (and 'hold_deg' + 'swing_deg') must lie within "
                                "'position_limits_deg'");
  }
  o.min_rate_hz = p.inRange("min_rate_hz", o.min_rate_hz, 1.0, 10000.0);
  p.rejectUnknown();
  return o;
}

double encoderAngleRad(int32_t turns, uint16_t count, int encoder_bits) {
  return (static_cast<double>(turns) + std::ldexp(static_cast<double>(count), -encoder_bits)) *
         2.0 * kPi;
}

JointDriverNode::JointDriverNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                 const JointDriverOptions& options)
    : options_(options),
      nh_(nh) {
  joint_pub_ = nh_.advertise<sensor_msgs::JointState>(topics::kJointStates, 400);
  command_sub_ = nh_.subscribe(topics::kJointCommand, 10, &JointDriverNode::onCommand, this);
  home_srv_ = private_nh.advertiseService("home", &JointDriverNode::onHome, this);
  stop_srv_ = private_nh.advertiseService("stop", &JointDriverNode::onStop, this);
  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, describeDevice(options_.link));
  joint_diag_ = &diagnostics_->addStream(topics::kJointStates, options_.min_rate_hz, 1e9, 0.5);
  DeviceChannel::Handlers handlers;
  handlers.supervise = [this](const LinkStatus&, bool fresh) { supervise(fresh); };
  handlers.lost = [this]() { limits_sent_ = false; };
  handlers.event = [this](const scanner_fw::Frame& f, double) { onDeviceEvent(f); };
  channel_ = std::make_unique<DeviceChannel>(nh_, options_.link, scanner_fw::kJointChannel,
                                             "joint_driver", diagnostics_.get(), 0.05, handlers);
  diagnostics_->add("joint", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    jointDiagnostics(stat);
  });
  ROS_INFO_STREAM("joint_driver: " << describeDevice(options_.link) << ", limits "
                                   << options_.max_speed_deg_s << " deg/s, "
                                   << options_.max_accel_deg_s2 << " deg/s^2");
}

JointDriverNode::~JointDriverNode() {
  diagnostics_->stop();  // its tasks read the channel
  channel_->leaveSafe(&jointStop, "joint stopped", "stops the joint");
  channel_->close();  // no event comes after it
}

void JointDriverNode::onDeviceEvent(const scanner_fw::Frame& frame) {
  const auto sample = decodeEncoderSample(frame);
  if (!sample) return;
  const auto stamp = channel_->link().toHost(sample->time_us);
  std::lock_guard<std::mutex> lock(mutex_);
  position_rad_ = encoderAngleRad(sample->turns, sample->count, options_.encoder_bits);
  speed_rad_s_ = sample->speed_urad_s * 1e-6;
  flags_ = sample->flags;
  if (!stamp || *stamp <= 0.0) {
    ++unmapped_;
    return;
  }
  if (!first_sample_s_) first_sample_s_ = *stamp;
  sensor_msgs::JointState js;
  js.header.stamp = ros::Time(*stamp);
  js.name = {options_.joint_name};
  js.position = {position_rad_};
  js.velocity = {speed_rad_s_};
  joint_pub_.publish(js);
  joint_diag_->tick(js.header.stamp);
  ++samples_;
}

void JointDriverNode::supervise(bool fresh) {
  if (fresh) {
    limits_sent_ = false;
    if (options_.hold_deg) {
      // A device that came back may have restarted: home (if asked) and hold again.
      swing_end_.reset();
      hold_homed_ = false;
      start_done_ = false;
    }
  }
  std::string error;
  if (!limits_sent_) {
    if (!jointLimits(channel_->link(), degToRad(options_.max_speed_deg_s), degToRad(options_.max_accel_deg_s2),
                     &error)) {
      ROS_WARN_STREAM_THROTTLE(5.0, "joint_driver: cannot set the joint's limits: " << error);
      return;
    }
    limits_sent_ = true;
  }
  if (start_done_ && !options_.hold_deg) return;
  std::optional<double> first;
  double position;
  uint8_t flags;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    first = first_sample_s_;
    position = position_rad_;
    flags = flags_;
  }
  if (!first) return;
  if (options_.hold_deg) {
    hold(position, flags);
    return;
  }
  if (options_.home_on_start) {
    if (!home(&error)) ROS_WARN_STREAM("joint_driver: cannot home: " << error);
    start_done_ = true;
  } else if (options_.sweep_speed_deg_s != 0.0) {
    if (ros::Time::now().toSec() < *first + options_.sweep_start_delay_s) return;
    JointCommand sweep;
    if (options_.sweep_revolutions > 0.0) {
      sweep.mode = JointCommand::POSITION;
      const double turn = degToRad(options_.sweep_revolutions * 360.0 + options_.sweep_extra_deg);
      sweep.position_rad = position + std::copysign(turn, options_.sweep_speed_deg_s);
      sweep.max_speed_rad_s = degToRad(std::abs(options_.sweep_speed_deg_s));
    } else {  // turn until stopped
      sweep.mode = JointCommand::VELOCITY;
      sweep.velocity_rad_s = degToRad(options_.sweep_speed_deg_s);
    }
    if (execute(sweep, &error)) {
      ROS_INFO_STREAM("joint_driver: sweeping " << options_.sweep_revolutions << " revolution(s) at "
                                                << options_.sweep_speed_deg_s << " deg/s");
    } else {
      ROS_ERROR_STREAM("joint_driver: cannot start the sweep: " << error);
    }
    start_done_ = true;
  } else {
    start_done_ = true;
  }
}

void JointDriverNode::hold(double position, uint8_t flags) {
  if (operator_took_over_) return;
  std::string error;
  if (options_.home_on_start && !hold_homed_) {
    if (!start_done_) {
      if (!home(&error)) {
        ROS_WARN_STREAM_THROTTLE(5.0, "joint_driver: cannot home (trying again): " << error);
        return;
      }
      start_done_ = true;
      return;
    }
    // Homed and at rest at the encoder's zero: then to the held angle.
    if (!(flags & scanner_fw::kJointHomed) || !(flags & scanner_fw::kJointAtTarget) ||
        (flags & scanner_fw::kJointMoving)) {
      return;
    }
    hold_homed_ = true;
  }
  const double ends[2] = {degToRad(*options_.hold_deg),
                          degToRad(*options_.hold_deg + options_.swing_deg)};
  int next = 0;
  if (swing_end_) {
    // Arrived: the firmware says so, and the encoder agrees (a flag of the last move, sent
    // before this one was taken, is not this one's).
    const bool at_rest = !(flags & scanner_fw::kJointMoving);
    const bool near = std::abs(position - ends[*swing_end_]) < degToRad(0.5);
    const bool arrived = at_rest && near && (flags & scanner_fw::kJointAtTarget);
    if (!arrived) {
      // At rest elsewhere (the link's watchdog stopped it, or the device restarted): the move
      // again, once it has stayed so for a second.
      const double now = ros::WallTime::now().toSec();
      if (!at_rest || near) {
        resting_since_s_.reset();
        return;
      }
      if (!resting_since_s_) resting_since_s_ = now;
      if (now - *resting_since_s_ < 1.0) return;
      ROS_WARN_STREAM("joint_driver: the joint rests at " << radToDeg(position) << " deg, not at "
                      << radToDeg(ends[*swing_end_]) << " deg where it was sent; sending it again");
      resting_since_s_.reset();
      next = *swing_end_;
    } else {
      if (options_.swing_deg <= 0.0) return;
      next = 1 - *swing_end_;
    }
  }
  JointCommand move;
  move.mode = JointCommand::POSITION;
  move.position_rad = ends[next];
  // To the held angle at the joint's own limit; the swing at its speed.
  move.max_speed_rad_s = swing_end_ ? degToRad(options_.swing_speed_deg_s) : 0.0;
  if (!execute(move, &error)) {
    ROS_ERROR_STREAM_THROTTLE(5.0, "joint_driver: cannot move the joint to "
                                       << radToDeg(ends[next]) << " deg: " << error);
    return;
  }
  if (!swing_end_) {
    std::ostringstream swing;
    if (options_.swing_deg > 0.0) {
      swing << ", then swinging it " << options_.swing_deg << " deg and back at "
            << options_.swing_speed_deg_s << " deg/s";
    }
    ROS_INFO_STREAM("joint_driver: holding the joint at " << *options_.hold_deg << " deg"
                                                          << swing.str());
  }
  swing_end_ = next;
  start_done_ = true;
}

bool JointDriverNode::home(std::string* error) {
  JointCommand c;
  c.mode = JointCommand::HOME;
  return execute(c, error);
}

bool JointDriverNode::execute(const JointCommand& c, std::string* error) {
  const double max_speed = degToRad(options_.max_speed_deg_s);
  switch (c.mode) {
    case JointCommand::VELOCITY:
      if (!(std::abs(c.velocity_rad_s) <= max_speed)) {
        *error = "velocity " + std::to_string(c.velocity_rad_s) + " rad/s exceeds the limit of " +
                 std::to_string(max_speed) + " rad/s (max_speed_deg_s)";
        return false;
      }
      if (options_.position_limited && c.velocity_rad_s != 0.0) {
        *error = "the joint has position limits; send position commands instead of velocities";
        return false;
      }
      return jointVelocity(channel_->link(), c.velocity_rad_s, error);
    case JointCommand::POSITION: {
      const double deg = radToDeg(c.position_rad);
      if (!std::isfinite(c.position_rad) ||
          (options_.position_limited &&
           (deg < options_.min_position_deg || deg > options_.max_position_deg))) {
        *error = "position " + std::to_string(deg) + " deg lies outside the limits [" +
                 std::to_string(options_.min_position_deg) + ", " +
                 std::to_string(options_.max_position_deg) + "] deg (position_limits_deg)";
        return false;
      }
      if (!(c.max_speed_rad_s >= 0.0 && c.max_speed_rad_s <= max_speed)) {
        *error = "max_speed_rad_s must lie in 0.." + std::to_string(max_speed);
        return false;
      }
      return jointPosition(channel_->link(), c.position_rad, c.max_speed_rad_s, error);
    }
    case JointCommand::STOP:
      return jointStop(channel_->link(), error);
    case JointCommand::HOME:
      if (!(c.max_speed_rad_s >= 0.0 && c.max_speed_rad_s <= max_speed)) {
        *error = "max_speed_rad_s must lie in 0.." + std::to_string(max_speed);
        return false;
      }
      return jointHome(channel_->link(), c.max_speed_rad_s, error);
    default:
      *error = "unknown mode " + std::to_string(c.mode) + "; use VELOCITY, POSITION, STOP or HOME";
      return false;
  }
}

void JointDriverNode::onCommand(const JointCommand::ConstPtr& command) {
  std::string error;
  takeOver("a command on " + command_sub_.getTopic());
  if (!execute(*command, &error)) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++refused_;
    last_refusal_ = error;
    ROS_WARN_STREAM_THROTTLE(2.0, "joint_driver: command on " << command_sub_.getTopic()
                                                              << " refused: " << error);
  }
}

void JointDriverNode::takeOver(const std::string& by) {
  if (!options_.hold_deg || operator_took_over_.exchange(true)) return;
  ROS_WARN_STREAM("joint_driver: " << by << " takes the joint over: it is no longer held at "
                                   << *options_.hold_deg << " deg (restart the node to hold it)");
}

bool JointDriverNode::onHome(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  takeOver("the home service");
  std::string error;
  res.success = home(&error);
  res.message = res.success ? "homing" : error;
  return true;
}

bool JointDriverNode::onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  takeOver("the stop service");
  std::string error;
  res.success = jointStop(channel_->link(), &error);
  res.message = res.success ? "stopping" : error;
  return true;
}

void JointDriverNode::jointDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  using diagnostic_msgs::DiagnosticStatus;
  std::lock_guard<std::mutex> lock(mutex_);
  if (refused_ > 0) {
    stat.summary(DiagnosticStatus::WARN, "last command refused: " + last_refusal_);
  } else {
    stat.summary(DiagnosticStatus::OK, (flags_ & scanner_fw::kJointMoving) ? "moving" : "at rest");
  }
  stat.add("position (deg)", radToDeg(position_rad_));
  stat.add("speed (deg/s)", radToDeg(speed_rad_s_));
  stat.add("homed", static_cast<bool>(flags_ & scanner_fw::kJointHomed));
  stat.add("encoder samples published", samples_);
  stat.add("samples before the clock was known", unmapped_);
  stat.add("commands refused", refused_);
}

}  // namespace scanner
