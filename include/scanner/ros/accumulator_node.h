// accumulator as a ROS node (and nodelet): per-frame clouds (camera_optical) and the encoder's
// joint states in, the 360-degree cloud in scanner_base out, live and in files
// (include/scanner/core/scan_accumulator.h, encoder_track.h).
//
// Each frame is placed with the joint angle at the middle of its exposure, interpolated between
// encoder samples, by the rules of core/frame_placement.h (which the offline reconstruction
// follows too): a frame whose moment lies after the newest sample waits for more, and is dropped
// and counted when the encoder stalls. scanner_base -> scanner_rotor is the joint angle
// (encoder minus the calibration's offset); scanner_rotor -> camera_optical is looked up in tf2,
// where this node publishes it from the calibration (publish_tf), together with the joint's
// transform at every encoder sample, for rviz.
//
// Topics (relative, include/scanner/ros/topics.h): subscribes frame_points and joint_states;
// publishes scan_cloud (latched, at most publish_rate_hz), scan_progress and tf; service
// save_cloud. The cloud is saved (binary PLY and PCD) when the requested revolutions are done, on
// the service, and when the node shuts down or is interrupted: a scan stopped half way keeps the
// half it has. Once the final save is done, it announces the scan's end (scan_end.h: every node
// started with exit_when_done then stops); an end another node announces ends the scan here too,
// with a final save, and its process waits for that save.
//
// Threading: frame, joint-state, timer and service callbacks may run concurrently; mutex_ guards
// the track, the queue of waiting frames, the accumulator and the counters. Conversions for
// publishing and every save run on the worker thread, from a snapshot of the cloud, so the
// incoming stream never waits for them.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <ros/ros.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include "scanner/SaveCloud.h"
#include "scanner/core/calibration.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/frame_placement.h"
#include "scanner/core/navigation_watch.h"
#include "scanner/core/stage_settings.h"
#include "scanner/ros/scan_end.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/stage_ready.h"
#include "scanner/ros/warn_throttle.h"

namespace scanner {

struct AccumulatorNodeOptions {
  std::string calibration_path;   // required (bag:FILE: a bag's)
  Calibration calibration;        // loaded from it
  // The settings (core/stage_settings.h): revolutions, voxel_m, standstill_deg, the encoder's
  // latency, smoothing and gap, the outlier filter applied on save, joint_name, max_wait_s (wall
  // seconds a frame waits for encoder samples or tf). The defaults, or with the parameter
  // `settings: bag:FILE` what that bag recorded; then the parameters of the settings' names.
  ResolvedSettings<AccumulatorSettings> settings;
  std::string output;             // .ply path written on completion and shutdown; "": none
  bool save_pcd = true;           // also the .pcd beside it
  std::string base_frame = "scanner_base";
  std::string rotor_frame = "scanner_rotor";
  double publish_rate_hz = 1.0;   // scan_cloud at most this often; 0: never
  int publish_max_points = 2000000;  // beyond, every k-th point is published (files keep all)
  bool publish_tf = true;
  // Seconds without frames after the first: the scan ends incomplete; 0: never. In simulated
  // time the seconds are simulated ones, and while simulated time stands still with its source
  // still there (a simulator rendering a slow frame, a paused bag) the scan waits; once the source
  // is gone (a bag played to its end), wall seconds count.
  double idle_timeout_s = 0.0;
  int queue_size = 32;
  // Mobile mapping (docs/design.md, "Mobile mapping"), from the settings' world_frame,
  // vehicle_frame, nav_max_gap_s and nav_max_speed_m_s (recorded with the scan): "" is a static
  // scan. Else each frame is placed in this frame (odom) with tf world_frame <- base_frame at its
  // moment, which the navigation (odom -> vehicle) and the mount (vehicle -> base_frame) make;
  // the navigation's stream on nav/odometry is watched for gaps, jumps and time running
  // backwards (core/navigation_watch.h). The cloud, scan_cloud and scan_path are then in
  // world_frame.
  std::string world_frame;
  std::string vehicle_frame = "vehicle";
  // "": vehicle -> base_frame comes from tf; a file: published from it; bag:FILE, or nothing
  // with `settings: bag:FILE`: the one that bag's /tf_static recorded.
  std::string mount_path;
  Rigid3 vehicle_T_base = Rigid3::Identity();  // loaded from mount_path
  NavigationWatchOptions navigation;
  // The navigation's poses on nav/odometry put into tf as world_frame -> vehicle_frame (a replay
  // of a bag, whose /tf also holds what this node publishes; a navigation without tf).
  bool odometry_tf = false;
};

// Reads and validates the private parameters (the names above, and the settings' keys) and loads
// the calibration; throws std::invalid_argument or ConfigError naming what is wrong.
AccumulatorNodeOptions readAccumulatorNodeOptions(const ros::NodeHandle& private_nh);

class AccumulatorNode {
 public:
  AccumulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                  const AccumulatorNodeOptions& options);
  // Saves what it has (when the cloud changed since the last save), then stops the worker.
  ~AccumulatorNode();
  AccumulatorNode(const AccumulatorNode&) = delete;
  AccumulatorNode& operator=(const AccumulatorNode&) = delete;

  // What became of the frames (core/frame_placement.h), and the messages refused here.
  struct Counters {
    FramePlacementCounters placement;
    uint64_t bad_clouds = 0;     // not a scanner cloud (layout)
    NavigationWatch::Counters navigation;  // mobile: the navigation's samples
    uint64_t joint_missing = 0;  // joint_states without our joint
    uint64_t saves = 0;
    uint64_t dropped() const { return placement.dropped() + bad_clouds; }
  };
  Counters counters() const;
  AccumulationProgress progress() const;

 private:
  struct Job {
    enum Kind { kPublish, kSave } kind;
    std::string path;                 // kSave
    bool final = false;               // the final save: then the end is announced
    std::shared_ptr<std::promise<SaveCloud::Response>> reply;  // kSave from the service
  };

  void onPoints(const sensor_msgs::PointCloud2::ConstPtr& cloud);
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg);
  void onTimer(const ros::WallTimerEvent& event);
  bool onSave(SaveCloud::Request& request, SaveCloud::Response& response);
  // Under mutex_: places every waiting frame that can be placed, drops those that waited too
  // long, logs why, and publishes the progress.
  void processPending(const ros::WallTime& now);
  // Under mutex_: rotor_T_frame from tf (the tf error kept for the log).
  std::optional<Rigid3> poseOf(const std::string& frame_id);
  // Under mutex_, mobile: world_T_base at a frame's moment, from the navigation's watch and tf.
  WorldPose worldPoseAt(double time_s);
  void onNavigation(const nav_msgs::Odometry::ConstPtr& msg);
  // Under mutex_: publishes scan_progress.
  void publishProgressLocked(const ros::Time& stamp);
  // Under mutex_: the scan is complete, idle or ended by another node: queue the final save,
  // after which the end is announced (unless another node's end ended it).
  void finishLocked(const std::string& why, bool announce);
  void onScanEnd(const ScanEnd& end);
  // Under mutex_: whether the frames have stopped for good (idle_timeout_s, see the options).
  bool idleLocked(const ros::WallTime& now);
  void enqueue(Job job);
  void workerLoop();
  // Writes the snapshot and the frames that made it; returns the reply (also logged).
  // Mobile: and the trajectory beside it.
  SaveCloud::Response save(const std::string& path, const BlockCloud::Snapshot& snapshot,
                           const std::vector<PlacedFrame>& frames,
                           const std::vector<PathPose>& trajectory);
  void publishCloud(const BlockCloud::Snapshot& snapshot, const ros::Time& stamp);
  void publishPath(const std::vector<PathPose>& path);
  // The cloud's frame: world_frame for a mobile scan, else base_frame.
  const std::string& cloudFrame() const {
    return options_.world_frame.empty() ? options_.base_frame : options_.world_frame;
  }
  std::string summaryLocked() const;
  double revolutions() const { return options_.settings.settings.accumulator.revolutions; }

  const AccumulatorNodeOptions options_;
  ros::NodeHandle nh_;
  ros::Subscriber points_sub_, joint_sub_, nav_sub_;
  ros::Publisher cloud_pub_, progress_pub_, calibration_pub_, settings_pub_, path_pub_;
  ros::ServiceServer save_srv_;
  ros::WallTimer timer_;
  // As long as the navigation watch remembers: a frame that reaches the accumulator seconds after
  // its moment (a replay on a loaded machine) still finds its pose (tf2's default keeps 10 s).
  tf2_ros::Buffer tf_buffer_{ros::Duration(NavigationWatchOptions().history_s)};
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> static_broadcaster_;

  mutable std::mutex mutex_;  // guards everything down to the worker's
  FramePlacer placer_;
  NavigationWatch navigation_;
  std::string navigation_error_;  // the last world pose lookup's, for the log
  size_t published_path_ = 0;     // poses in the last scan_path
  Counters counters_;
  std::string tf_error_;         // the last lookup's
  bool finished_ = false;
  bool announce_end_ = false;      // the final save announces the end (the scan ended here)
  bool waiting_logged_ = false;    // "simulated time stands still" said once
  bool have_first_frame_ = false;
  ros::WallTime first_frame_wall_, last_frame_wall_;
  double first_frame_s_ = 0, last_frame_s_ = 0;
  double last_frame_ros_s_ = 0;    // ros::Time::now() at the last frame
  ros::WallTime last_clock_check_;
  double next_progress_log_ = 0.1;
  uint64_t published_points_ = 0;
  ros::WallTime last_publish_;
  bool publish_queued_ = false;
  uint64_t saved_points_ = 0;      // cloud size at the last successful save to options_.output
  bool saved_once_ = false;

  std::mutex worker_mutex_;        // guards jobs_ and stop_
  std::condition_variable worker_cv_;
  std::deque<Job> jobs_;
  bool stop_ = false;
  std::thread worker_;

  WarnThrottle warn_stall_{5.0}, warn_gap_{5.0}, warn_tf_{5.0}, warn_bad_{5.0}, warn_dup_{5.0},
      warn_joint_{10.0}, warn_old_{5.0}, warn_nav_{5.0}, warn_nav_sample_{5.0};

  std::unique_ptr<ScanEndWatch> end_watch_;

  // Its timer reads the subscribers above.
  std::unique_ptr<StageReadyAnnouncer> stage_ready_;
  // Last, so that it stops first: its timer calls the tasks, which read the members above.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* progress_diag_ = nullptr;
};

}  // namespace scanner
