#include "scanner/ros/accumulator_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Path.h>
#include <std_msgs/String.h>

#include "scanner/ScanProgress.h"
#include "scanner/core/cloud_files.h"
#include "scanner/core/files.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/ros/world_pose.h"
#include "scanner/ros/recorded_scan.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

AccumulatorNodeOptions readAccumulatorNodeOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  AccumulatorNodeOptions o;
  o.calibration_path = p.required<std::string>("calibration");
  const AccumulatorSettings defaults = defaultAccumulatorSettings();
  o.settings = p.settings(topics::kScanSettings, defaults, accumulatorSettingsBeforeRecording(),
                          {}, &readAccumulatorSettings);
  o.output = p.optional<std::string>("output", o.output);
  o.save_pcd = p.optional<bool>("save_pcd", o.save_pcd);
  o.base_frame = p.optional<std::string>("base_frame", o.base_frame);
  o.rotor_frame = p.optional<std::string>("rotor_frame", o.rotor_frame);
  o.publish_rate_hz = p.inRange("publish_rate_hz", o.publish_rate_hz, 0.0, 10.0);
  o.publish_max_points = p.integer("publish_max_points", o.publish_max_points, 1000, 100000000);
  o.publish_tf = p.optional<bool>("publish_tf", o.publish_tf);
  o.idle_timeout_s = p.inRange("idle_timeout_s", o.idle_timeout_s, 0.0, 1e6);
  o.queue_size = p.integer("queue_size", o.queue_size, 1, 10000);
  o.mount_path = p.optional<std::string>("mount", o.mount_path);
  o.odometry_tf = p.optional<bool>("odometry_tf", o.odometry_tf);
  const std::string settings_bag = bagOfSource(p.optional<std::string>("settings", ""));
  p.rejectUnknown();
  o.world_frame = o.settings.settings.world_frame;
  o.vehicle_frame = o.settings.settings.vehicle_frame;
  o.navigation = o.settings.settings.navigation;
  if (o.world_frame.empty() && !o.mount_path.empty()) {
    throw std::invalid_argument("parameter 'mount' is set without 'world_frame'; a mount "
                                "places the scanner on a moving vehicle: set world_frame (odom)");
  }
  // A replay of a mobile scan takes the mount the scan recorded.
  if (!o.world_frame.empty() && o.mount_path.empty() && !settings_bag.empty()) {
    o.mount_path = "bag:" + settings_bag;
  }
  if (!o.mount_path.empty()) {
    o.vehicle_T_base = loadMountSource(o.mount_path, o.vehicle_frame, o.base_frame);
  }
  std::vector<const std::string*> frames = {&o.base_frame, &o.rotor_frame};
  if (!o.world_frame.empty()) frames.insert(frames.end(), {&o.world_frame, &o.vehicle_frame});
  for (const std::string* frame : frames) {
    if (frame->empty() || frame->front() == '/') {
      throw std::invalid_argument("frame ids must be non-empty and not start with '/': '" +
                                  *frame + "'");
    }
  }
  // Before the scan starts, so that a scan never finds out at its end where it cannot save.
  if (!o.output.empty()) prepareCloudOutput(o.output, "the cloud");
  o.calibration = loadCalibrationSource(o.calibration_path);
  return o;
}

AccumulatorNode::AccumulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                 const AccumulatorNodeOptions& options)
    : options_(options),
      nh_(nh),
      placer_(options.settings.settings, options.calibration.encoder_offset_rad,
              [this](const std::string& frame_id) { return poseOf(frame_id); },
              options.world_frame.empty()
                  ? FramePlacer::WorldLookup()
                  : [this](double time_s) { return worldPoseAt(time_s); }),
      navigation_(options.navigation) {
  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, "none");
  // One progress message per frame placed.
  progress_diag_ = &diagnostics_->addStream(topics::kScanProgress, 0.5, 1e9, 2.0);
  diagnostics_->add("scan", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    const Counters c = counters();
    const AccumulationProgress a = progress();
    using diagnostic_msgs::DiagnosticStatus;
    if (c.dropped() > 0) {
      stat.summaryf(DiagnosticStatus::WARN, "%lu frame(s) dropped",
                    static_cast<unsigned long>(c.dropped()));
    } else {
      stat.summary(DiagnosticStatus::OK, a.complete ? "complete" : "accumulating");
    }
    const FramePlacementCounters& f = c.placement;
    stat.add("fraction", a.fraction);
    stat.add("points", a.points);
    stat.add("frames in", f.frames + c.bad_clouds);
    stat.add("frames placed", a.frames);
    stat.add("frames at a standstill (left out)", a.repeated_frames);
    stat.add("frames before the first encoder sample (left out)", f.before_encoder);
    stat.add("points at a standstill (left out)", a.repeated_points);
    stat.add("dropped: encoder stalled", f.encoder_stalled);
    stat.add("dropped: encoder gap", f.encoder_gap);
    stat.add("dropped: before the encoder history", f.too_old);
    stat.add("dropped: no tf", f.no_pose);
    stat.add("dropped: duplicates", f.duplicates);
    stat.add("dropped: bad clouds", c.bad_clouds);
    stat.add("out of order (placed)", f.out_of_order);
    stat.add("after the end (ignored)", f.after_end);
    stat.add("joint_states without the joint", c.joint_missing);
    if (!options_.world_frame.empty()) {
      stat.add("frames before the navigation (left out)", f.before_navigation);
      stat.add("dropped: navigation late or stopped", f.navigation_late);
      stat.add("dropped: navigation gap, jump or backwards", f.navigation_fault);
      stat.add("navigation samples", c.navigation.samples);
      stat.add("navigation gaps", c.navigation.gaps);
      stat.add("navigation jumps", c.navigation.jumps);
      stat.add("navigation samples backwards in time", c.navigation.backwards);
    }
  });
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
  if (options_.publish_tf) {
    tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
    static_broadcaster_ = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
    std::vector<geometry_msgs::TransformStamped> statics = {
        toTransformMsg(options_.calibration.rotor_T_camera, options_.rotor_frame,
                       topics::kCameraFrame, ros::Time(0))};
    if (!options_.mount_path.empty()) {
      statics.push_back(toTransformMsg(options_.vehicle_T_base, options_.vehicle_frame,
                                       options_.base_frame, ros::Time(0)));
    }
    static_broadcaster_->sendTransform(statics);
  }
  if (!options_.world_frame.empty()) {
    path_pub_ = nh_.advertise<nav_msgs::Path>(topics::kScanPath, 1, /*latch=*/true);
    nav_sub_ = nh_.subscribe(topics::kNavOdometry, 500, &AccumulatorNode::onNavigation, this,
                             ros::TransportHints().tcpNoDelay());
  }
  cloud_pub_ = nh_.advertise<sensor_msgs::PointCloud2>(topics::kCloud, 1, /*latch=*/true);
  // What this scan was assembled with, latched, so that a bag of the raw topics can be
  // reconstructed offline the same way (reconstruct_bag, offline_reconstruct.launch).
  calibration_pub_ = nh_.advertise<std_msgs::String>(topics::kCalibration, 1, /*latch=*/true);
  settings_pub_ = nh_.advertise<std_msgs::String>(topics::kScanSettings, 1, /*latch=*/true);
  std_msgs::String text;
  text.data = calibrationToYaml(options_.calibration);
  calibration_pub_.publish(text);
  text.data = toYaml(options_.settings.settings);
  settings_pub_.publish(text);
  progress_pub_ = nh_.advertise<ScanProgress>(topics::kScanProgress, 10);
  // The process waits for the final save before it stops at the scan's end.
  ProcessStop::hold(this);
  end_watch_ = std::make_unique<ScanEndWatch>(nh_, "accumulator",
                                              [this](const ScanEnd& end) { onScanEnd(end); });
  worker_ = std::thread([this] { workerLoop(); });
  points_sub_ = nh_.subscribe(topics::kFramePoints, static_cast<uint32_t>(options_.queue_size),
                              &AccumulatorNode::onPoints, this, ros::TransportHints().tcpNoDelay());
  joint_sub_ = nh_.subscribe(topics::kJointStates, 200, &AccumulatorNode::onJointState, this,
                             ros::TransportHints().tcpNoDelay());
  stage_ready_ = std::make_unique<StageReadyAnnouncer>(
      nh_, "accumulator",
      std::vector<StageReadyAnnouncer::Input>{
          {points_sub_.getTopic(), [this] { return points_sub_.getNumPublishers(); }},
          {joint_sub_.getTopic(), [this] { return joint_sub_.getNumPublishers(); }}});
  save_srv_ = private_nh.advertiseService(topics::kSaveCloud, &AccumulatorNode::onSave, this);
  timer_ = nh_.createWallTimer(ros::WallDuration(0.1), &AccumulatorNode::onTimer, this);
  std::ostringstream what;
  if (revolutions() > 0) {
    what << revolutions() << " revolution(s)";
  } else {
    what << "until stopped";
  }
  what << (options_.output.empty() ? ", not saved automatically" : ", saves to " + options_.output);
  ROS_INFO_STREAM("accumulator: " << points_sub_.getTopic() << " + " << joint_sub_.getTopic()
                                  << " -> " << cloud_pub_.getTopic() << " in "
                                  << cloudFrame() << "; " << what.str());
  if (!options_.world_frame.empty()) {
    ROS_INFO_STREAM("accumulator: mobile: each frame placed with tf " << options_.world_frame
                    << " <- " << options_.base_frame << " at its moment, the navigation watched on "
                    << nav_sub_.getTopic()
                    << (options_.mount_path.empty() ? std::string()
                                                    : "; the mount from " + options_.mount_path));
  }
  ROS_INFO_STREAM("accumulator: settings " << describeSettings(options_.settings));
}

AccumulatorNode::~AccumulatorNode() {
  diagnostics_.reset();  // its tasks read what the rest of this destructor takes down
  end_watch_.reset();
  ProcessStop::drop(this);
  timer_.stop();
  points_sub_.shutdown();
  joint_sub_.shutdown();
  {
    std::lock_guard<std::mutex> lock(worker_mutex_);
    stop_ = true;
  }
  worker_cv_.notify_all();
  if (worker_.joinable()) worker_.join();  // finishes the queued jobs first
  BlockCloud::Snapshot snapshot;
  std::vector<PlacedFrame> frames;
  std::string summary;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (options_.output.empty() || (saved_once_ && saved_points_ == placer_.accumulator().size())) {
      return;
    }
    snapshot = placer_.accumulator().snapshot();
    frames = placer_.accumulator().frames();
    summary = summaryLocked();
  }
  logWarnAlways("accumulator: stopped before the scan was complete; saving what it has: " +
                summary);
  std::vector<PathPose> path;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    path = placer_.path();
  }
  save(options_.output, snapshot, frames, path);
}

AccumulatorNode::Counters AccumulatorNode::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Counters c = counters_;
  c.placement = placer_.counters();
  c.navigation = navigation_.counters();
  return c;
}

void AccumulatorNode::onNavigation(const nav_msgs::Odometry::ConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (navigation_.counters().samples == 0) {
    const std::string frames =
        odometryFramesProblem(*msg, options_.world_frame, options_.vehicle_frame);
    if (!frames.empty()) ROS_WARN_STREAM("accumulator: " << frames);
  }
  const NavigationWatch::Sample s =
      addOdometry(*msg, &navigation_, options_.odometry_tf ? &tf_buffer_ : nullptr);
  uint64_t held = 0;
  if (s != NavigationWatch::Sample::kOk && s != NavigationWatch::Sample::kDuplicate &&
      warn_nav_sample_.due(&held)) {
    const std::string& what = navigation_.lastFault();
    ROS_WARN_STREAM("accumulator: " << what << " on " << nav_sub_.getTopic()
                    << "; the frames taken in that stretch are left out" << heldBack(held));
  }
  processPending(ros::WallTime::now());
}

WorldPose AccumulatorNode::worldPoseAt(double time_s) {
  return lookupWorldPose(navigation_, tf_buffer_, options_.world_frame, options_.base_frame, time_s,
                         nav_sub_.getTopic(), &navigation_error_);
}

AccumulationProgress AccumulatorNode::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  AccumulationProgress p = placer_.progress();
  p.dropped_frames += counters_.bad_clouds;
  return p;
}

void AccumulatorNode::onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
  const std::string& joint_name = options_.settings.settings.joint_name;
  const auto it = std::find(msg->name.begin(), msg->name.end(), joint_name);
  if (it == msg->name.end() || msg->position.size() < msg->name.size()) {
    uint64_t held = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.joint_missing;
    }
    if (warn_joint_.due(&held)) {
      ROS_WARN_STREAM("accumulator: a message on " << joint_sub_.getTopic() << " has no position "
                      << "for joint '" << joint_name << "'; set the joint_name parameter "
                      << "to the encoder's joint" << heldBack(held));
    }
    return;
  }
  const double reading = msg->position[static_cast<size_t>(it - msg->name.begin())];
  const double stamp = msg->header.stamp.toSec();
  bool added;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    added = placer_.addEncoderSample(stamp, reading);
    processPending(ros::WallTime::now());
  }
  if (added && tf_broadcaster_) {
    const double joint = reading - options_.calibration.encoder_offset_rad;
    tf_broadcaster_->sendTransform(
        toTransformMsg(rotationAboutZ(joint), options_.base_frame, options_.rotor_frame,
                       ros::Time(std::max(0.0, stamp - options_.settings.settings.encoder.latency_s))));
  }
}

void AccumulatorNode::onPoints(const sensor_msgs::PointCloud2::ConstPtr& cloud) {
  const ros::WallTime now = ros::WallTime::now();
  std::vector<ScanPoint> points;
  std::string bad;
  try {
    points = fromPointCloud2(*cloud);
  } catch (const std::invalid_argument& e) {
    bad = e.what();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  uint64_t held = 0;
  if (!bad.empty()) {
    ++counters_.bad_clouds;
    if (warn_bad_.due(&held)) {
      ROS_WARN_STREAM("accumulator: dropped a cloud on " << points_sub_.getTopic() << ": " << bad
                                                         << heldBack(held));
    }
    publishProgressLocked(cloud->header.stamp);
    return;
  }
  const double t = cloud->header.stamp.toSec();
  if (!have_first_frame_) {
    have_first_frame_ = true;
    first_frame_wall_ = now;
    first_frame_s_ = t;
  }
  last_frame_wall_ = now;
  last_frame_ros_s_ = ros::Time::now().toSec();
  waiting_logged_ = false;
  const auto refused = placer_.addFrame(t, now.toSec(), cloud->header.frame_id, std::move(points));
  if (refused && refused->outcome == FrameOutcome::kDuplicate) {
    publishProgressLocked(cloud->header.stamp);
    if (warn_dup_.due(&held)) {
      ROS_WARN_STREAM("accumulator: dropped a frame on " << points_sub_.getTopic()
                      << " stamped " << cloud->header.stamp << " like one already taken "
                      << "(a duplicate, or a source that does not stamp its frames)"
                      << heldBack(held));
    }
    return;
  }
  processPending(now);
}

std::optional<Rigid3> AccumulatorNode::poseOf(const std::string& frame_id) {
  try {
    return toRigid3(tf_buffer_.lookupTransform(options_.rotor_frame, frame_id, ros::Time(0)));
  } catch (const tf2::TransformException& e) {
    tf_error_ = e.what();
    return std::nullopt;
  }
}

void AccumulatorNode::processPending(const ros::WallTime& now) {
  const double max_wait_s = options_.settings.settings.max_wait_s;
  for (const FramePlacement& f : placer_.process(now.toSec())) {
    uint64_t held = 0;
    switch (f.outcome) {
      case FrameOutcome::kPlaced:
        last_frame_s_ = f.time_s;
        break;
      case FrameOutcome::kBeforeEncoder:
        if (placer_.counters().before_encoder == 1) {
          ROS_INFO_STREAM("accumulator: the frame(s) taken before the first encoder sample ("
                          << std::fixed << std::setprecision(3) << placer_.track().oldestStamp()
                          << " s) are left out: the camera started before the encoder");
        }
        break;
      case FrameOutcome::kEncoderStalled:
        if (warn_stall_.due(&held)) {
          ROS_WARN_STREAM("accumulator: dropped a frame at "
                          << std::fixed << std::setprecision(3) << f.time_s
                          << " s: no encoder sample after it on " << joint_sub_.getTopic()
                          << " within max_wait_s " << max_wait_s << " s (newest: "
                          << (placer_.track().empty() ? -1.0 : placer_.track().newestStamp())
                          << " s); the encoder has stalled or its clock is behind the camera's"
                          << heldBack(held));
        }
        break;
      case FrameOutcome::kEncoderGap:
      case FrameOutcome::kTooOld: {
        const bool gap = f.outcome == FrameOutcome::kEncoderGap;
        if ((gap ? warn_gap_ : warn_old_).due(&held)) {
          ROS_WARN_STREAM("accumulator: dropped a frame at "
                          << std::fixed << std::setprecision(3) << f.time_s << " s: "
                          << (gap ? "the encoder samples around it are more than "
                                    "encoder_max_gap_s apart (the encoder stalled then)"
                                  : "it is older than the encoder history kept (frames are "
                                    "late by many seconds?)")
                          << heldBack(held));
        }
        break;
      }
      case FrameOutcome::kNoPose:
        if (warn_tf_.due(&held)) {
          ROS_WARN_STREAM("accumulator: dropped a frame: no transform "
                          << options_.rotor_frame << " <- the frame's in tf within max_wait_s ("
                          << tf_error_ << "); publish_tf publishes it from the calibration, or "
                          << "a robot_state_publisher must" << heldBack(held));
        }
        break;
      case FrameOutcome::kBeforeNavigation:
        if (placer_.counters().before_navigation == 1) {
          ROS_INFO_STREAM("accumulator: the frame(s) taken before the first navigation sample ("
                          << std::fixed << std::setprecision(3) << navigation_.firstStamp()
                          << " s) on " << nav_sub_.getTopic()
                          << " are left out: the navigation started after the camera");
        }
        break;
      case FrameOutcome::kNavigationLate:
      case FrameOutcome::kNavigationFault:
        if (warn_nav_.due(&held)) {
          ROS_WARN_STREAM("accumulator: dropped a frame at "
                          << std::fixed << std::setprecision(3) << f.time_s << " s: "
                          << (f.outcome == FrameOutcome::kNavigationLate
                                  ? "no pose of " + options_.base_frame + " in " +
                                        options_.world_frame + " within max_wait_s (" +
                                        navigation_error_ +
                                        "); the navigation is late or has stopped"
                                  : "the navigation has " + navigation_error_)
                          << heldBack(held));
        }
        break;
      case FrameOutcome::kDuplicate:
      case FrameOutcome::kAfterEnd:
        break;
    }
    publishProgressLocked(ros::Time(f.time_s));
  }
  const AccumulationProgress a = placer_.progress();
  if (revolutions() > 0 && a.fraction >= next_progress_log_ && !a.complete) {
    ROS_INFO_STREAM("accumulator: " << progressSummary(a, revolutions()));
    while (next_progress_log_ <= a.fraction) next_progress_log_ += 0.1;
  }
  if (a.complete) finishLocked("complete", true);
}

void AccumulatorNode::publishProgressLocked(const ros::Time& stamp) {
  const AccumulationProgress a = placer_.progress();
  auto msg = boost::make_shared<scanner::ScanProgress>();
  msg->header.stamp = stamp;
  msg->header.frame_id = cloudFrame();
  msg->fraction = a.fraction;
  msg->turned_rad = a.turned_rad;
  msg->points = a.points;
  msg->frames = a.frames;
  msg->dropped_frames = a.dropped_frames + counters_.bad_clouds;
  msg->complete = a.complete;
  progress_pub_.publish(msg);
  progress_diag_->tick(stamp);
}

void AccumulatorNode::finishLocked(const std::string& why, bool announce) {
  if (finished_) return;
  finished_ = true;
  // The frames still waiting are decided on what has come (a frame whose navigation never came
  // is counted late), so that the summary counts every frame.
  if (!options_.world_frame.empty()) placer_.process(ros::WallTime::now().toSec(), true);
  placer_.end();
  announce_end_ = announce;
  ROS_INFO_STREAM("accumulator: scan " << why << ": " << summaryLocked());
  Job job{Job::kSave, options_.output, true, nullptr};
  enqueue(job);
}

void AccumulatorNode::onScanEnd(const ScanEnd& end) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;  // its own end, announced after the final save
  finishLocked(describeScanEnd(end), false);
}

bool AccumulatorNode::idleLocked(const ros::WallTime& now) {
  if (options_.idle_timeout_s <= 0 || !have_first_frame_ || placer_.waiting() > 0) return false;
  if ((now - last_frame_wall_).toSec() <= options_.idle_timeout_s) return false;
  if (!ros::Time::isSimTime()) return true;
  // Simulated time: no frame for idle_timeout_s of it is an end; time standing still is a slow
  // source (a simulator rendering, a paused player) as long as something publishes the clock.
  if (ros::Time::now().toSec() - last_frame_ros_s_ > options_.idle_timeout_s) return true;
  if ((now - last_clock_check_).toSec() < 1.0) return false;
  last_clock_check_ = now;
  ros::master::V_TopicInfo published;
  if (!ros::master::getTopics(published)) return false;  // the master is gone: so is the scan
  const bool clock_source = std::any_of(published.begin(), published.end(),
                                        [](const ros::master::TopicInfo& t) {
                                          return t.name == "/clock";
                                        });
  if (!clock_source) return true;
  if (!waiting_logged_) {
    waiting_logged_ = true;
    ROS_INFO_STREAM("accumulator: no frame for " << (now - last_frame_wall_).toSec()
                    << " s, but simulated time stands still at " << std::fixed
                    << std::setprecision(3) << ros::Time::now().toSec()
                    << " s and its source is running (a simulator rendering a slow frame): "
                       "waiting");
  }
  return false;
}

std::string AccumulatorNode::summaryLocked() const {
  std::ostringstream s;
  AccumulationProgress p = placer_.progress();
  p.dropped_frames += counters_.bad_clouds;
  s << progressSummary(p, revolutions());
  const FramePlacementCounters& f = placer_.counters();
  if (p.dropped_frames > 0) {
    s << " [dropped: " << f.encoder_stalled << " encoder stalled, " << f.encoder_gap
      << " encoder gap, " << f.too_old << " too old, " << f.no_pose << " no tf, "
      << f.duplicates << " duplicate, " << counters_.bad_clouds << " bad";
    if (!options_.world_frame.empty()) {
      s << ", " << f.navigation_late << " navigation late, " << f.navigation_fault
        << " navigation fault";
    }
    s << "]";
  }
  if (f.before_navigation > 0) s << " (" << f.before_navigation << " before the navigation)";
  if (have_first_frame_) {
    s << std::fixed << std::setprecision(1) << " in "
      << (last_frame_wall_ - first_frame_wall_).toSec()
      << " s wall time (" << (last_frame_s_ - first_frame_s_) << " s of ROS time)";
  }
  return s.str();
}

void AccumulatorNode::onTimer(const ros::WallTimerEvent& event) {
  const ros::WallTime now = event.current_real;
  std::lock_guard<std::mutex> lock(mutex_);
  processPending(now);
  if (!finished_ && idleLocked(now)) {
    std::ostringstream why;
    why << "no frame for " << options_.idle_timeout_s << " s (idle_timeout_s)";
    ROS_WARN_STREAM("accumulator: " << why.str() << "; the scan ends incomplete");
    finishLocked("ended: " + why.str(), true);
  }
  if (options_.publish_rate_hz > 0 && !publish_queued_ &&
      placer_.accumulator().size() != published_points_) {
    if ((now - last_publish_).toSec() >= 1.0 / options_.publish_rate_hz || finished_) {
      last_publish_ = now;
      publish_queued_ = true;
      enqueue(Job{Job::kPublish, "", false, nullptr});
    }
  }
}

bool AccumulatorNode::onSave(SaveCloud::Request& request, SaveCloud::Response& response) {
  const std::string path = request.path.empty() ? options_.output : request.path;
  if (path.empty()) {
    response.success = false;
    response.message = "no path given and the accumulator has no 'output' parameter";
    return true;
  }
  auto reply = std::make_shared<std::promise<SaveCloud::Response>>();
  auto future = reply->get_future();
  enqueue(Job{Job::kSave, path, false, reply});
  if (future.wait_for(std::chrono::minutes(5)) != std::future_status::ready) {
    response.success = false;
    response.message = "the save did not finish within 5 minutes";
    return true;
  }
  response = future.get();
  return true;
}

void AccumulatorNode::enqueue(Job job) {
  {
    std::lock_guard<std::mutex> lock(worker_mutex_);
    jobs_.push_back(std::move(job));
  }
  worker_cv_.notify_one();
}

void AccumulatorNode::workerLoop() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(worker_mutex_);
      worker_cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stop_ and nothing left
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    BlockCloud::Snapshot snapshot;
    std::vector<PlacedFrame> frames;  // for a save: the frames of that snapshot
    std::vector<PathPose> path;       // mobile: the base's poses of those frames
    ros::Time stamp;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      snapshot = placer_.accumulator().snapshot();
      if (job.kind != Job::kPublish) frames = placer_.accumulator().frames();
      if (!options_.world_frame.empty() && (job.kind != Job::kPublish ||
                                            placer_.path().size() != published_path_)) {
        path = placer_.path();
        if (job.kind == Job::kPublish) published_path_ = path.size();
      }
      stamp = ros::Time(std::max(0.0, last_frame_s_));
      if (job.kind == Job::kPublish) {
        publish_queued_ = false;
        published_points_ = snapshot.size;
      }
    }
    if (job.kind == Job::kPublish) {
      publishCloud(snapshot, stamp);
      if (!path.empty()) publishPath(path);
      continue;
    }
    SaveCloud::Response reply;
    if (job.path.empty()) {
      reply.success = false;
      reply.message = "no output path: the cloud is not saved (set the 'output' parameter)";
      ROS_WARN_STREAM("accumulator: " << reply.message);
    } else {
      reply = save(job.path, snapshot, frames, path);
    }
    if (reply.success && job.path == options_.output) {
      std::lock_guard<std::mutex> lock(mutex_);
      saved_points_ = snapshot.size;
      saved_once_ = true;
    }
    if (job.reply) job.reply->set_value(reply);
    if (job.final) {
      publishCloud(snapshot, stamp);
      if (!path.empty()) publishPath(path);
      bool announce;
      std::string summary;
      bool complete;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        announce = announce_end_;
        summary = summaryLocked();
        complete = placer_.accumulator().progress().complete;
      }
      if (announce) end_watch_->announce(complete, summary + "; " + reply.message);
      ProcessStop::letGo(this);
    }
  }
}

void AccumulatorNode::publishPath(const std::vector<PathPose>& path) {
  auto msg = boost::make_shared<nav_msgs::Path>();
  msg->header.frame_id = options_.world_frame;
  msg->header.stamp = ros::Time(path.back().time_s);
  msg->poses.reserve(path.size());
  for (const PathPose& p : path) {
    const geometry_msgs::TransformStamped t =
        toTransformMsg(p.world_T_base, options_.world_frame, options_.base_frame,
                       ros::Time(p.time_s));
    geometry_msgs::PoseStamped pose;
    pose.header = t.header;
    pose.pose.position.x = t.transform.translation.x;
    pose.pose.position.y = t.transform.translation.y;
    pose.pose.position.z = t.transform.translation.z;
    pose.pose.orientation = t.transform.rotation;
    msg->poses.push_back(pose);
  }
  path_pub_.publish(msg);
}

void AccumulatorNode::publishCloud(const BlockCloud::Snapshot& snapshot, const ros::Time& stamp) {
  std_msgs::Header header;
  header.frame_id = cloudFrame();
  header.stamp = stamp;
  const size_t max = static_cast<size_t>(options_.publish_max_points);
  const size_t stride = snapshot.size > max ? (snapshot.size + max - 1) / max : 1;
  cloud_pub_.publish(boost::make_shared<sensor_msgs::PointCloud2>(
      toPointCloud2(snapshot, header, stride)));
}

SaveCloud::Response AccumulatorNode::save(const std::string& path,
                                          const BlockCloud::Snapshot& snapshot,
                                          const std::vector<PlacedFrame>& frames,
                                          const std::vector<PathPose>& trajectory) {
  SaveCloud::Response reply;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    size_t saved = 0;
    std::ostringstream m;
    m << saveScanCloud(path, snapshot.flatten(), frames, options_.settings.settings.outliers,
                       options_.save_pcd, &saved);
    if (!options_.world_frame.empty()) {
      const std::string file = trajectoryPathFor(path);
      savePoses(file, trajectory,
                "scanner trajectory of " + std::filesystem::path(path).filename().string() +
                    ": the pose of " + options_.base_frame + " in " + options_.world_frame +
                    " at each frame in the cloud, as the navigation placed it");
      m << ", the trajectory (" << trajectory.size() << " poses) to " << file;
    }
    m << " in " << std::fixed << std::setprecision(2)
      << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s";
    reply.success = true;
    reply.points = saved;
    reply.message = m.str();
    logInfoAlways("accumulator: " + reply.message);
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.saves;
  } catch (const std::exception& e) {
    reply.success = false;
    reply.message = std::string("could not save the cloud: ") + e.what();
    logErrorAlways("accumulator: " + reply.message);
  }
  return reply;
}

}  // namespace scanner
