#include "scanner/ros/accumulator_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include <geometry_msgs/TransformStamped.h>
#include <std_msgs/String.h>

#include "scanner/ScanProgress.h"
#include "scanner/ros/bag_reconstruction.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

AccumulatorNodeOptions readAccumulatorNodeOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  AccumulatorNodeOptions o;
  o.calibration_path = p.required<std::string>("calibration");
  // Replaying a bag: the settings the live scan was assembled with, instead of these parameters.
  const std::string settings_source = p.optional<std::string>("scan_settings", "");
  ScanSettings recorded;
  if (!settings_source.empty()) {
    for (const char* name : {"revolutions", "voxel_m", "standstill_deg", "encoder_latency_s",
                             "encoder_smoothing_s", "encoder_max_gap_s", "joint_name"}) {
      if (private_nh.hasParam(name)) {
        throw std::invalid_argument("parameter '" + private_nh.resolveName(name) +
                                    "' is set, but 'scan_settings' gives it; set one of them");
      }
    }
    recorded = loadScanSettingsSource(settings_source);
  }
  o.accumulator.revolutions =
      p.inRange("revolutions", recorded.accumulator.revolutions, 0.0, 1000.0);
  o.accumulator.voxel_m = p.inRange("voxel_m", recorded.accumulator.voxel_m, 0.0, 1.0);
  o.accumulator.standstill_rad =
      p.inRange("standstill_deg", recorded.accumulator.standstill_rad * 180.0 / M_PI, 0.0, 10.0) *
      M_PI / 180.0;
  o.encoder.latency_s = p.inRange("encoder_latency_s", recorded.encoder.latency_s, -1.0, 1.0);
  // A 40 ms line fit halves the cloud's error against interpolation for a 12-bit encoder at
  // 200 Hz (README, "The scan"); frames wait 20 ms longer for it.
  o.encoder.smoothing_window_s = p.inRange(
      "encoder_smoothing_s", settings_source.empty() ? 0.04 : recorded.encoder.smoothing_window_s,
      0.0, 1.0);
  o.encoder.max_gap_s = p.inRange("encoder_max_gap_s", recorded.encoder.max_gap_s, 1e-4, 10.0);
  o.outliers.mean_k = static_cast<int>(p.inRange("outlier_mean_k", o.outliers.mean_k, 0, 1000));
  o.outliers.stddev_mul = p.inRange("outlier_stddev_mul", o.outliers.stddev_mul, 0.01, 100.0);
  o.output = p.optional<std::string>("output", o.output);
  o.save_pcd = p.optional<bool>("save_pcd", o.save_pcd);
  o.joint_name = p.optional<std::string>("joint_name", recorded.joint_name);
  o.base_frame = p.optional<std::string>("base_frame", o.base_frame);
  o.rotor_frame = p.optional<std::string>("rotor_frame", o.rotor_frame);
  o.max_wait_s = p.inRange("max_wait_s", o.max_wait_s, 0.01, 600.0);
  o.publish_rate_hz = p.inRange("publish_rate_hz", o.publish_rate_hz, 0.0, 10.0);
  o.publish_max_points =
      static_cast<int>(p.inRange("publish_max_points", o.publish_max_points, 1000, 1e8));
  o.publish_tf = p.optional<bool>("publish_tf", o.publish_tf);
  o.shutdown_when_done = p.optional<bool>("shutdown_when_done", o.shutdown_when_done);
  o.idle_timeout_s = p.inRange("idle_timeout_s", o.idle_timeout_s, 0.0, 1e6);
  o.queue_size = static_cast<int>(p.inRange("queue_size", o.queue_size, 1, 10000));
  p.rejectUnknown();
  for (const std::string* frame : {&o.base_frame, &o.rotor_frame}) {
    if (frame->empty() || frame->front() == '/') {
      throw std::invalid_argument("frame ids must be non-empty and not start with '/': '" +
                                  *frame + "'");
    }
  }
  if (o.encoder.smoothing_window_s > o.encoder.history_s / 2) {
    throw std::invalid_argument("parameter 'encoder_smoothing_s' is longer than the history");
  }
  o.calibration = loadCalibrationSource(o.calibration_path);
  return o;
}

ScanSettings scanSettingsOf(const AccumulatorNodeOptions& o) {
  ScanSettings s;
  s.accumulator = o.accumulator;
  s.encoder = o.encoder;
  s.joint_name = o.joint_name;
  return s;
}

namespace {

std::string pcdPathFor(const std::string& ply_path) {
  std::filesystem::path p(ply_path);
  p.replace_extension(".pcd");
  return p.string();
}


}  // namespace

AccumulatorNode::AccumulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                 const AccumulatorNodeOptions& options)
    : options_(options),
      nh_(nh),
      track_(options.encoder),
      accumulator_(options.accumulator) {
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
    stat.add("fraction", a.fraction);
    stat.add("points", a.points);
    stat.add("frames in", c.frames_in);
    stat.add("frames placed", a.frames);
    stat.add("frames at a standstill (left out)", a.repeated_frames);
    stat.add("frames before the first encoder sample (left out)", c.before_encoder);
    stat.add("points at a standstill (left out)", a.repeated_points);
    stat.add("dropped: encoder stalled", c.encoder_stalled);
    stat.add("dropped: encoder gap", c.encoder_gap);
    stat.add("dropped: before the encoder history", c.too_old);
    stat.add("dropped: no tf", c.no_tf);
    stat.add("dropped: duplicates", c.duplicates);
    stat.add("dropped: bad clouds", c.bad_clouds);
    stat.add("out of order (placed)", c.out_of_order);
    stat.add("joint_states without the joint", c.joint_missing);
  });
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
  if (options_.publish_tf) {
    tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
    static_broadcaster_ = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
    static_broadcaster_->sendTransform(toTransformMsg(options_.calibration.rotor_T_camera,
                                                      options_.rotor_frame, topics::kCameraFrame,
                                                      ros::Time(0)));
  }
  cloud_pub_ = nh_.advertise<sensor_msgs::PointCloud2>(topics::kCloud, 1, /*latch=*/true);
  // What this scan was assembled with, latched, so that a bag of the raw topics can be
  // reconstructed offline the same way (reconstruct_bag, offline_reconstruct.launch).
  calibration_pub_ = nh_.advertise<std_msgs::String>(topics::kCalibration, 1, /*latch=*/true);
  settings_pub_ = nh_.advertise<std_msgs::String>(topics::kScanSettings, 1, /*latch=*/true);
  std_msgs::String text;
  text.data = calibrationToYaml(options_.calibration);
  calibration_pub_.publish(text);
  text.data = scanSettingsToYaml(scanSettingsOf(options_));
  settings_pub_.publish(text);
  progress_pub_ = nh_.advertise<ScanProgress>(topics::kScanProgress, 10);
  worker_ = std::thread([this] { workerLoop(); });
  points_sub_ = nh_.subscribe(topics::kFramePoints, static_cast<uint32_t>(options_.queue_size),
                              &AccumulatorNode::onPoints, this, ros::TransportHints().tcpNoDelay());
  joint_sub_ = nh_.subscribe(topics::kJointStates, 200, &AccumulatorNode::onJointState, this,
                             ros::TransportHints().tcpNoDelay());
  save_srv_ = private_nh.advertiseService(topics::kSaveCloud, &AccumulatorNode::onSave, this);
  timer_ = nh_.createWallTimer(ros::WallDuration(0.1), &AccumulatorNode::onTimer, this);
  std::ostringstream what;
  if (options_.accumulator.revolutions > 0) {
    what << options_.accumulator.revolutions << " revolution(s)";
  } else {
    what << "until stopped";
  }
  what << (options_.output.empty() ? ", not saved automatically" : ", saves to " + options_.output);
  ROS_INFO_STREAM("accumulator: " << points_sub_.getTopic() << " + " << joint_sub_.getTopic()
                                  << " -> " << cloud_pub_.getTopic() << " in "
                                  << options_.base_frame << "; " << what.str());
}

AccumulatorNode::~AccumulatorNode() {
  diagnostics_.reset();  // its tasks read what the rest of this destructor takes down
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
  std::string summary;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (options_.output.empty() || (saved_once_ && saved_points_ == accumulator_.size())) return;
    snapshot = accumulator_.snapshot();
    summary = summaryLocked();
  }
  ROS_WARN_STREAM("accumulator: stopped before the scan was complete; saving what it has: "
                  << summary);
  save(options_.output, snapshot);
}

AccumulatorNode::Counters AccumulatorNode::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

AccumulationProgress AccumulatorNode::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  AccumulationProgress p = accumulator_.progress();
  p.dropped_frames = counters_.dropped();
  return p;
}

void AccumulatorNode::onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
  const auto it = std::find(msg->name.begin(), msg->name.end(), options_.joint_name);
  if (it == msg->name.end() || msg->position.size() < msg->name.size()) {
    uint64_t held = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.joint_missing;
    }
    if (warn_joint_.due(&held)) {
      ROS_WARN_STREAM("accumulator: a message on " << joint_sub_.getTopic() << " has no position "
                      << "for joint '" << options_.joint_name << "'; set the joint_name parameter "
                      << "to the encoder's joint" << heldBack(held));
    }
    return;
  }
  const double reading = msg->position[static_cast<size_t>(it - msg->name.begin())];
  const double stamp = msg->header.stamp.toSec();
  bool added;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    added = track_.add(stamp, reading);
    if (added && !first_encoder_s_) first_encoder_s_ = track_.oldestStamp();
    last_joint_wall_ = ros::WallTime::now();
    processPending(last_joint_wall_);
  }
  if (added && tf_broadcaster_) {
    const double joint = reading - options_.calibration.encoder_offset_rad;
    tf_broadcaster_->sendTransform(
        toTransformMsg(rotationAboutZ(joint), options_.base_frame, options_.rotor_frame,
                       ros::Time(std::max(0.0, stamp - options_.encoder.latency_s))));
  }
}

void AccumulatorNode::onPoints(const sensor_msgs::PointCloud2::ConstPtr& cloud) {
  const ros::WallTime now = ros::WallTime::now();
  const double t = cloud->header.stamp.toSec();
  std::lock_guard<std::mutex> lock(mutex_);
  ++counters_.frames_in;
  if (finished_) {
    ++counters_.after_complete;
    return;
  }
  uint64_t held = 0;
  const bool duplicate =
      std::find(recent_stamps_.begin(), recent_stamps_.end(), t) != recent_stamps_.end() ||
      std::any_of(pending_.begin(), pending_.end(),
                  [t](const Pending& p) { return p.time_s == t; });
  if (duplicate) {
    ++counters_.duplicates;
    publishProgressLocked(cloud->header.stamp);
    if (warn_dup_.due(&held)) {
      ROS_WARN_STREAM("accumulator: dropped a frame on " << points_sub_.getTopic()
                      << " stamped " << cloud->header.stamp << " like one already taken "
                      << "(a duplicate, or a source that does not stamp its frames)"
                      << heldBack(held));
    }
    return;
  }
  if (!have_first_frame_) {
    have_first_frame_ = true;
    first_frame_wall_ = now;
    first_frame_s_ = t;
  }
  last_frame_wall_ = now;
  pending_.push_back({cloud, t, now});
  processPending(now);
}

void AccumulatorNode::processPending(const ros::WallTime& now) {
  uint64_t held = 0;
  while (!pending_.empty() && !finished_) {
    Pending& f = pending_.front();
    const bool expired = (now - f.arrival).toSec() > options_.max_wait_s;
    const EncoderTrack::Query q = track_.at(f.time_s);
    if (q.status == EncoderTrack::Status::kWait) {
      if (!expired) return;
      ++counters_.encoder_stalled;
      if (warn_stall_.due(&held)) {
        ROS_WARN_STREAM("accumulator: dropped a frame at "
                        << std::fixed << std::setprecision(3) << f.time_s
                        << " s: no encoder sample after it on " << joint_sub_.getTopic()
                        << " within max_wait_s " << options_.max_wait_s
                        << " s (newest: " << (track_.empty() ? -1.0 : track_.newestStamp())
                        << " s); the encoder has stalled or its clock is behind the camera's"
                        << heldBack(held));
      }
      publishProgressLocked(f.cloud->header.stamp);
      pending_.pop_front();
      continue;
    }
    if (q.status == EncoderTrack::Status::kTooOld && first_encoder_s_ &&
        f.time_s < *first_encoder_s_) {
      // The camera started before the encoder: such a frame has no angle, and the joint has not
      // turned yet. Left out, not lost.
      if (counters_.before_encoder++ == 0) {
        ROS_INFO_STREAM("accumulator: the frame(s) taken before the first encoder sample ("
                        << std::fixed << std::setprecision(3) << *first_encoder_s_
                        << " s) are left out: the camera started before the encoder");
      }
      publishProgressLocked(f.cloud->header.stamp);
      pending_.pop_front();
      continue;
    }
    if (q.status != EncoderTrack::Status::kOk) {
      const bool gap = q.status == EncoderTrack::Status::kGap;
      ++(gap ? counters_.encoder_gap : counters_.too_old);
      WarnThrottle& w = gap ? warn_gap_ : warn_old_;
      if (w.due(&held)) {
        ROS_WARN_STREAM("accumulator: dropped a frame at "
                        << std::fixed << std::setprecision(3) << f.time_s << " s: "
                        << (gap ? "the encoder samples around it are more than encoder_max_gap_s "
                                  "apart (the encoder stalled then)"
                                : "it is older than the encoder history kept (frames are late "
                                  "by many seconds?)")
                        << heldBack(held));
      }
      publishProgressLocked(f.cloud->header.stamp);
      pending_.pop_front();
      continue;
    }
    std::string tf_error;
    Rigid3 rotor_T_camera;
    try {
      rotor_T_camera = toRigid3(tf_buffer_.lookupTransform(
          options_.rotor_frame, f.cloud->header.frame_id, ros::Time(0)));
    } catch (const tf2::TransformException& e) {
      tf_error = e.what();
    }
    if (!tf_error.empty()) {
      if (!expired) return;
      ++counters_.no_tf;
      if (warn_tf_.due(&held)) {
        ROS_WARN_STREAM("accumulator: dropped a frame: no transform " << options_.rotor_frame
                        << " <- '" << f.cloud->header.frame_id << "' in tf within max_wait_s ("
                        << tf_error << "); publish_tf publishes it from the calibration, or a "
                        << "robot_state_publisher must" << heldBack(held));
      }
      publishProgressLocked(f.cloud->header.stamp);
      pending_.pop_front();
      continue;
    }
    std::vector<ScanPoint> points;
    try {
      points = fromPointCloud2(*f.cloud);
    } catch (const std::invalid_argument& e) {
      ++counters_.bad_clouds;
      if (warn_bad_.due(&held)) {
        ROS_WARN_STREAM("accumulator: dropped a cloud on " << points_sub_.getTopic() << ": "
                                                           << e.what() << heldBack(held));
      }
      publishProgressLocked(f.cloud->header.stamp);
      pending_.pop_front();
      continue;
    }
    if (f.time_s < newest_frame_s_) ++counters_.out_of_order;
    newest_frame_s_ = std::max(newest_frame_s_, f.time_s);
    const double joint = q.angle_rad - options_.calibration.encoder_offset_rad;
    accumulator_.addFrame(points, rotationAboutZ(joint) * rotor_T_camera, joint, q.travel_rad);
    recent_stamps_.push_back(f.time_s);
    if (recent_stamps_.size() > 256) recent_stamps_.pop_front();
    last_frame_s_ = f.time_s;
    const ros::Time stamp = f.cloud->header.stamp;
    pending_.pop_front();

    publishProgressLocked(stamp);
    AccumulationProgress a = accumulator_.progress();
    a.dropped_frames = counters_.dropped();
    if (options_.accumulator.revolutions > 0 && a.fraction >= next_progress_log_ && !a.complete) {
      ROS_INFO_STREAM("accumulator: " << progressSummary(a, options_.accumulator.revolutions));
      while (next_progress_log_ <= a.fraction) next_progress_log_ += 0.1;
    }
    if (a.complete) finishLocked("complete");
  }
}

void AccumulatorNode::publishProgressLocked(const ros::Time& stamp) {
  const AccumulationProgress& a = accumulator_.progress();
  auto msg = boost::make_shared<scanner::ScanProgress>();
  msg->header.stamp = stamp;
  msg->header.frame_id = options_.base_frame;
  msg->fraction = a.fraction;
  msg->turned_rad = a.turned_rad;
  msg->points = a.points;
  msg->frames = a.frames;
  msg->dropped_frames = counters_.dropped();
  msg->complete = a.complete;
  progress_pub_.publish(msg);
  progress_diag_->tick(stamp);
}

void AccumulatorNode::finishLocked(const std::string& why) {
  if (finished_) return;
  finished_ = true;
  ROS_INFO_STREAM("accumulator: scan " << why << ": " << summaryLocked());
  Job job{Job::kSave, options_.output, true, nullptr};
  enqueue(job);
}

std::string AccumulatorNode::summaryLocked() const {
  std::ostringstream s;
  AccumulationProgress p = accumulator_.progress();
  p.dropped_frames = counters_.dropped();
  s << progressSummary(p, options_.accumulator.revolutions);
  if (counters_.dropped() > 0) {
    s << " [dropped: " << counters_.encoder_stalled << " encoder stalled, " << counters_.encoder_gap
      << " encoder gap, " << counters_.too_old << " too old, " << counters_.no_tf << " no tf, "
      << counters_.duplicates << " duplicate, " << counters_.bad_clouds << " bad]";
  }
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
  if (!finished_ && have_first_frame_ && options_.idle_timeout_s > 0 &&
      (now - last_frame_wall_).toSec() > options_.idle_timeout_s && pending_.empty()) {
    ROS_WARN_STREAM("accumulator: no frame for " << options_.idle_timeout_s
                    << " s (idle_timeout_s); the scan ends incomplete");
    finishLocked("ended");
  }
  if (options_.publish_rate_hz > 0 && !publish_queued_ &&
      accumulator_.size() != published_points_) {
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
    ros::Time stamp;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      snapshot = accumulator_.snapshot();
      stamp = ros::Time(std::max(0.0, last_frame_s_));
      if (job.kind == Job::kPublish) {
        publish_queued_ = false;
        published_points_ = snapshot.size;
      }
    }
    if (job.kind == Job::kPublish) {
      publishCloud(snapshot, stamp);
      continue;
    }
    SaveCloud::Response reply;
    if (job.path.empty()) {
      reply.success = false;
      reply.message = "no output path: the cloud is not saved (set the 'output' parameter)";
      ROS_WARN_STREAM("accumulator: " << reply.message);
    } else {
      reply = save(job.path, snapshot);
    }
    if (reply.success && job.path == options_.output) {
      std::lock_guard<std::mutex> lock(mutex_);
      saved_points_ = snapshot.size;
      saved_once_ = true;
    }
    if (job.reply) job.reply->set_value(reply);
    if (job.final) {
      publishCloud(snapshot, stamp);
      if (options_.shutdown_when_done) {
        ROS_INFO_STREAM("accumulator: done; shutting down (shutdown_when_done)");
        ros::requestShutdown();
      }
    }
  }
}

void AccumulatorNode::publishCloud(const BlockCloud::Snapshot& snapshot, const ros::Time& stamp) {
  std_msgs::Header header;
  header.frame_id = options_.base_frame;
  header.stamp = stamp;
  const size_t max = static_cast<size_t>(options_.publish_max_points);
  const size_t stride = snapshot.size > max ? (snapshot.size + max - 1) / max : 1;
  cloud_pub_.publish(boost::make_shared<sensor_msgs::PointCloud2>(
      toPointCloud2(snapshot, header, stride)));
}

SaveCloud::Response AccumulatorNode::save(const std::string& path,
                                          const BlockCloud::Snapshot& snapshot) {
  SaveCloud::Response reply;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    std::vector<ScanPoint> points = snapshot.flatten();
    size_t removed = 0;
    if (options_.outliers.mean_k > 0) {
      points = removeStatisticalOutliers(points, options_.outliers, &removed);
    }
    savePly(path, points);
    std::string also;
    if (options_.save_pcd) {
      savePcd(pcdPathFor(path), points);
      also = " and " + pcdPathFor(path);
    }
    std::ostringstream m;
    m << "saved " << points.size() << " points to " << path << also;
    if (options_.outliers.mean_k > 0) m << " (" << removed << " statistical outliers removed)";
    m << " in " << std::fixed << std::setprecision(2)
      << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s";
    reply.success = true;
    reply.points = points.size();
    reply.message = m.str();
    ROS_INFO_STREAM("accumulator: " << reply.message);
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.saves;
  } catch (const std::exception& e) {
    reply.success = false;
    reply.message = std::string("could not save the cloud: ") + e.what();
    ROS_ERROR_STREAM("accumulator: " << reply.message);
  }
  return reply;
}

}  // namespace scanner
