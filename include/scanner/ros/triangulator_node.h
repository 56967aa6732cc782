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
#include "scanner/core/triangulation.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/warn_throttle.h"

namespace scanner {

struct TriangulatorNodeOptions {
  std::string calibration_path;     // required: the calibration YAML
  Calibration calibration;          // loaded from it
  TriangulationOptions triangulation;
  int queue_size = 8;
};

// Reads and validates the private parameters (calibration, min_range_m, max_range_m,
// min_ray_plane_angle_deg, strength_scale, max_sharp_width_px, width_scale_px, queue_size) and
// loads the calibration; throws std::invalid_argument or ConfigError naming what is wrong.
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
  // Stops the process with a message when the lines cannot belong to this calibration.
  void checkCamera(const LaserLine& msg);

  const TriangulatorNodeOptions options_;
  const Triangulator triangulator_;
  ros::NodeHandle nh_;
  ros::Subscriber lines_sub_;
  ros::Publisher points_pub_;

  mutable std::mutex mutex_;
  Stats stats_;
  bool fatal_ = false;
  WarnThrottle warn_unknown_{10.0}, warn_bad_{5.0};

  // Last, so that it stops first: its timer calls the tasks, which read the members above.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* points_diag_ = nullptr;
};

}  // namespace scanner
