#include "scanner/ros/triangulator_node.h"

#include <boost/make_shared.hpp>
#include <sensor_msgs/PointCloud2.h>

#include "scanner/ros/bag_reconstruction.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

TriangulatorNodeOptions readTriangulatorNodeOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  TriangulatorNodeOptions o;
  o.calibration_path = p.required<std::string>("calibration");
  TriangulationOptions& t = o.triangulation;
  t.min_range_m = p.inRange("min_range_m", t.min_range_m, 0.0, 100.0);
  t.max_range_m = p.inRange("max_range_m", t.max_range_m, 0.01, 1000.0);
  t.min_ray_plane_angle_deg =
      p.inRange("min_ray_plane_angle_deg", t.min_ray_plane_angle_deg, 0.0, 89.0);
  t.strength_scale = p.inRange("strength_scale", t.strength_scale, 1e-3, 1e6);
  t.max_sharp_width_px = p.inRange("max_sharp_width_px", t.max_sharp_width_px, 0.0, 100.0);
  t.width_scale_px = p.inRange("width_scale_px", t.width_scale_px, 1e-3, 100.0);
  o.queue_size = static_cast<int>(p.inRange("queue_size", o.queue_size, 1, 1000));
  p.rejectUnknown();
  if (t.max_range_m <= t.min_range_m) {
    throw std::invalid_argument("parameter 'max_range_m' must be greater than 'min_range_m'");
  }
  o.calibration = loadCalibrationSource(o.calibration_path);
  return o;
}

TriangulatorNode::TriangulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                   const TriangulatorNodeOptions& options)
    : options_(options),
      triangulator_(options.calibration, options.triangulation),
      nh_(nh) {
  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, "none");
  points_diag_ = &diagnostics_->addStream(topics::kFramePoints, 0.5, 1e9, 1.0);
  diagnostics_->add("points", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    const Stats s = stats();
    using diagnostic_msgs::DiagnosticStatus;
    if (s.unknown_laser > 0 || s.bad_messages > 0) {
      stat.summaryf(DiagnosticStatus::WARN, "%lu frame(s) of an unknown laser, %lu bad message(s)",
                    static_cast<unsigned long>(s.unknown_laser),
                    static_cast<unsigned long>(s.bad_messages));
    } else {
      stat.summary(DiagnosticStatus::OK, "triangulating");
    }
    stat.add("frames", s.frames);
    stat.add("centres", s.points.centres);
    stat.add("points", s.points.points);
    stat.add("rejected: behind the camera", s.points.behind);
    stat.add("rejected: out of range", s.points.out_of_range);
    stat.add("rejected: grazing the plane", s.points.grazing);
    stat.add("rejected: outside the image", s.points.outside_image);
    stat.add("frames of an unknown laser", s.unknown_laser);
    stat.add("centres of undecoded lines (coded projector)", s.undecoded);
    stat.add("bad messages", s.bad_messages);
  });
  points_pub_ = nh_.advertise<sensor_msgs::PointCloud2>(topics::kFramePoints, 16);
  lines_sub_ = nh_.subscribe(topics::kLaserLines, static_cast<uint32_t>(options.queue_size),
                             &TriangulatorNode::onLines, this,
                             ros::TransportHints().tcpNoDelay());
  std::string ids;
  for (const Laser& l : options.calibration.lasers) ids += (ids.empty() ? "" : ", ") + std::to_string(l.id);
  ROS_INFO_STREAM("triangulator: " << options.calibration_path << " ("
                                   << options.calibration.camera.width << "x"
                                   << options.calibration.camera.height << ", lasers " << ids
                                   << (options.calibration.port ? ", flat port" : ", pinhole")
                                   << "); " << lines_sub_.getTopic() << " -> "
                                   << points_pub_.getTopic());
}

TriangulatorNode::Stats TriangulatorNode::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void TriangulatorNode::checkCamera(const LaserLine& msg) {
  const Intrinsics& cam = options_.calibration.camera;
  std::string problem;
  if (static_cast<int>(msg.image_width) != cam.width ||
      static_cast<int>(msg.image_height) != cam.height) {
    problem = "the lines come from " + std::to_string(msg.image_width) + "x" +
              std::to_string(msg.image_height) + " images but the calibration '" +
              options_.calibration_path + "' is for " + std::to_string(cam.width) + "x" +
              std::to_string(cam.height) +
              "; give the calibration of this camera (or set the camera to the calibrated "
              "resolution, without binning or a region of interest)";
  } else if (const int32_t missing = laserMissingFrom(msg, options_.calibration); missing >= 0) {
    problem = "the lines on " + lines_sub_.getTopic() + " come from laser " +
              std::to_string(missing) + " but the calibration '" + options_.calibration_path +
              "' has no such laser; give the projector's calibration (the line extractor's and "
              "the triangulator's must be the same), or fix the firing schedule";
  }
  if (problem.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (fatal_) return;
    fatal_ = true;
  }
  ROS_FATAL_STREAM("triangulator: " << problem);
  ros::requestShutdown();
}

void TriangulatorNode::onLines(const LaserLine::ConstPtr& msg) {
  checkCamera(*msg);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (fatal_) return;
  }
  std_msgs::Header header = msg->header;
  // Every point of the frame is placed at the middle of its exposure.
  header.stamp = midExposure(*msg);
  std::vector<ScanPoint> points;
  TriangulationStats tstats;
  bool unknown = false, bad = false;
  std::string bad_what;
  uint64_t undecoded = 0;
  unknown = lacksLaser(*msg);
  try {
    tstats = triangulateLaserLine(triangulator_, *msg, header.stamp.toSec(), &points, &undecoded);
  } catch (const std::invalid_argument& e) {
    bad = true;
    bad_what = e.what();
  }
  points_pub_.publish(boost::make_shared<sensor_msgs::PointCloud2>(toPointCloud2(points, header)));
  points_diag_->tick(header.stamp);
  uint64_t held = 0;
  if (unknown && warn_unknown_.due(&held)) {
    ROS_WARN_STREAM("triangulator: a frame's line has laser_id -1 (unknown), so it gives no "
                    "points; the line extractor pairs frames with trigger_events to know the "
                    "laser: check that they are published and max_latency_s covers them"
                    << heldBack(held));
  }
  if (bad && warn_bad_.due(&held)) {
    ROS_WARN_STREAM("triangulator: dropped a malformed LaserLine on " << lines_sub_.getTopic()
                                                                      << ": " << bad_what
                                                                      << heldBack(held));
  }
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.points += tstats;
  ++stats_.frames;
  stats_.unknown_laser += unknown;
  stats_.undecoded += undecoded;
  stats_.bad_messages += bad;
}

}  // namespace scanner
