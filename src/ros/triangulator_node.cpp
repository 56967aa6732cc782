#include "scanner/ros/triangulator_node.h"

#include <boost/make_shared.hpp>
#include <sensor_msgs/PointCloud2.h>

#include <std_msgs/String.h>

#include "scanner/ros/recorded_scan.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {

TriangulatorNodeOptions readTriangulatorNodeOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  TriangulatorNodeOptions o;
  o.calibration_path = p.required<std::string>("calibration");
  const TriangulationOptions defaults;
  o.settings = p.settings(topics::kTriangulatorSettings, defaults, defaults, {},
                          &readTriangulationSettings);
  o.queue_size = p.integer("queue_size", o.queue_size, 1, 1000);
  p.rejectUnknown();
  o.calibration = loadCalibrationSource(o.calibration_path);
  return o;
}

TriangulatorNode::TriangulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                   const TriangulatorNodeOptions& options)
    : options_(options),
      triangulator_(options.calibration, options.settings.settings),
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
  // What shapes the points, latched, for the scan's bag.
  settings_pub_ = nh_.advertise<std_msgs::String>(topics::kTriangulatorSettings, 1, true);
  std_msgs::String text;
  text.data = toYaml(options_.settings.settings);
  settings_pub_.publish(text);
  end_watch_ = std::make_unique<ScanEndWatch>(nh_, "triangulator");
  lines_sub_ = nh_.subscribe(topics::kLaserLines, static_cast<uint32_t>(options.queue_size),
                             &TriangulatorNode::onLines, this,
                             ros::TransportHints().tcpNoDelay());
  stage_ready_ = std::make_unique<StageReadyAnnouncer>(
      nh_, "triangulator",
      std::vector<StageReadyAnnouncer::Input>{
          {lines_sub_.getTopic(), [this] { return lines_sub_.getNumPublishers(); }}});
  std::string ids;
  for (const Laser& l : options.calibration.lasers) ids += (ids.empty() ? "" : ", ") + std::to_string(l.id);
  ROS_INFO_STREAM("triangulator: " << options.calibration_path << " ("
                                   << options.calibration.camera.width << "x"
                                   << options.calibration.camera.height << ", lasers " << ids
                                   << (options.calibration.port ? ", flat port" : ", pinhole")
                                   << "); " << lines_sub_.getTopic() << " -> "
                                   << points_pub_.getTopic());
  ROS_INFO_STREAM("triangulator: settings " << describeSettings(options_.settings));
}

TriangulatorNode::Stats TriangulatorNode::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void TriangulatorNode::checkCamera(const LaserLine& msg) {
  const std::string problem =
      frameCalibrationProblem(msg, options_.calibration, options_.calibration_path);
  if (problem.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (fatal_) return;
    fatal_ = true;
  }
  ROS_FATAL_STREAM("triangulator: " << problem);
  end_watch_->announce(false, problem);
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
