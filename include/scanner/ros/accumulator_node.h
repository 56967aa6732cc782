// accumulator as a ROS node (and nodelet): per-frame clouds (camera_optical) and the encoder's
// joint states in, the 360-degree cloud in scanner_base out, live and in files
// (include/scanner/core/scan_accumulator.h, encoder_track.h).
//
// Each frame is placed with the joint angle at the middle of its exposure, interpolated between
// encoder samples; a frame whose moment lies after the newest sample waits for more, and is
// dropped and counted when the encoder stalls. scanner_base -> scanner_rotor is the joint angle
// (encoder minus the calibration's offset); scanner_rotor -> camera_optical is looked up in tf2,
// where this node publishes it from the calibration (publish_tf), together with the joint's
// transform at every encoder sample, for rviz.
//
// Topics (relative, include/scanner/ros/topics.h): subscribes frame_points and joint_states;
// publishes scan_cloud (latched, at most publish_rate_hz), scan_progress and tf; service
// save_cloud. The cloud is saved (binary PLY and PCD) when the requested revolutions are done, on
// the service, and when the node shuts down or is interrupted: a scan stopped half way keeps the
// half it has.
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
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include "scanner/SaveCloud.h"
#include "scanner/core/calibration.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/encoder_track.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/ros/scan_settings.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/warn_throttle.h"

namespace scanner {

struct AccumulatorNodeOptions {
  std::string calibration_path;   // required
  Calibration calibration;        // loaded from it
  AccumulatorOptions accumulator; // voxel_m, revolutions, standstill_rad (standstill_deg)
  EncoderTrackOptions encoder;    // encoder_latency_s, encoder_smoothing_s, encoder_max_gap_s
  OutlierFilterOptions outliers;  // outlier_mean_k (0: off), outlier_stddev_mul; applied on save
  std::string output;             // .ply path written on completion and shutdown; "": none
  bool save_pcd = true;           // also the .pcd beside it
  std::string joint_name = "scanner_joint";
  std::string base_frame = "scanner_base";
  std::string rotor_frame = "scanner_rotor";
  double max_wait_s = 2.0;        // wall seconds a frame waits for encoder samples or tf
  double publish_rate_hz = 1.0;   // scan_cloud at most this often; 0: never
  int publish_max_points = 2000000;  // beyond, every k-th point is published (files keep all)
  bool publish_tf = true;
  bool shutdown_when_done = false;   // stop the process once the scan is complete and saved
  double idle_timeout_s = 0.0;    // wall seconds without frames after the first: finish; 0: never
  int queue_size = 32;
};

// Reads and validates the private parameters (names as above, plus voxel_m, revolutions, standstill_deg) and
// loads the calibration; throws std::invalid_argument or ConfigError naming what is wrong.
AccumulatorNodeOptions readAccumulatorNodeOptions(const ros::NodeHandle& private_nh);
// The settings that decide where the points land (published latched on scan_settings).
ScanSettings scanSettingsOf(const AccumulatorNodeOptions& options);

class AccumulatorNode {
 public:
  AccumulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                  const AccumulatorNodeOptions& options);
  // Saves what it has (when the cloud changed since the last save), then stops the worker.
  ~AccumulatorNode();
  AccumulatorNode(const AccumulatorNode&) = delete;
  AccumulatorNode& operator=(const AccumulatorNode&) = delete;

  // Why frames were dropped, and other counts since start.
  struct Counters {
    uint64_t frames_in = 0;
    uint64_t encoder_stalled = 0;  // no encoder sample after the frame's moment within max_wait_s
    uint64_t encoder_gap = 0;      // the samples around the moment are too far apart
    uint64_t too_old = 0;          // the moment lies before the encoder history kept
    uint64_t no_tf = 0;            // no scanner_rotor <- frame transform within max_wait_s
    uint64_t duplicates = 0;       // a frame stamped like one already placed
    uint64_t out_of_order = 0;     // stamped before an earlier frame (placed all the same)
    uint64_t bad_clouds = 0;       // not a scanner cloud (layout)
    uint64_t after_complete = 0;   // arrived after the scan was complete: ignored
    uint64_t before_encoder = 0;   // taken before the first encoder sample: the scan had not begun
    uint64_t joint_missing = 0;    // joint_states without our joint
    uint64_t saves = 0;
    uint64_t dropped() const {
      return encoder_stalled + encoder_gap + too_old + no_tf + duplicates + bad_clouds;
    }
  };
  Counters counters() const;
  AccumulationProgress progress() const;

 private:
  struct Pending {
    sensor_msgs::PointCloud2::ConstPtr cloud;
    double time_s;                    // the frame's moment (its stamp: mid-exposure)
    ros::WallTime arrival;
  };
  struct Job {
    enum Kind { kPublish, kSave } kind;
    std::string path;                 // kSave
    bool final = false;               // kSave at completion: summary and shutdown afterwards
    std::shared_ptr<std::promise<SaveCloud::Response>> reply;  // kSave from the service
  };

  void onPoints(const sensor_msgs::PointCloud2::ConstPtr& cloud);
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg);
  void onTimer(const ros::WallTimerEvent& event);
  bool onSave(SaveCloud::Request& request, SaveCloud::Response& response);
  // Under mutex_: places every waiting frame that can be placed, drops those that waited too long.
  void processPending(const ros::WallTime& now);
  // Under mutex_: publishes scan_progress.
  void publishProgressLocked(const ros::Time& stamp);
  // Under mutex_: the scan is complete or idle: queue the final save.
  void finishLocked(const std::string& why);
  void enqueue(Job job);
  void workerLoop();
  // Writes the snapshot; returns the reply (also logged).
  SaveCloud::Response save(const std::string& path, const BlockCloud::Snapshot& snapshot);
  void publishCloud(const BlockCloud::Snapshot& snapshot, const ros::Time& stamp);
  std::string summaryLocked() const;

  const AccumulatorNodeOptions options_;
  ros::NodeHandle nh_;
  ros::Subscriber points_sub_, joint_sub_;
  ros::Publisher cloud_pub_, progress_pub_, calibration_pub_, settings_pub_;
  ros::ServiceServer save_srv_;
  ros::WallTimer timer_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> static_broadcaster_;

  mutable std::mutex mutex_;  // guards everything down to the worker's
  EncoderTrack track_;
  ScanAccumulator accumulator_;
  std::deque<Pending> pending_;
  std::deque<double> recent_stamps_;  // of placed frames, for the duplicate check
  double newest_frame_s_ = -1e300;
  Counters counters_;
  bool finished_ = false;
  bool have_first_frame_ = false;
  std::optional<double> first_encoder_s_;  // the first encoder sample's moment (track time)
  ros::WallTime first_frame_wall_, last_frame_wall_, last_joint_wall_;
  double first_frame_s_ = 0, last_frame_s_ = 0;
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
      warn_joint_{10.0}, warn_old_{5.0};

  // Last, so that it stops first: its timer calls the tasks, which read the members above.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* progress_diag_ = nullptr;
};

}  // namespace scanner
