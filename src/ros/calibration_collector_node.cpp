#include "scanner/ros/calibration_collector_node.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>

#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"

namespace scanner {

CalibrationCollectorOptions readCalibrationCollectorOptions(const ros::NodeHandle& private_nh) {
  ParamReader params(private_nh);
  CalibrationCollectorOptions o;
  o.target_file = params.required<std::string>("target");
  o.output_dir = params.required<std::string>("output_dir");
  o.auto_capture = params.optional<bool>("auto_capture", o.auto_capture);
  o.min_distance = params.inRange("min_distance", o.min_distance, 0.0, 4.0);
  o.quad_decimate = params.inRange("quad_decimate", o.quad_decimate, 1.0, 8.0);
  o.radial_coefficients = params.integer("radial_coefficients", o.radial_coefficients, 2, 3);
  o.camera_name = params.optional<std::string>("camera_name", o.camera_name);
  o.image_transport = params.optional<std::string>("image_transport", o.image_transport);
  o.solve_on_shutdown = params.optional<bool>("solve_on_shutdown", o.solve_on_shutdown);
  params.rejectUnknown();
  return o;
}

CalibrationCollectorNode::CalibrationCollectorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                                   const CalibrationCollectorOptions& options)
    : options_(options), target_(loadTarget(options.target_file)), it_(nh),
      coverage_(options.min_distance) {
  DetectorOptions detector;
  detector.quad_decimate = options.quad_decimate;
  detector_ = std::make_unique<TargetDetector>(target_, detector);
  std::error_code error;
  std::filesystem::create_directories(options_.output_dir, error);
  if (error || !std::filesystem::is_directory(options_.output_dir)) {
    throw std::runtime_error("cannot create output_dir '" + options_.output_dir +
                             "': " + error.message() + "; give a writable folder");
  }
  image_transport::ImageTransport private_it(private_nh);
  debug_pub_ = private_it.advertise("debug_image", 1);
  image_sub_ = it_.subscribe("camera/image_raw", 2, &CalibrationCollectorNode::onImage, this,
                             image_transport::TransportHints(options_.image_transport));
  capture_srv_ = private_nh.advertiseService("capture", &CalibrationCollectorNode::onCapture, this);
  calibrate_srv_ =
      private_nh.advertiseService("calibrate", &CalibrationCollectorNode::onCalibrate, this);
  ROS_INFO_STREAM("calibration_collector: looking for the " << targetTypeName(target_.type)
                  << " of " << options_.target_file << " on "
                  << image_sub_.getTopic() << "; kept views go to " << options_.output_dir
                  << (options_.auto_capture ? " (automatically when they add coverage)"
                                            : " (on ~capture)"));
}

void CalibrationCollectorNode::count(const std::string& reason) {
  // The reason's kind ("no target found", "too few corners", ...) is the counter.
  const std::string kind = reason.substr(0, reason.find(':'));
  ++rejected_[kind];
  status_ = reason;
  ROS_WARN_STREAM_THROTTLE(5.0, "calibration_collector: frame not kept: " << reason);
}

void CalibrationCollectorNode::onImage(const sensor_msgs::ImageConstPtr& msg) {
  const std::string problem = imageProblem(*msg);
  std::lock_guard<std::mutex> lock(mutex_);
  ++frames_;
  if (!problem.empty()) {
    count("bad image: " + problem);
    return;
  }
  const cv::Mat image = toImageMatrix(*msg);
  TargetDetection detection;
  const std::string source = "frame " + std::to_string(msg->header.seq);
  try {
    detection = detector_->detect(image, source);
  } catch (const std::invalid_argument& e) {
    count(std::string("unsupported image: ") + e.what());
    return;
  }
  // The size is the first view's with a target: an odd frame before it does not set it.
  if (width_ == 0 && detection.usable()) {
    width_ = image.cols;
    height_ = image.rows;
  } else if (width_ != 0 && (image.cols != width_ || image.rows != height_)) {
    count("image size changed: " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
          " after " + std::to_string(width_) + "x" + std::to_string(height_));
    return;
  }
  const ViewMeasures measures = viewMeasures(target_, detection, image.cols, image.rows);
  if (!detection.usable()) {
    count(detection.rejection);
  } else if (capture_next_ || (options_.auto_capture && coverage_.addsCoverage(measures))) {
    capture_next_ = false;
    char name[32];
    std::snprintf(name, sizeof(name), "view_%03zu.png", kept_.size());
    const std::string path = options_.output_dir + "/" + name;
    if (!cv::imwrite(path, image)) {
      count("cannot write " + path);
      return;
    }
    detection.source = path;
    kept_.push_back(detection);
    coverage_.add(measures);
    status_ = "kept " + std::string(name) + " (" + std::to_string(detection.size()) + " corners)";
    ROS_INFO_STREAM("calibration_collector: " << status_);
  } else {
    count("adds no coverage: too close to a kept view (move or tilt the target)");
  }
  if (debug_pub_.getNumSubscribers() > 0) {
    cv::Mat grey8 = greyImage8(image);
    const cv::Mat overlay = calibrationOverlay(grey8, detection, measures, coverage_, status_);
    debug_pub_.publish(cv_bridge::CvImage(msg->header, "bgr8", overlay).toImageMsg());
  }
}

bool CalibrationCollectorNode::onCapture(std_srvs::Trigger::Request&,
                                         std_srvs::Trigger::Response& response) {
  std::lock_guard<std::mutex> lock(mutex_);
  capture_next_ = true;
  response.success = true;
  response.message = "the next usable view will be kept";
  return true;
}

CalibrationCollectorNode::~CalibrationCollectorNode() {
  size_t kept;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    kept = kept_.size();
  }
  if (!options_.solve_on_shutdown || kept == solved_views_ || kept == 0) return;
  std::string message;
  solve(&message);
  // ROS may be shutting down: the log goes to the console as well.
  std::fprintf(stderr, "calibration_collector: on shutdown, %s\n", message.c_str());
}

bool CalibrationCollectorNode::onCalibrate(std_srvs::Trigger::Request&,
                                           std_srvs::Trigger::Response& response) {
  response.success = solve(&response.message);
  if (response.success) {
    ROS_INFO_STREAM("calibration_collector: " << response.message);
  } else {
    ROS_WARN_STREAM("calibration_collector: " << response.message);
  }
  return true;
}

bool CalibrationCollectorNode::solve(std::string* message) {
  std::vector<TargetDetection> views;
  int width, height, frames;
  std::map<std::string, int> rejected;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    views = kept_;
    width = width_;
    height = height_;
    frames = frames_;
    rejected = rejected_;
    solved_views_ = kept_.size();
  }
  CameraCalibrationOptions options;
  options.radial_coefficients = options_.radial_coefficients;
  const CameraCalibrationResult result = calibrateCamera(views, width, height, options);
  std::ostringstream report;
  report << "calibration_collector: " << frames << " frames seen, " << views.size() << " kept\n";
  for (const auto& [reason, n] : rejected) report << "  not kept, " << reason << ": " << n << "\n";
  report << cameraCalibrationReport(result);
  const std::string report_path = options_.output_dir + "/report.txt";
  std::ofstream(report_path) << report.str();
  if (!result.usable) {
    *message = result.error + " (report: " + report_path + ")";
    return false;
  }
  const std::string camera_path = options_.output_dir + "/camera.yaml";
  std::ofstream out(camera_path);
  out << cameraInfoYaml(result.intrinsics, options_.camera_name);
  out.close();
  if (!out) {
    *message = "cannot write " + camera_path;
    return false;
  }
  std::ostringstream text;
  text.precision(4);
  text << std::fixed << "wrote " << camera_path << ": fx " << result.intrinsics.fx << " fy "
       << result.intrinsics.fy << " cx " << result.intrinsics.cx << " cy "
       << result.intrinsics.cy << ", RMS " << result.rms_px << " px over " << result.views_used
       << " views (report: " << report_path << ")";
  *message = text.str();
  return true;
}

}  // namespace scanner
