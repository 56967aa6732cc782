// calibration_collector: live camera calibration. Watches the camera's images, detects the target
// in each, keeps a view when it adds coverage (position, size and tilt of the target in the image,
// as ROS camera_calibration does) or when asked to, saves every kept image, and on request solves
// and writes a camera_info YAML with a report. Every frame that is not kept is counted with the
// reason (no target, too few corners, blurred, no new coverage), never dropped silently.
//
// Topics (relative): subscribes camera/image_raw (image_transport); publishes
// calibration_collector/debug_image (the detection and the coverage bars, only when subscribed).
// Services: ~capture (std_srvs/Trigger: keep the next usable view whatever its coverage),
// ~calibrate (std_srvs/Trigger: solve over the kept views, write output_dir/camera.yaml and
// output_dir/report.txt).
//
// Threading: one spinner thread; the image callback and the services share state_ under mutex_
// (a solve runs outside it, on a copy of the views).
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>

#include "scanner/core/calibration_coverage.h"
#include "scanner/core/camera_calibration.h"
#include "scanner/core/target_detection.h"

namespace scanner {

struct CalibrationCollectorOptions {
  std::string target_file;       // required: the target YAML
  std::string output_dir;        // required: kept images, camera.yaml, report.txt
  bool auto_capture = true;      // keep views that add coverage without being asked
  double min_distance = 0.2;     // how different a view must be to add coverage
  double quad_decimate = 2.0;    // live AprilTag detection (the final solve re-uses the corners)
  int radial_coefficients = 2;
  std::string camera_name = "camera";
  std::string image_transport = "raw";
  bool solve_on_shutdown = true;  // views kept since the last solve are solved when it stops
};

// Reads the private parameters (target, output_dir, auto_capture, min_distance, quad_decimate,
// radial_coefficients, camera_name, image_transport, solve_on_shutdown); throws std::invalid_argument naming the
// parameter, also for unknown ones.
CalibrationCollectorOptions readCalibrationCollectorOptions(const ros::NodeHandle& private_nh);

class CalibrationCollectorNode {
 public:
  // Loads the target (throws ConfigError) and creates the output folder (throws
  // std::runtime_error), subscribes and advertises.
  CalibrationCollectorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                           const CalibrationCollectorOptions& options);
  // Solves once more when views were kept since the last solve (solve_on_shutdown), so that
  // stopping the launch file does not lose them.
  ~CalibrationCollectorNode();
  CalibrationCollectorNode(const CalibrationCollectorNode&) = delete;
  CalibrationCollectorNode& operator=(const CalibrationCollectorNode&) = delete;

 private:
  void onImage(const sensor_msgs::ImageConstPtr& msg);
  bool onCapture(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response);
  bool onCalibrate(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response);
  // Solves over the kept views and writes camera.yaml and report.txt; false and why on failure.
  bool solve(std::string* message);
  void count(const std::string& reason);

  CalibrationCollectorOptions options_;
  CalibrationTarget target_;
  std::unique_ptr<TargetDetector> detector_;
  image_transport::ImageTransport it_;
  image_transport::Subscriber image_sub_;
  image_transport::Publisher debug_pub_;
  ros::ServiceServer capture_srv_, calibrate_srv_;

  std::mutex mutex_;  // guards everything below
  CoverageTracker coverage_;
  std::vector<TargetDetection> kept_;
  std::map<std::string, int> rejected_;  // reason -> frames
  int frames_ = 0;
  int width_ = 0, height_ = 0;
  bool capture_next_ = false;
  size_t solved_views_ = 0;  // kept views at the last solve
  std::string status_ = "show the target to the camera";
};

}  // namespace scanner
