// The nodes' links to the scanner's microcontroller: a serial port (device: serial) or the
// simulator's stand-in, the same firmware inside scanner_sim reached over a pair of topics
// (device: sim). Everything above the byte link is the same code either way.
#pragma once

#include <condition_variable>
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
