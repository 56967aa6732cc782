// The nodes' links to the scanner's microcontroller: a serial port (device: serial) or the
// simulator's stand-in, the same firmware inside scanner_sim reached over a pair of topics
// (device: sim). Everything above the byte link is the same code either way.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <std_msgs/UInt8MultiArray.h>

#include "scanner/devices/byte_link.h"
#include "scanner/devices/firmware_link.h"
#include "scanner/ros/node_diagnostics.h"

namespace scanner {

class ParamReader;

struct DeviceLinkOptions {
  std::string device = "sim";       // sim | serial
  std::string port;                 // serial: required, e.g. /dev/ttyACM0
  int baud = 115200;
  double heartbeat_period_s = 0.05; // below the firmware's watchdog (200 ms for the lasers)
  double retry_period_s = 2.0;      // between attempts to open a missing or failed port
};

// Reads device, port, baud, heartbeat_period_s and retry_period_s; throws std::invalid_argument
// naming the parameter (an unknown device, a serial device without a port).
DeviceLinkOptions readDeviceLinkOptions(ParamReader* params);

// "serial /dev/ttyACM0" or "simulator": the diagnostics' hardware id.
std::string describeDevice(const DeviceLinkOptions& options);

// A link to one channel (scanner_fw::Channel), not started yet; its log lines go to rosconsole
// with the node's name in front.
std::unique_ptr<FirmwareLink> makeFirmwareLink(ros::NodeHandle nh, const DeviceLinkOptions& options,
                                               uint8_t channel, const std::string& node_name);

// Fills a diagnostic status from a link: OK when connected and answering, ERROR when the port
// cannot be opened or the device stopped answering (with the reason), WARN on device errors since
// the status in *previous (which it then replaces: the last report's).
void linkDiagnostics(const LinkStatus& status, diagnostic_updater::DiagnosticStatusWrapper* stat,
                     LinkStatus* previous);

// One device node's channel to the microcontroller, supervised as every device node supervises
// it: the link (started here), its "device link" diagnostics, a wall-clock timer that hands the
// node the link's status to keep the device in the state the node wants, the device's error
// reports logged, and the device left safe when the node stops.
//
// Threading: supervise runs on the timer's thread, events on the link's thread (FirmwareLink).
class DeviceChannel {
 public:
  struct Handlers {
    // Every period_s while the node runs. `fresh`: the link (re)opened since the last call, so
    // the device must be set up again. Not called while the device does not answer (then
    // `lost` is, once each time it stops answering).
    std::function<void(const LinkStatus& status, bool fresh)> supervise;
    std::function<void()> lost;
    // A device event other than an error report (kTriggerEvent, kEncoderSample).
    FirmwareLink::EventHandler event;
    // An error report (kError), after it is logged; `consequence` text is added to the log line.
    std::function<void(const std::string& code_name, uint64_t errors_total)> error;
  };

  // `node_name` starts the log lines; `error_consequence` ends the error reports' ("it switched
  // the lasers off"; may be empty).
  DeviceChannel(ros::NodeHandle nh, const DeviceLinkOptions& options, uint8_t channel,
                const std::string& node_name, NodeDiagnostics* diagnostics, double period_s,
                Handlers handlers, std::string error_consequence = "");
  // Closes the link (the device's watchdogs then make its outputs safe).
  ~DeviceChannel();
  // The same, keeping the object: no handler runs once it returns.
  void close();
  DeviceChannel(const DeviceChannel&) = delete;
  DeviceChannel& operator=(const DeviceChannel&) = delete;

  FirmwareLink& link() { return *link_; }
  LinkStatus status() const { return link_->status(); }

  // The device's state flags come with the heartbeat replies: after a command, the flags are
  // current only once a reply sent after it has come. markCommand() when sending one.
  void markCommand();
  bool flagsCurrent(const LinkStatus& status) const;

  // Stops supervising and sends `command` to leave the device safe, its reply awaited on the wall
  // clock (FirmwareLink::stopping), if the device answers. Logs `done` ("lasers disarmed") when
  // it is done, and otherwise that the device's watchdog does it (`watchdog_does`: "switches the
  // lasers off"). False when it could not be sent.
  bool leaveSafe(const std::function<bool(FirmwareLink&, std::string*)>& command,
                 const std::string& done, const std::string& watchdog_does);

 private:
  void onTimer();

  const std::string node_name_;
  const bool simulated_;  // the simulator's device, which stops with it
  Handlers handlers_;
  std::unique_ptr<FirmwareLink> link_;
  ros::WallTimer timer_;
  LinkStatus reported_;  // at the last diagnostics update (the updater's thread only)
  std::atomic<bool> reconnected_{false};
  std::atomic<bool> was_answering_{false};
  std::atomic<uint64_t> replies_at_command_{0};
};

// The simulator's stand-in for a serial port: bytes to scanner_sim on
// topics::simDeviceTopic(channel, true) and from it on (channel, false). read() waits for the
// subscription's callbacks, so the node must spin (ros::spin or an AsyncSpinner).
class SimByteLink : public ByteLink {
 public:
  SimByteLink(ros::NodeHandle nh, uint8_t channel);
  void write(const uint8_t* data, size_t size) override;
  size_t read(uint8_t* buffer, size_t capacity, double timeout_s) override;
  std::string describe() const override;

 private:
  void onBytes(const std_msgs::UInt8MultiArray::ConstPtr& msg);

  uint8_t channel_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<uint8_t> bytes_;
};

}  // namespace scanner
