// triangulator as a ROS node (and nodelet): scanner/LaserLine in, one sensor_msgs/PointCloud2 per
// frame out in camera_optical (the fields of ScanPoint), each centre's camera ray through the port
// model intersected with its laser's plane (include/scanner/core/triangulation.h).
//
// Topics (relative, include/scanner/ros/topics.h): subscribes laser_lines, publishes
// frame_points. Every frame gives a cloud, an empty one when it held no usable line, so that the
// accumulator sees the joint turn even where there is nothing to measure.
//
// Threading: the line callback may run on several threads of a nodelet manager; the triangulator
// is const and the counters are guarded by mutex_.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>

#include <ros/ros.h>

#include "scanner/LaserLine.h"
#include "scanner/core/calibration.h"
#include "scanner/core/stage_settings.h"
#include "scanner/core/triangulation.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/scan_end.h"
#include "scanner/ros/stage_ready.h"
#include "scanner/ros/warn_throttle.h"

namespace scanner {

struct TriangulatorNodeOptions {
  std::string calibration_path;     // required: the calibration YAML (bag:FILE: a bag's)
  Calibration calibration;          // loaded from it
  // The settings (core/stage_settings.h): the defaults, or with the parameter
  // `settings: bag:FILE` what that bag recorded; then the parameters of the settings' names.
  ResolvedSettings<TriangulationOptions> settings;
  int queue_size = 8;
};

// Reads and validates the private parameters (calibration, settings, the settings' keys:
// min_range_m, max_range_m, min_ray_plane_angle_deg, strength_scale, max_sharp_width_px,
// width_scale_px; queue_size) and loads the calibration; throws std::invalid_argument or
// ConfigError naming what is wrong.
TriangulatorNodeOptions readTriangulatorNodeOptions(const ros::NodeHandle& private_nh);

class TriangulatorNode {
 public:
  TriangulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                   const TriangulatorNodeOptions& options);

  struct Stats {
    TriangulationStats points;     // summed over every frame
    uint64_t frames = 0;           // clouds published
    uint64_t unknown_laser = 0;    // frames whose line had laser_id -1: published empty
    uint64_t bad_messages = 0;     // malformed LaserLine: published empty
    uint64_t undecoded = 0;        // centres of lines whose sheet was not decoded (coded)
  };
  Stats stats() const;

 private:
  void onLines(const LaserLine::ConstPtr& msg);
  // Ends the scan (scan_end.h) with a message when the lines cannot belong to this calibration;
  // the frames after it give no points.
  void checkCamera(const LaserLine& msg);

  const TriangulatorNodeOptions options_;
  const Triangulator triangulator_;
  ros::NodeHandle nh_;
  ros::Subscriber lines_sub_;
  ros::Publisher points_pub_, settings_pub_;

  mutable std::mutex mutex_;
  Stats stats_;
  bool fatal_ = false;
  WarnThrottle warn_unknown_{10.0}, warn_bad_{5.0};
  std::unique_ptr<ScanEndWatch> end_watch_;

  // Its timer reads the subscribers above.
  std::unique_ptr<StageReadyAnnouncer> stage_ready_;
  // Last, so that it stops first: its timer calls the tasks, which read the members above.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* points_diag_ = nullptr;
};

}  // namespace scanner
