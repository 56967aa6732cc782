// trigger_sync: starts and stops the microcontroller's camera trigger pulses and publishes one
// scanner/TriggerEvent per pulse, stamped with the exposure start in ROS time (the device's clock
// mapped by the link's offset-and-drift estimate) and the lasers the schedule fired. It pairs the
// camera's frames (their camera_info) with the pulses, as line_extractor does, to count frames
// without a trigger and triggers without a frame. Diagnostics: the pulse rate, stamps, the link,
// the pairing.
#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <std_srvs/Trigger.h>

#include "scanner/core/frame_pairing.h"
#include "scanner/core/laser_schedule.h"
#include "scanner/ros/device_link.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/stage_ready.h"

namespace scanner {

struct TriggerSyncOptions {
  DeviceLinkOptions link;
  double rate_hz = 20.0;          // trigger pulses per second (the camera's frame rate)
  double exposure_us = 400.0;     // the trigger pulse's width: the exposure (trigger-width mode)
  bool start = true;              // start the pulses as soon as the device answers
  // ... and the stages of the image chain named here hear their inputs (stage_ready.h): the
  // camera fires only once the chain can take every frame. None: at once.
  std::vector<std::string> wait_for_stages;
  // Required (parameter `outputs`): the lasers each laser output (bit i) drives, one entry per
  // output, a laser id or a colour (core/laser_schedule.h parseLaserWiring).
  LaserWiring wiring;
  std::string calibration_path;   // "": none; required when an output names a colour
  FramePairingOptions pairing;    // frames (camera_info stamps) against pulses
};

// Reads and validates the private parameters (and the calibration's lasers when it is given);
// throws std::invalid_argument naming the parameter.
TriggerSyncOptions readTriggerSyncOptions(const ros::NodeHandle& private_nh);

class TriggerSyncNode {
 public:
  TriggerSyncNode(ros::NodeHandle nh, ros::NodeHandle private_nh, const TriggerSyncOptions& options);
  // Stops the pulses (best effort) and closes the link.
  ~TriggerSyncNode();
  TriggerSyncNode(const TriggerSyncNode&) = delete;
  TriggerSyncNode& operator=(const TriggerSyncNode&) = delete;

 private:
  void onDeviceEvent(const scanner_fw::Frame& frame);
  void onCameraInfo(const sensor_msgs::CameraInfo::ConstPtr& info);
  // Keeps the device in the wanted state (after a connect, reset or watchdog).
  void supervise(const LinkStatus& status, bool fresh);
  // Every stage waited for has announced; logs what it waits for.
  bool stagesReady();
  bool onStart(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  void pairingDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat);

  TriggerSyncOptions options_;
  ros::NodeHandle nh_;
  ros::Publisher event_pub_;
  ros::Subscriber info_sub_;
  ros::ServiceServer start_srv_, stop_srv_;

  std::atomic<bool> want_running_;
  std::atomic<bool> running_{false};  // the device confirmed the start since the last connect
  std::unique_ptr<StageReadyWait> stages_;
  bool stages_noted_ = false;     // note: the link's thread only (supervise)
  ros::WallTime stages_since_;

  // note: pairing_ and the counters are shared by the link thread and the spinner's callbacks.
  std::mutex mutex_;
  FramePairing pairing_;
  uint64_t pulses_ = 0;
  uint64_t pulses_lost_ = 0;     // gaps in the device's pulse sequence (bytes lost on the link)
  uint64_t unmapped_ = 0;        // pulses before the clock mapping was known: not published
  bool have_sequence_ = false;
  bool camera_seen_ = false;     // a camera_info has arrived: pulses are paired from then on
  std::deque<TriggerRecord> before_camera_;  // the last pulses before that
  uint32_t last_sequence_ = 0;
  double last_stamp_s_ = 0.0;

  // Last, so that they stop first: their timers and the link's thread call the tasks and
  // handlers, which read the members above. The destructor stops the diagnostics' tasks, leaves
  // the device safe and closes the channel, in this order.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* event_diag_ = nullptr;
  std::unique_ptr<DeviceChannel> channel_;
};

}  // namespace scanner
