#include "scanner/ros/trigger_sync_node.h"

#include "scanner/TriggerEvent.h"
#include "scanner/core/calibration.h"
#include "scanner/devices/device_commands.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

TriggerSyncOptions readTriggerSyncOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  TriggerSyncOptions o;
  o.link = readDeviceLinkOptions(&p);
  o.rate_hz = p.inRange("rate_hz", o.rate_hz, 0.1, 100.0);
  o.exposure_us = p.inRange("exposure_us", o.exposure_us, 10.0, 1e6);
  if (o.exposure_us * 1e-6 >= 1.0 / o.rate_hz) {
    throw std::invalid_argument("parameter 'exposure_us' (" + std::to_string(o.exposure_us) +
                                ") must be shorter than the trigger period (1 / rate_hz = " +
                                std::to_string(1e6 / o.rate_hz) + " us)");
  }
  o.start = p.optional<bool>("start", o.start);
  o.wait_for_stages = p.optional<std::vector<std::string>>("wait_for_stages", o.wait_for_stages);
  const std::vector<std::string> outputs = p.requiredIdsOrNames("outputs");
  o.calibration_path = p.optional<std::string>("calibration", o.calibration_path);
  if (o.calibration_path.empty()) {
    for (const std::string& entry : outputs) {
      if (entry.find_first_not_of("0123456789+- \t") != std::string::npos) {
        throw std::invalid_argument("parameter 'outputs' entry '" + entry + "' is no laser id; "
                                    "to wire a colour, set the parameter 'calibration' to the "
                                    "calibration file, whose lasers say which have that colour "
                                    "(scanner_devices.launch passes its own)");
      }
    }
    o.wiring = parseLaserWiring(outputs);
  } else {
    o.wiring = parseLaserWiring(outputs, loadCalibration(o.calibration_path).lasers,
                                o.calibration_path);
  }
  o.pairing.max_latency_s = p.inRange("max_latency_s", o.pairing.max_latency_s, 1e-4, 1.0);
  o.pairing.max_wait_s = p.inRange("max_wait_s", o.pairing.max_wait_s, 0.0, 10.0);
  p.rejectUnknown();
  return o;
}

TriggerSyncNode::TriggerSyncNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                 const TriggerSyncOptions& options)
    : options_(options),
      nh_(nh),
      want_running_(options.start),
      pairing_(options.pairing) {
  event_pub_ = nh_.advertise<TriggerEvent>(topics::kTriggerEvents, 100);
  stages_ = std::make_unique<StageReadyWait>(nh_, options_.wait_for_stages);
  stages_since_ = ros::WallTime::now();
  info_sub_ = nh_.subscribe(topics::kCameraInfo, 100, &TriggerSyncNode::onCameraInfo, this);
  start_srv_ = private_nh.advertiseService("start", &TriggerSyncNode::onStart, this);
  stop_srv_ = private_nh.advertiseService("stop", &TriggerSyncNode::onStop, this);

  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, describeDevice(options_.link));
  event_diag_ = &diagnostics_->addStream(topics::kTriggerEvents, options_.rate_hz * 0.95,
                                         options_.rate_hz * 1.05, 0.5);
  DeviceChannel::Handlers handlers;
  handlers.supervise = [this](const LinkStatus& status, bool fresh) { supervise(status, fresh); };
  handlers.lost = [this]() { running_ = false; };
  handlers.event = [this](const scanner_fw::Frame& f, double) { onDeviceEvent(f); };
  channel_ = std::make_unique<DeviceChannel>(nh_, options_.link, scanner_fw::kTriggerChannel,
                                             "trigger_sync", diagnostics_.get(), 0.1, handlers);
  diagnostics_->add("frame pairing", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    pairingDiagnostics(stat);
  });
  ROS_INFO_STREAM("trigger_sync: " << describeDevice(options_.link) << ", " << options_.rate_hz
                                   << " Hz, exposure " << options_.exposure_us << " us, outputs "
                                   << wiringToString(options_.wiring)
                                   << (options_.start ? "" : "; waiting for ~start"));
}

TriggerSyncNode::~TriggerSyncNode() {
  diagnostics_->stop();  // its tasks read the channel
  channel_->leaveSafe(&triggerStop, "trigger stopped", "stops the trigger");
  channel_->close();  // no event comes after it
  std::lock_guard<std::mutex> lock(mutex_);
  const FramePairingStats& s = pairing_.stats();
  ROS_INFO_STREAM("trigger_sync: " << pulses_ << " pulses published, " << pulses_lost_
                                   << " lost on the link, " << unmapped_ << " before the clock "
                                   "was known; frames: " << s.paired << " with a trigger, "
                                   << s.unknown << " without; " << s.triggers_unmatched
                                   << " trigger(s) without a frame");
}

void TriggerSyncNode::supervise(const LinkStatus& status, bool fresh) {
  if (fresh) running_ = false;
  const bool device_running = status.state_flags & scanner_fw::kFlagTriggering;
  if (!channel_->flagsCurrent(status)) return;
  if (running_ && !device_running) {
    // The device stopped by itself: its watchdog, or it restarted.
    ROS_WARN_STREAM("trigger_sync: the device stopped triggering (watchdog or restart); "
                    "starting again");
    running_ = false;
  }
  std::string error;
  if (want_running_ && !running_ && !stagesReady()) return;
  if (want_running_ && !running_) {
    channel_->markCommand();
    if (triggerStart(channel_->link(), 1.0 / options_.rate_hz, options_.exposure_us * 1e-6, &error)) {
      running_ = true;
      ROS_INFO_STREAM("trigger_sync: triggering at " << options_.rate_hz << " Hz");
    } else {
      ROS_WARN_STREAM_THROTTLE(5.0, "trigger_sync: cannot start the trigger: " << error);
    }
  } else if (!want_running_ && device_running) {
    channel_->markCommand();
    if (triggerStop(channel_->link(), &error)) {
      running_ = false;
    } else {
      ROS_WARN_STREAM_THROTTLE(5.0, "trigger_sync: cannot stop the trigger: " << error);
    }
  }
}

bool TriggerSyncNode::stagesReady() {
  const std::vector<std::string> missing = stages_->missing();
  if (missing.empty()) {
    if (stages_noted_) {
      ROS_INFO_STREAM("trigger_sync: the stages waited for hear their inputs after "
                      << (ros::WallTime::now() - stages_since_).toSec() << " s");
      stages_noted_ = false;
    }
    return true;
  }
  std::string names;
  for (const std::string& m : missing) names += (names.empty() ? "" : ", ") + m;
  if (!stages_noted_) {
    ROS_INFO_STREAM("trigger_sync: the trigger waits for " << names << " to hear its inputs");
    stages_noted_ = true;
  } else {
    ROS_INFO_STREAM_THROTTLE(10.0, "trigger_sync: still waiting for " << names << " after "
                                       << (ros::WallTime::now() - stages_since_).toSec()
                                       << " s (each says what it lacks)");
  }
  return false;
}

void TriggerSyncNode::onDeviceEvent(const scanner_fw::Frame& frame) {
  const auto pulse = decodeTriggerEvent(frame);
  if (!pulse) return;
  const auto stamp = channel_->link().toHost(pulse->start_us);
  std::lock_guard<std::mutex> lock(mutex_);
  if (have_sequence_ && pulse->sequence > last_sequence_ + 1) {
    pulses_lost_ += pulse->sequence - last_sequence_ - 1;
  }
  have_sequence_ = true;
  last_sequence_ = pulse->sequence;
  if (!stamp || *stamp <= 0.0) {
    ++unmapped_;
    return;
  }
  TriggerEvent event;
  event.header.stamp = ros::Time(*stamp);
  event.sequence = pulse->sequence;
  event.exposure_s = pulse->exposure_us * 1e-6;
  event.laser_ids = laserIdsOfMask(pulse->laser_mask, options_.wiring);
  event_pub_.publish(event);
  event_diag_->tick(event.header.stamp);
  ++pulses_;
  last_stamp_s_ = *stamp;
  // Until the camera's first frame there is nothing to pair: pulses then are not "lost frames".
  const TriggerRecord record{pulses_, *stamp, pulse->sequence};
  if (camera_seen_) {
    pairing_.addTrigger(record);
  } else {
    before_camera_.push_back(record);
    if (before_camera_.size() > 16) before_camera_.pop_front();
  }
}

void TriggerSyncNode::onCameraInfo(const sensor_msgs::CameraInfo::ConstPtr& info) {
  std::lock_guard<std::mutex> lock(mutex_);
  const double now = ros::Time::now().toSec();
  if (!camera_seen_) {
    // The first frame's own pulse came before it: the pulses that could have exposed it join.
    camera_seen_ = true;
    for (const TriggerRecord& t : before_camera_) {
      if (t.exposure_start_s >= info->header.stamp.toSec() - options_.pairing.max_latency_s) {
        pairing_.addTrigger(t);
      }
    }
    before_camera_.clear();
  }
  pairing_.addFrame(FrameRecord{info->header.seq, info->header.stamp.toSec(), now});
  pairing_.expire(now);
}

void TriggerSyncNode::pairingDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  std::lock_guard<std::mutex> lock(mutex_);
  pairing_.expire(ros::Time::now().toSec());
  const FramePairingStats& s = pairing_.stats();
  using diagnostic_msgs::DiagnosticStatus;
  if (s.frames == 0) {
    stat.summary(DiagnosticStatus::OK, "no camera frames seen (camera_info)");
  } else if (s.unknown > 0 || s.triggers_unmatched > 1) {
    stat.summaryf(DiagnosticStatus::WARN, "%lu frame(s) without a trigger, %lu trigger(s) without "
                  "a frame", static_cast<unsigned long>(s.unknown),
                  static_cast<unsigned long>(s.triggers_unmatched));
  } else {
    stat.summary(DiagnosticStatus::OK, "every frame has its trigger");
  }
  stat.add("pulses published", pulses_);
  stat.add("pulses lost on the link", pulses_lost_);
  stat.add("pulses before the clock was known", unmapped_);
  stat.add("frames", s.frames);
  stat.add("frames with a trigger", s.paired);
  stat.add("frames without a trigger", s.unknown);
  stat.add("triggers without a frame", s.triggers_unmatched);
}

bool TriggerSyncNode::onStart(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  want_running_ = true;
  channel_->markCommand();
  std::string error;
  res.success = running_ ||
                triggerStart(channel_->link(), 1.0 / options_.rate_hz, options_.exposure_us * 1e-6, &error);
  if (res.success) running_ = true;
  res.message = res.success ? "triggering" : "cannot start the trigger: " + error;
  return true;
}

bool TriggerSyncNode::onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  want_running_ = false;
  channel_->markCommand();
  std::string error;
  res.success = triggerStop(channel_->link(), &error);
  if (res.success) running_ = false;
  res.message = res.success ? "stopped" : "cannot stop the trigger: " + error;
  return true;
}

}  // namespace scanner
