#include "scanner/ros/sim_node.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <random>
#include <sys/stat.h>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <nav_msgs/Odometry.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/JointState.h>

#include "scanner/FrameTruth.h"
#include "scanner/LaserState.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"
#include "scanner/sim/navigation_model.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/trajectory.h"
#include "scanner/sim/sim_device.h"
#include <std_msgs/UInt8MultiArray.h>

namespace scanner {
namespace {

constexpr double kStartTime_s = 1.0;  // simulated time starts here; ROS takes 0 as "unset"
// At the scan's end, how long the device nodes are given to leave the device safe.
constexpr double kDeviceLeaveWait_s = 3.0;

void makeDirectory(const std::string& dir) {
  if (dir.empty()) return;
  std::string partial;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      if (!partial.empty()) ::mkdir(partial.c_str(), 0755);
    }
    if (i < dir.size()) partial += dir[i];
  }
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    throw std::invalid_argument("cannot create the folder '" + dir + "'; check the path");
  }
}

}  // namespace

SimNodeOptions readSimNodeOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  SimNodeOptions o;
  o.scene_path = p.required<std::string>("scene");
  o.rig_path = p.required<std::string>("rig");
  o.encoding = p.optional<std::string>("encoding", o.encoding);
  sim::pixelFormatFromName(o.encoding);  // throws, listing the supported encodings
  o.trigger_mode = p.optional<std::string>("trigger_mode", o.trigger_mode);
  if (o.trigger_mode != "internal" && o.trigger_mode != "external" &&
      o.trigger_mode != "firmware") {
    throw std::invalid_argument("parameter 'trigger_mode' is '" + o.trigger_mode +
                                "'; use internal (the simulator triggers itself), external "
                                "(it waits for " + std::string(topics::kTriggerEvents) +
                                ") or firmware (trigger_sync, laser_controller and joint_driver "
                                "drive the simulated microcontroller)");
  }
  o.frame_rate_hz = p.inRange("frame_rate_hz", o.frame_rate_hz, 0.1, 200.0);
  o.speed_deg_s = p.inRange("speed_deg_s", o.speed_deg_s, -360.0, 360.0);
  o.start_angle_deg = p.inRange("start_angle_deg", o.start_angle_deg, -360.0, 360.0);
  o.revolutions = p.inRange("revolutions", o.revolutions, 0.0, 1000.0);
  if (o.revolutions > 0 && o.speed_deg_s == 0.0) {
    throw std::invalid_argument("parameter 'speed_deg_s' is 0 but 'revolutions' is " +
                                std::to_string(o.revolutions) + "; the joint would never finish");
  }
  o.start_delay_s = p.inRange("start_delay_s", o.start_delay_s, 0.0, 3600.0);
  o.clock_step_s = p.inRange("clock_step_s", o.clock_step_s, 1e-5, 0.01);
  o.max_real_time_factor = p.inRange("max_real_time_factor", o.max_real_time_factor, 0.0, 1000.0);
  o.image_latency_s = p.inRange("image_latency_s", o.image_latency_s, 0.0, 1.0);
  o.noise = p.optional<bool>("noise", o.noise);
  o.seed = p.integer("seed", o.seed, 0, 2147483647);
  o.truth_dir = p.optional<std::string>("truth_dir", o.truth_dir);
  o.frames_dir = p.optional<std::string>("frames_dir", o.frames_dir);
  o.shutdown_when_done = p.optional<bool>("shutdown_when_done", o.shutdown_when_done);
  o.lasers = p.optional<bool>("lasers", o.lasers);
  o.camera_frame = p.optional<std::string>("camera_frame", o.camera_frame);
  o.device_clock_offset_s = p.inRange("device_clock_offset_s", o.device_clock_offset_s, 0.0, 1e6);
  o.device_clock_drift_ppm =
      p.inRange("device_clock_drift_ppm", o.device_clock_drift_ppm, -1000.0, 1000.0);
  o.link_latency_s = p.inRange("link_latency_s", o.link_latency_s, 0.0, 0.5);
  o.link_jitter_s = p.inRange("link_jitter_s", o.link_jitter_s, 0.0, 0.5);
  o.min_frame_wall_s = p.inRange("min_frame_wall_s", o.min_frame_wall_s, 0.0, 600.0);
  o.exit_when_done = p.optional<bool>(kExitWhenDoneParam, o.exit_when_done);
  o.trajectory_path = p.optional<std::string>("trajectory", o.trajectory_path);
  o.navigation_path = p.optional<std::string>("navigation", o.navigation_path);
  o.base_pose = p.optional<std::string>("base_pose", o.base_pose);
  o.odom_frame = p.optional<std::string>("odom_frame", o.odom_frame);
  o.vehicle_frame = p.optional<std::string>("vehicle_frame", o.vehicle_frame);
  o.sweep_deg = p.inRange("sweep_deg", o.sweep_deg, 0.0, 360.0);
  o.wait_for_stages = p.optional<std::vector<std::string>>("wait_for_stages", o.wait_for_stages);
  if (!o.wait_for_stages.empty() && o.trigger_mode != "internal") {
    throw std::invalid_argument("parameter 'wait_for_stages' is for trigger_mode internal; in "
                                "firmware mode trigger_sync waits for the stages");
  }
  for (const auto& [name, frame] : {std::pair<const char*, const std::string*>{"camera_frame",
                                                                                &o.camera_frame},
                                    {"odom_frame", &o.odom_frame},
                                    {"vehicle_frame", &o.vehicle_frame}}) {
    if (frame->empty() || (*frame)[0] == '/') {
      throw std::invalid_argument("parameter '" + std::string(name) +
                                  "' must be a frame id without a leading /");
    }
  }
  if (!o.base_pose.empty()) {
    if (!o.trajectory_path.empty()) {
      throw std::invalid_argument("parameters 'base_pose' and 'trajectory' are both set; a "
                                  "mobile scan's base moves along its trajectory: leave "
                                  "base_pose out");
    }
    o.scene_T_base = o.base_pose.front() == '{' ? parseMount(o.base_pose, "parameter base_pose")
                                                : loadMount(o.base_pose);
  }
  if (!o.trajectory_path.empty()) {
    if (o.trigger_mode != "internal") {
      throw std::invalid_argument("parameter 'trajectory' is set with trigger_mode '" +
                                  o.trigger_mode + "'; a moving base is simulated with "
                                  "trigger_mode internal");
    }
    if (o.revolutions != 0.0) {
      throw std::invalid_argument("parameters 'trajectory' and 'revolutions' " +
                                  std::to_string(o.revolutions) + " are both set; a mobile scan "
                                  "lasts as long as its trajectory: set revolutions 0");
    }
  } else if (!o.navigation_path.empty()) {
    throw std::invalid_argument("parameter 'navigation' is set without 'trajectory'; the "
                                "navigation reports a moving base: give its trajectory file");
  }
  if (o.sweep_deg > 0 && o.speed_deg_s == 0.0) {
    throw std::invalid_argument("parameter 'sweep_deg' is set with speed_deg_s 0; give the "
                                "sweep's speed");
  }
  p.rejectUnknown();
  return o;
}

SimNode::SimNode(ros::NodeHandle nh, ros::NodeHandle private_nh, const SimNodeOptions& options)
    : options_(options), nh_(nh), it_(nh) {
  const sim::Scene scene = sim::loadScene(options_.scene_path);
  const sim::RigConfig rig = sim::loadRig(options_.rig_path);
  truth_ = sim::trueCalibration(rig, scene.medium);
  renderer_ = std::make_unique<sim::Renderer>(scene, rig);
  format_ = sim::pixelFormatFromName(options_.encoding);

  const double start = kStartTime_s + options_.start_delay_s;
  t_end_ = options_.revolutions > 0
               ? start + options_.revolutions * 360.0 / std::abs(options_.speed_deg_s)
               : std::numeric_limits<double>::infinity();
  if (!options_.trajectory_path.empty()) {
    trajectory_ = std::make_unique<sim::Trajectory>(sim::loadTrajectory(options_.trajectory_path));
    const sim::NavigationErrors errors = options_.navigation_path.empty()
                                             ? sim::NavigationErrors{}
                                             : sim::loadNavigationErrors(options_.navigation_path);
    navigation_ = sim::navigationSamples(*trajectory_, errors);
    navigation_latency_s_ = errors.latency_s;
    navigation_time_offset_s_ = errors.time_offset_s;
    navigation_faults_ = errors.faults;
    t_end_ = start + trajectory_->durationS();
  }

  if (!options_.truth_dir.empty()) {
    makeDirectory(options_.truth_dir);
    saveCalibration(truth_, options_.truth_dir + "/calibration.yaml");
    truth_csv_.open(options_.truth_dir + "/frames.csv");
    if (!truth_csv_) {
      throw std::invalid_argument("cannot write " + options_.truth_dir + "/frames.csv");
    }
    truth_csv_ << "sequence,exposure_start_s,exposure_s,joint_angle_rad,encoder_angle_rad,"
                  "lasers_on,x,y,z,qx,qy,qz,qw\n";
    truth_csv_ << std::setprecision(12);
    if (trajectory_) {
      vehicle_truth_csv_.open(options_.truth_dir + "/vehicle_truth.csv");
      if (!vehicle_truth_csv_) {
        throw std::invalid_argument("cannot write " + options_.truth_dir + "/vehicle_truth.csv");
      }
      vehicle_truth_csv_ << "# the vehicle's true pose (odom_T_vehicle) at each navigation sample\n"
                         << poseFileHeader() << "\n";
      base_truth_csv_.open(options_.truth_dir + "/base_truth.csv");
      if (!base_truth_csv_) {
        throw std::invalid_argument("cannot write " + options_.truth_dir + "/base_truth.csv");
      }
      base_truth_csv_ << "# the scanner base's true pose (odom_T_scanner_base) at the middle of "
                         "each frame's exposure\n"
                      << poseFileHeader() << "\n";
      std::ofstream mount(options_.truth_dir + "/mount_truth.yaml");
      // A mount file (core/vehicle_mount.h), as the pipeline's is.
      const Rigid3 m = trajectory_->trueMount();
      const Vector3 rpy = rpyDegOf(m.linear());
      mount << std::setprecision(15) << "# vehicle_T_scanner_base as the scanner truly stands\n"
            << "translation_m: [" << m.translation().x() << ", " << m.translation().y() << ", "
            << m.translation().z() << "]\nrpy_deg: [" << rpy.x() << ", " << rpy.y() << ", "
            << rpy.z() << "]\n";
    }
  }
  makeDirectory(options_.frames_dir);

  image_pub_ = it_.advertise(topics::kImage, 4);
  info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>(topics::kCameraInfo, 4);
  // In firmware mode joint_driver publishes the encoder, and trigger_sync the trigger events.
  if (options_.trigger_mode != "firmware") {
    joint_pub_ = nh_.advertise<sensor_msgs::JointState>(topics::kJointStates, 100);
  }
  laser_pub_ = nh_.advertise<LaserState>(topics::kLaserState, 10);
  truth_pub_ = nh_.advertise<FrameTruth>(topics::kFrameTruth, 10);
  clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  if (trajectory_) {
    nav_pub_ = nh_.advertise<nav_msgs::Odometry>(topics::kNavOdometry, 200);
    nav_truth_pub_ = nh_.advertise<nav_msgs::Odometry>(topics::kNavTruth, 200);
    tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
    // The scan ends with the trajectory: this stage announces it, once the chain has had the
    // last frames, and holds its process until then.
    ProcessStop::hold(this);
    end_watch_ = std::make_unique<ScanEndWatch>(nh_, "scanner_sim");
  }
  if (options_.trigger_mode == "external") {
    trigger_sub_ = nh_.subscribe(topics::kTriggerEvents, 100, &SimNode::onTrigger, this);
  } else if (options_.trigger_mode == "firmware") {
    startDevice();
    ProcessStop::hold(this);
    end_watch_ = std::make_unique<ScanEndWatch>(nh_, "scanner_sim", [this](const ScanEnd&) {
      end_heard_ = ros::WallTime::now();
      end_seen_ = true;
      // Stopping: no frame is wanted any more. The one being rendered is given up, so that the
      // firmware answers the device nodes leaving it safe at once, not after a slow frame.
      if (options_.exit_when_done) give_up_frames_ = true;
    });
    leave_timer_ = nh_.createWallTimer(ros::WallDuration(0.05), &SimNode::onLeaveTimer, this);
  } else {
    trigger_pub_ = nh_.advertise<TriggerEvent>(topics::kTriggerEvents, 100);
  }
  if (trajectory_) {
    ROS_INFO_STREAM("scanner_sim: " << options_.scene_path << " with " << options_.rig_path
                                    << ", the base moving along " << options_.trajectory_path
                                    << " for " << trajectory_->durationS() << " s, navigation "
                                    << (options_.navigation_path.empty() ? "without errors"
                                                                         : options_.navigation_path)
                                    << "; joint at " << options_.start_angle_deg << " deg"
                                    << (options_.sweep_deg > 0 ? " sweeping " +
                                                                     std::to_string(options_.sweep_deg) +
                                                                     " deg"
                                                               : std::string()));
  } else {
    ROS_INFO_STREAM("scanner_sim: " << options_.scene_path << " with " << options_.rig_path << ", "
                                    << options_.trigger_mode << " trigger, "
                                    << options_.revolutions << " revolution(s) at "
                                    << options_.speed_deg_s << " deg/s");
  }
  if (!options_.wait_for_stages.empty()) {
    stages_ = std::make_unique<StageReadyWait>(nh_, options_.wait_for_stages);
  }
  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, "simulator");
  // Frames are stamped when they arrive, as a camera driver stamps them; rendering is slower than
  // the simulated frame rate on a small machine, so only a stall is worth a warning.
  image_diag_ = &diagnostics_->addStream(topics::kImage, 0.5, 1e9, 1.0);
  diagnostics_->add("simulation", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, done_ ? "done" : "running");
    stat.add("trigger mode", options_.trigger_mode);
    stat.add("frames rendered", frames_.load());
    stat.add("simulated time (s)", ros::Time::now().toSec());
  });
  thread_ = std::thread(&SimNode::loop, this);
}

SimNode::~SimNode() {
  leave_timer_.stop();
  end_watch_.reset();
  ProcessStop::drop(this);
  give_up_frames_ = true;
  // Interrupted (Ctrl-C reaches every node at once): the device nodes are leaving the device
  // safe as the simulator goes, so its firmware answers them a little longer.
  const ros::WallTime leave_by = ros::WallTime::now() + ros::WallDuration(1.5);
  while (device_ && ros::ok() && ros::WallTime::now() < leave_by &&
         std::any_of(link_pubs_.begin(), link_pubs_.end(),
                     [](const ros::Publisher& p) { return p.getNumSubscribers() > 0; })) {
    ros::WallDuration(0.02).sleep();
  }
  // The clock thread ticks the diagnostics' stream monitor: it stops first.
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  diagnostics_.reset();
}

double SimNode::jointAngleAt(double t) const {
  const double start = kStartTime_s + options_.start_delay_s;
  const double moving = std::clamp(t, start, t_end_) - start;
  if (options_.sweep_deg > 0) {
    // A triangle wave: out to start + sweep_deg and back, at speed_deg_s.
    const double travelled = std::abs(options_.speed_deg_s) * moving;
    const double phase = std::fmod(travelled, 2.0 * options_.sweep_deg);
    const double from_start = phase <= options_.sweep_deg ? phase : 2.0 * options_.sweep_deg - phase;
    return degToRad(options_.start_angle_deg +
                    (options_.speed_deg_s < 0 ? -from_start : from_start));
  }
  return degToRad(options_.start_angle_deg + options_.speed_deg_s * moving);
}

void SimNode::publishNavigation(double t) {
  const double start = kStartTime_s + options_.start_delay_s;
  auto toOdometry = [this](double stamp, const Rigid3& odom_T_vehicle, const Vector3& velocity) {
    nav_msgs::Odometry odom;
    odom.header.stamp = ros::Time(stamp);
    odom.header.frame_id = options_.odom_frame;
    odom.child_frame_id = options_.vehicle_frame;
    const geometry_msgs::TransformStamped tf =
        toTransformMsg(odom_T_vehicle, options_.odom_frame, options_.vehicle_frame, ros::Time(stamp));
    odom.pose.pose.position.x = tf.transform.translation.x;
    odom.pose.pose.position.y = tf.transform.translation.y;
    odom.pose.pose.position.z = tf.transform.translation.z;
    odom.pose.pose.orientation = tf.transform.rotation;
    // REP 105: the twist in the child frame.
    const Vector3 v = odom_T_vehicle.linear().transpose() * velocity;
    odom.twist.twist.linear.x = v.x();
    odom.twist.twist.linear.y = v.y();
    odom.twist.twist.linear.z = v.z();
    return std::make_pair(odom, tf);
  };
  // The truth at its own time; the estimate once its latency has passed.
  while (next_truth_ < navigation_.size() && start + navigation_[next_truth_].t_s <= t) {
    const double ts = navigation_[next_truth_].t_s;
    const Rigid3 truth = trajectory_->odomTVehicle(ts);
    const double dt = 1e-3;
    const Vector3 velocity =
        (trajectory_->odomTVehicle(ts + dt).translation() - truth.translation()) / dt;
    nav_truth_pub_.publish(toOdometry(start + ts, truth, velocity).first);
    if (vehicle_truth_csv_.is_open()) vehicle_truth_csv_ << poseFileRow({start + ts, truth});
    ++next_truth_;
  }
  while (next_navigation_ < navigation_.size() &&
         start + navigation_[next_navigation_].t_s + navigation_latency_s_ <= t) {
    const sim::NavigationSample& n = navigation_[next_navigation_++];
    const auto& faults = navigation_faults_;
    if (!faults.published(n.t_s)) continue;
    Rigid3 pose = n.odom_T_vehicle;
    if (faults.jump_at_s >= 0 && n.t_s >= faults.jump_at_s) pose.translation() += faults.jump_m;
    double stamp = start + n.t_s + navigation_time_offset_s_;
    if (faults.backwards_at_s >= 0 && n.t_s >= faults.backwards_at_s && !stepped_back_) {
      stamp -= faults.backwards_by_s;  // one sample from a clock that stepped back
      stepped_back_ = true;
    }
    const auto [odom, tf] = toOdometry(stamp, pose, n.velocity_m_s);
    nav_pub_.publish(odom);
    tf_broadcaster_->sendTransform(tf);
  }
}

void SimNode::finishMobile() {
  if (vehicle_truth_csv_.is_open()) vehicle_truth_csv_.flush();
  std::ostringstream why;
  why << "the trajectory ended after " << trajectory_->durationS() << " s; " << frames_.load()
      << " frames rendered";
  ROS_INFO_STREAM("scanner_sim: " << why.str());
  end_watch_->announce(true, why.str());
  ProcessStop::letGo(this);
}

void SimNode::onTrigger(const TriggerEvent::ConstPtr& trigger) {
  // note: called from the spinner's threads; the clock thread drains the queue.
  std::lock_guard<std::mutex> lock(trigger_mutex_);
  triggers_.push_back(trigger);
}

void SimNode::startDevice() {
  sim::SimDeviceOptions d;
  d.time_origin_s = kStartTime_s;
  d.clock_offset_s = options_.device_clock_offset_s;
  d.clock_drift_ppm = options_.device_clock_drift_ppm;
  d.link_latency_s = options_.link_latency_s;
  d.link_jitter_s = options_.link_jitter_s;
  d.start_angle_rad = degToRad(options_.start_angle_deg);
  d.encoder_noise = options_.noise;
  d.seed = static_cast<uint32_t>(options_.seed);
  device_ = std::make_unique<sim::SimDevice>(renderer_->rig(), d);
  for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
    link_pubs_.push_back(nh_.advertise<std_msgs::UInt8MultiArray>(
        topics::simDeviceTopic(ch, false), 1000));
    link_subs_.push_back(nh_.subscribe<std_msgs::UInt8MultiArray>(
        topics::simDeviceTopic(ch, true), 1000,
        [this, ch](const std_msgs::UInt8MultiArray::ConstPtr& msg) {
          // note: the spinner's threads; the clock thread drains the queue.
          std::lock_guard<std::mutex> lock(link_mutex_);
          link_in_.emplace_back(ch, msg->data);
        }, ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  }
}

void SimNode::stepDevice(double t) {
  std::deque<std::pair<uint8_t, std::vector<uint8_t>>> in;
  {
    std::lock_guard<std::mutex> lock(link_mutex_);
    in.swap(link_in_);
  }
  for (const auto& chunk : in) device_->fromHost(chunk.first, chunk.second, t);
  for (const sim::SimExposure& e : device_->advanceTo(t)) exposures_.push_back(e);
  for (const sim::SimBytes& b : device_->toHost(t)) {
    std_msgs::UInt8MultiArray msg;
    msg.data = b.data;
    link_pubs_[b.channel].publish(msg);
  }
  const auto& rig = renderer_->rig();
  while (!exposures_.empty() &&
         exposures_.front().start_s + exposures_.front().exposure_s + options_.image_latency_s <= t) {
    const sim::SimExposure e = exposures_.front();
    exposures_.pop_front();
    // Bit i of the mask lights every laser of output i.
    const sim::LitLasers lit = sim::litLasers(e, rig);
    renderAndPublish(e.sequence, e.start_s, e.exposure_s, lit.laser_ids, lit.power_percent);
  }
}

void SimNode::onLeaveTimer(const ros::WallTimerEvent& event) {
  if (!end_seen_) return;
  const bool linked = std::any_of(link_pubs_.begin(), link_pubs_.end(),
                                  [](const ros::Publisher& p) { return p.getNumSubscribers() > 0; });
  if (linked && (event.current_real - end_heard_).toSec() < kDeviceLeaveWait_s) return;
  leave_timer_.stop();
  ProcessStop::letGo(this);
}

void SimNode::publishEncoder(double t) {
  // The seed is fixed per sample time so a run is repeatable.
  std::mt19937_64 rng(static_cast<uint64_t>(options_.seed) * 1000003u +
                      static_cast<uint64_t>(std::llround(t * 1e6)));
  std::normal_distribution<double> gaussian;
  const auto& encoder = renderer_->rig().encoder;
  sensor_msgs::JointState js;
  js.header.stamp = ros::Time(t);
  js.name = {topics::kJointName};
  js.position = {sim::encoderReading(encoder, jointAngleAt(t - encoder.latency_s),
                                     options_.noise ? gaussian(rng) : 0.0)};
  const bool moving = t >= kStartTime_s + options_.start_delay_s && t <= t_end_;
  js.velocity = {moving ? degToRad(options_.speed_deg_s) : 0.0};
  joint_pub_.publish(js);
}

void SimNode::renderAndPublish(uint64_t sequence, double exposure_start, double exposure_s,
                               const std::vector<int>& lasers,
                               const std::vector<double>& power_percent) {
  const double mid = exposure_start + 0.5 * exposure_s;
  sim::FrameSpec frame;
  frame.joint_angle_rad = device_ ? device_->jointAngleAt(mid) : jointAngleAt(mid);
  frame.lasers_on = lasers;
  frame.power_percent = power_percent;
  frame.exposure_us = exposure_s * 1e6;
  frame.cancel = &give_up_frames_;
  frame.scene_T_base = trajectory_ ? trajectory_->odomTScannerBase(
                                         mid - (kStartTime_s + options_.start_delay_s))
                                   : options_.scene_T_base;
  const auto started = std::chrono::steady_clock::now();
  const cv::Mat image =
      renderer_->render(frame, format_, static_cast<uint64_t>(options_.seed) * 7919u + sequence,
                        options_.noise);
  const auto due = started + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(options_.min_frame_wall_s));
  while (!give_up_frames_ && std::chrono::steady_clock::now() < due) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (image.empty() || give_up_frames_) return;  // the scan is over: the frame is given up

  // A camera driver stamps the frame when it arrives, not when it was exposed.
  std_msgs::Header header;
  header.stamp = ros::Time(exposure_start + exposure_s + options_.image_latency_s);
  header.frame_id = options_.camera_frame;
  header.seq = static_cast<uint32_t>(sequence);
  image_pub_.publish(cv_bridge::CvImage(header, options_.encoding, image).toImageMsg());
  image_diag_->tick(header.stamp);
  info_pub_.publish(toCameraInfo(truth_.camera, options_.camera_frame, header.stamp));

  LaserState state;
  state.header.stamp = ros::Time(exposure_start);
  state.sequence = sequence;
  for (const Laser& l : truth_.lasers) {
    state.laser_ids.push_back(l.id);
    const bool on = std::find(lasers.begin(), lasers.end(), l.id) != lasers.end();
    state.on.push_back(on);
    const auto at = std::find(lasers.begin(), lasers.end(), l.id);
    state.power_percent.push_back(
        !on ? 0.0f
            : power_percent.empty() ? 100.0f
                                    : static_cast<float>(power_percent[at - lasers.begin()]));
  }
  laser_pub_.publish(state);

  const auto& encoder = renderer_->rig().encoder;
  FrameTruth truth;
  truth.header.stamp = ros::Time(exposure_start);
  truth.sequence = sequence;
  truth.joint_angle_rad = frame.joint_angle_rad;
  truth.encoder_angle_rad = sim::encoderReading(
      encoder, device_ ? device_->jointAngleAt(mid - encoder.latency_s)
                       : jointAngleAt(mid - encoder.latency_s),
      0);
  truth.laser_ids_on = lasers;
  truth_pub_.publish(truth);

  if (truth_csv_.is_open()) {
    truth_csv_ << sequence << "," << exposure_start << "," << exposure_s << ","
               << frame.joint_angle_rad << "," << truth.encoder_angle_rad << ",";
    for (size_t i = 0; i < lasers.size(); ++i) truth_csv_ << (i ? ";" : "") << lasers[i];
    const Eigen::Quaterniond q(frame.scene_T_base.linear());
    const Vector3& p = frame.scene_T_base.translation();
    truth_csv_ << "," << p.x() << "," << p.y() << "," << p.z() << "," << q.x() << "," << q.y()
               << "," << q.z() << "," << q.w() << "\n";
    if (base_truth_csv_.is_open()) {
      base_truth_csv_ << poseFileRow({mid, frame.scene_T_base});
      base_truth_csv_.flush();
    }
    truth_csv_.flush();  // an interrupted run keeps every frame it rendered
  }
  if (!options_.frames_dir.empty()) {
    std::ostringstream name;
    name << options_.frames_dir << "/frame_" << std::setw(6) << std::setfill('0') << sequence
         << ".png";
    if (!cv::imwrite(name.str(), image)) ROS_WARN_STREAM("scanner_sim: cannot write " << name.str());
  }
  ++frames_;
  last_render_wall_ = std::chrono::steady_clock::now();
}

void SimNode::loop() {
  using WallClock = std::chrono::steady_clock;
  const auto& rig = renderer_->rig();
  const double exposure_s = rig.sensor.exposure_us * 1e-6;
  const double encoder_period = 1.0 / rig.encoder.rate_hz;
  const double frame_period = 1.0 / options_.frame_rate_hz;
  const double first_frame = kStartTime_s + options_.start_delay_s;
  std::vector<int> laser_ids;
  for (const auto& l : rig.lasers) laser_ids.push_back(l.laser.id);

  double t = kStartTime_s;
  double next_encoder = t;
  uint64_t next_frame = 0;
  auto wall_ref = WallClock::now();
  double sim_ref = t;
  bool waited_logged = false;
  while (ros::ok() && !stop_ && stages_ && !stages_->missing().empty()) {
    // Time stands still until the chain is connected.
    rosgraph_msgs::Clock clock;
    clock.clock = ros::Time(t);
    clock_pub_.publish(clock);
    if (!waited_logged && WallClock::now() - wall_ref > std::chrono::seconds(10)) {
      waited_logged = true;
      std::string missing;
      for (const std::string& m : stages_->missing()) missing += (missing.empty() ? "" : ", ") + m;
      ROS_INFO_STREAM("scanner_sim: waiting for the stages " << missing << " to be connected");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  wall_ref = WallClock::now();
  while (ros::ok() && !stop_) {
    t += options_.clock_step_s;
    rosgraph_msgs::Clock clock;
    clock.clock = ros::Time(t);
    clock_pub_.publish(clock);
    while (!device_ && next_encoder <= t) {
      publishEncoder(next_encoder);
      next_encoder += encoder_period;
    }
    if (trajectory_) publishNavigation(t);

    if (device_) {
      stepDevice(t);
    } else if (options_.trigger_mode == "internal") {
      const double start = first_frame + next_frame * frame_period;
      // A mobile scan's last frame ends with the trajectory, which the navigation covers.
      const double last_start = trajectory_ ? t_end_ - exposure_s : t_end_;
      if (start <= last_start && start + exposure_s + options_.image_latency_s <= t) {
        // The cross-line schedule: one laser per frame, in turn (none for calibration images).
        const std::vector<int> lasers =
            options_.lasers ? std::vector<int>{laser_ids[next_frame % laser_ids.size()]}
                            : std::vector<int>{};
        TriggerEvent trigger;
        trigger.header.stamp = ros::Time(start);
        trigger.sequence = next_frame;
        trigger.exposure_s = exposure_s;
        trigger.laser_ids = lasers;
        trigger_pub_.publish(trigger);
        renderAndPublish(next_frame, start, exposure_s, lasers);
        ++next_frame;
      }
    } else {
      std::deque<TriggerEvent::ConstPtr> ready;
      {
        std::lock_guard<std::mutex> lock(trigger_mutex_);
        while (!triggers_.empty() && triggers_.front()->header.stamp.toSec() +
                                             triggers_.front()->exposure_s <= t) {
          ready.push_back(triggers_.front());
          triggers_.pop_front();
        }
      }
      for (const auto& trig : ready) {
        renderAndPublish(trig->sequence, trig->header.stamp.toSec(), trig->exposure_s,
                         trig->laser_ids);
      }
    }

    if (trajectory_ && !done_ && t > t_end_ + 0.5 && next_navigation_ == navigation_.size() &&
        WallClock::now() - last_render_wall_ > std::chrono::seconds(2)) {
      // The chain has had two seconds of wall time for the last frames, and the navigation
      // has all come.
      done_ = true;
      finishMobile();
      if (options_.shutdown_when_done) ros::requestShutdown();
    } else if (!trajectory_ && !device_ && !done_ && t > t_end_ + 0.5) {
      done_ = true;
      ROS_INFO_STREAM("scanner_sim: joint finished " << options_.revolutions
                                                     << " revolution(s); rendered " << frames_
                                                     << " frames");
      if (options_.shutdown_when_done) ros::requestShutdown();
    }

    if (options_.max_real_time_factor > 0) {
      // Never run ahead of real time times the factor; after a slow render, start afresh
      // rather than rush to catch up.
      const auto due = wall_ref + std::chrono::duration_cast<WallClock::duration>(
                                      std::chrono::duration<double>(
                                          (t - sim_ref) / options_.max_real_time_factor));
      const auto now = WallClock::now();
      if (due > now) {
        std::this_thread::sleep_until(due);
      } else if (now - due > std::chrono::milliseconds(50)) {
        wall_ref = now;
        sim_ref = t;
      }
    }
  }
}

}  // namespace scanner
