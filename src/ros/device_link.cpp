#include "scanner/ros/device_link.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "scanner/devices/device_commands.h"
#include "scanner/devices/serial_port.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

DeviceLinkOptions readDeviceLinkOptions(ParamReader* p) {
  DeviceLinkOptions o;
  o.device = p->optional<std::string>("device", o.device);
  if (o.device != "sim" && o.device != "serial") {
    throw std::invalid_argument("parameter 'device' is '" + o.device +
                                "'; use sim (scanner_sim in trigger_mode firmware) or serial "
                                "(the microcontroller on the port given by 'port')");
  }
  o.port = p->optional<std::string>("port", o.port);
  if (o.device == "serial" && o.port.empty()) {
    throw std::invalid_argument("parameter 'port' is required with device serial: the "
                                "microcontroller's serial port, e.g. /dev/ttyACM0 (ls "
                                "/dev/serial/by-id lists the connected devices)");
  }
  o.baud = p->integer("baud", o.baud, 300, 4000000);
  o.heartbeat_period_s = p->inRange("heartbeat_period_s", o.heartbeat_period_s, 0.005, 0.15);
  o.retry_period_s = p->inRange("retry_period_s", o.retry_period_s, 0.1, 60.0);
  return o;
}

std::string describeDevice(const DeviceLinkOptions& options) {
  return options.device == "serial" ? "serial " + options.port : "simulator";
}

std::unique_ptr<FirmwareLink> makeFirmwareLink(ros::NodeHandle nh, const DeviceLinkOptions& options,
                                               uint8_t channel, const std::string& node_name) {
  FirmwareLink::LinkFactory factory;
  if (options.device == "serial") {
    SerialPortOptions port;
    port.path = options.port;
    port.baud = options.baud;
    factory = [port]() { return std::make_unique<SerialPort>(port); };
  } else {
    factory = [nh, channel]() { return std::make_unique<SimByteLink>(nh, channel); };
  }
  FirmwareLinkOptions link;
  link.channel = channel;
  link.heartbeat_period_s = options.heartbeat_period_s;
  link.retry_period_s = options.retry_period_s;
  link.timers_on_host_clock = options.device != "serial";  // the simulator's: simulated time
  // The host's clock is ROS time, so in simulation the device's clock maps to simulated time.
  auto result = std::make_unique<FirmwareLink>(
      factory, []() { return ros::Time::now().toSec(); }, link);
  result->onLog([node_name](bool error, const std::string& message) {
    if (error) {
      ROS_ERROR_STREAM(node_name << ": " << message);
    } else {
      ROS_INFO_STREAM(node_name << ": " << message);
    }
  });
  return result;
}

void linkDiagnostics(const LinkStatus& s, diagnostic_updater::DiagnosticStatusWrapper* stat,
                     LinkStatus* previous) {
  const uint64_t new_errors = s.device_errors - std::min(s.device_errors, previous->device_errors);
  const uint64_t new_bad = s.parse_errors - std::min(s.parse_errors, previous->parse_errors);
  *previous = s;
  using diagnostic_msgs::DiagnosticStatus;
  if (!s.connected) {
    stat->summary(DiagnosticStatus::ERROR,
                  "not connected" + (s.error.empty() ? std::string() : ": " + s.error));
  } else if (!s.answering) {
    stat->summaryf(DiagnosticStatus::ERROR,
                   "the device stopped answering (nothing for %.1f s); its watchdog makes its "
                   "outputs safe (lasers off, trigger and joint stopped)", s.last_reply_age_s);
  } else if (new_errors > 0 || new_bad > 0) {
    stat->summaryf(DiagnosticStatus::WARN,
                   "connected; %lu device error(s), %lu bad frame(s) since the last report",
                   static_cast<unsigned long>(new_errors), static_cast<unsigned long>(new_bad));
  } else {
    stat->summary(DiagnosticStatus::OK, "connected");
  }
  stat->add("last reply age (s)", s.last_reply_age_s);
  stat->add("heartbeats sent", s.heartbeats_sent);
  stat->add("heartbeat replies", s.heartbeat_replies);
  stat->add("missed replies", s.missed_replies);
  stat->add("NACKs", s.nacks);
  stat->add("device errors", s.device_errors);
  stat->add("bad frames from the device", s.parse_errors);
  stat->add("reconnects", s.reconnects);
  stat->add("device restarts (clock resets)", s.clock_resets);
  stat->add("clock valid", s.clock.valid);
  stat->add("clock offset (s)", s.clock.offset_s);
  stat->add("clock drift (ppm)", s.clock.drift_ppm);
  stat->add("clock uncertainty (ms)", s.clock.uncertainty_s * 1e3);
  stat->add("round trip median (ms)", s.clock.round_trip_median_s * 1e3);
  if (!s.error.empty()) stat->add("last connection error", s.error);
}

DeviceChannel::DeviceChannel(ros::NodeHandle nh, const DeviceLinkOptions& options,
                             uint8_t channel, const std::string& node_name,
                             NodeDiagnostics* diagnostics, double period_s, Handlers handlers,
                             std::string error_consequence)
    : node_name_(node_name), simulated_(options.device == "sim"), handlers_(std::move(handlers)) {
  link_ = makeFirmwareLink(nh, options, channel, node_name);
  diagnostics->add("device link", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    linkDiagnostics(link_->status(), &stat, &reported_);
  });
  link_->onEvent([this, consequence = std::move(error_consequence)](const scanner_fw::Frame& f,
                                                                    double host_receive_s) {
    if (f.type != scanner_fw::kError) {
      if (handlers_.event) handlers_.event(f, host_receive_s);
      return;
    }
    const auto e = decodeError(f);
    if (!e) return;
    ROS_WARN_STREAM(node_name_ << ": the device reports " << errorCodeName(e->code) << " ("
                               << e->errors_total << " on this channel)"
                               << (consequence.empty() ? "" : "; " + consequence));
    if (handlers_.error) handlers_.error(errorCodeName(e->code), e->errors_total);
  });
  link_->onConnect([this]() { reconnected_ = true; });
  link_->start();
  timer_ = nh.createWallTimer(ros::WallDuration(period_s),
                              [this](const ros::WallTimerEvent&) { onTimer(); });
}

DeviceChannel::~DeviceChannel() { close(); }

void DeviceChannel::close() {
  timer_.stop();
  link_->stop();
}

void DeviceChannel::onTimer() {
  const LinkStatus status = link_->status();
  if (!status.answering) {
    if (was_answering_.exchange(false) && handlers_.lost) handlers_.lost();
    return;
  }
  was_answering_ = true;
  if (handlers_.supervise) handlers_.supervise(status, reconnected_.exchange(false));
}

void DeviceChannel::markCommand() { replies_at_command_ = link_->status().heartbeat_replies; }

bool DeviceChannel::flagsCurrent(const LinkStatus& status) const {
  return status.heartbeat_replies >= replies_at_command_ + 2;
}

bool DeviceChannel::leaveSafe(const std::function<bool(FirmwareLink&, std::string*)>& command,
                              const std::string& done, const std::string& watchdog_does) {
  // Stopping first: a command the supervision timer has under way then ends within the reply
  // timeout, and stopping the timer (which waits for it) cannot hang on a stopped clock.
  link_->stopping();
  timer_.stop();
  if (!link_->status().answering) {
    ROS_INFO_STREAM(node_name_ << ": the device does not answer; its watchdog " << watchdog_does);
    return false;
  }
  std::string error;
  if (!command(*link_, &error)) {
    if (simulated_) {
      // Interrupted, every node stops at once: the simulator, and its device, may go first.
      ROS_INFO_STREAM(node_name_ << ": the simulator stopped first (" << error
                                 << "); its device stopped with it");
    } else {
      ROS_WARN_STREAM(node_name_ << ": could not leave the device safe on shutdown (" << error
                                 << "); its watchdog " << watchdog_does);
    }
    return false;
  }
  ROS_INFO_STREAM(node_name_ << ": " << done);
  return true;
}

SimByteLink::SimByteLink(ros::NodeHandle nh, uint8_t channel) : channel_(channel) {
  pub_ = nh.advertise<std_msgs::UInt8MultiArray>(topics::simDeviceTopic(channel, true), 1000);
  sub_ = nh.subscribe(topics::simDeviceTopic(channel, false), 1000, &SimByteLink::onBytes, this,
                      ros::TransportHints().tcpNoDelay());
}

void SimByteLink::write(const uint8_t* data, size_t size) {
  std_msgs::UInt8MultiArray msg;
  msg.data.assign(data, data + size);
  pub_.publish(msg);
}

size_t SimByteLink::read(uint8_t* buffer, size_t capacity, double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  arrived_.wait_for(lock, std::chrono::duration<double>(std::max(0.0, timeout_s)),
                    [this] { return !bytes_.empty(); });
  size_t n = 0;
  while (n < capacity && !bytes_.empty()) {
    buffer[n++] = bytes_.front();
    bytes_.pop_front();
  }
  return n;
}

std::string SimByteLink::describe() const {
  return "simulator link " + topics::simDeviceTopic(channel_, true);
}

void SimByteLink::onBytes(const std_msgs::UInt8MultiArray::ConstPtr& msg) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    bytes_.insert(bytes_.end(), msg->data.begin(), msg->data.end());
  }
  arrived_.notify_one();
}

}  // namespace scanner
