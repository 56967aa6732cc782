#include "scanner/ros/line_extractor_node.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include <boost/make_shared.hpp>
#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>

#include "scanner/LaserLine.h"
#include <std_msgs/String.h>

#include "scanner/core/detection_drawing.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/ros/recorded_scan.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"

namespace scanner {
namespace {

// The tunables of the options as a dynamic_reconfigure config, and back.
void toConfig(const LineExtractorOptions& o, LineExtractorConfig* c) {
  c->min_signal = o.segmentation.min_signal;
  c->high_pass_sigma_px = o.segmentation.high_pass_sigma_px;
  c->sample_step = o.segmentation.sample_step;
  c->sigma_px = o.steger.sigma_px;
  c->min_strength = o.steger.min_strength;
  c->min_anisotropy = o.steger.min_anisotropy;
  c->max_link_distance_px = o.steger.max_link_distance_px;
  c->max_link_angle_deg = o.steger.max_link_angle_deg;
  c->min_points = o.steger.min_points;
}

void fromConfig(const LineExtractorConfig& c, LineExtractorOptions* o) {
  o->segmentation.min_signal = c.min_signal;
  o->segmentation.high_pass_sigma_px = c.high_pass_sigma_px;
  o->segmentation.sample_step = c.sample_step;
  o->steger.sigma_px = c.sigma_px;
  o->steger.min_strength = c.min_strength;
  o->steger.min_anisotropy = c.min_anisotropy;
  o->steger.max_link_distance_px = c.max_link_distance_px;
  o->steger.max_link_angle_deg = c.max_link_angle_deg;
  o->steger.min_points = c.min_points;
}

}  // namespace

LineExtractorNodeOptions readLineExtractorNodeOptions(const ros::NodeHandle& private_nh) {
  ParamReader p(private_nh);
  LineExtractorNodeOptions o;
  const std::string calibration_path = p.optional<std::string>("calibration", "");
  if (!calibration_path.empty()) o.calibration = loadCalibrationSource(calibration_path);
  const LineExtractionSettings defaults = defaultLineExtractionSettings(o.calibration.projector);
  std::vector<SettingsLayer> files;
  const std::string coded_config = p.optional<std::string>("coded_config", "");
  if (!coded_config.empty()) {
    files.push_back({readTextFile(coded_config, "coded line extractor file"), coded_config});
  }
  o.settings = p.settings(topics::kLineExtractorSettings, defaults, defaults, files,
                          &readLineExtractionSettings);
  o.image_queue_size = p.integer("image_queue_size", o.image_queue_size, 1, 100);
  // image_transport reads this one itself from the private namespace; it is ours to check.
  o.image_transport = p.optional<std::string>("image_transport", o.image_transport);
  p.rejectUnknown();
  makeFrameLineExtractor(o.calibration, o.settings.settings);  // throws, naming what is wrong
  return o;
}

std::string coerceTunables(LineExtractorOptions* options) {
  SegmentationOptions& seg = options->segmentation;
  // A high-pass blur of sigma h keeps 1 - w / sqrt(w^2 + h^2) of the peak of a Gaussian line of
  // sigma w (about sqrt(3) sigma_px); h >= 3 sigma_px keeps at least half of it for the threshold.
  const double least = 3.0 * options->steger.sigma_px;
  if (seg.high_pass_sigma_px > 0 && seg.high_pass_sigma_px < least) {
    std::ostringstream what;
    what << "high_pass_sigma_px raised from " << seg.high_pass_sigma_px << " to " << least
         << " (3 sigma_px): a narrower blur holds most of the line, and the high-pass would "
            "remove the line from the segmentation";
    seg.high_pass_sigma_px = least;
    return what.str();
  }
  return "";
}

LineExtractorNode::LineExtractorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                     const LineExtractorNodeOptions& options)
    : options_(options),
      nh_(nh),
      private_nh_(private_nh),
      it_(nh),
      extractor_(makeFrameLineExtractor(options.calibration, options.settings.settings)),
      settings_(options.settings.settings),
      pairing_options_(options.settings.settings.pairing),
      pairing_(pairing_options_) {
  if (options_.calibration.projector == ProjectorKind::kCoded) {
    coded_projector_ = codedProjectorOf(options_.calibration);
  }
  lines_pub_ = nh_.advertise<LaserLine>(topics::kLaserLines, 10);
  // What shapes the lines, latched, for the scan's bag (and any change made while it runs).
  settings_pub_ = nh_.advertise<std_msgs::String>(topics::kLineExtractorSettings, 1, true);
  publishSettings(settings_);
  diagnostics_ = std::make_unique<NodeDiagnostics>(nh, private_nh, "camera");
  // One LaserLine per camera frame: a stall (no frames for 10 reports) is what matters.
  lines_diag_ = &diagnostics_->addStream(topics::kLaserLines, 0.5, 1e9, 1.0);
  diagnostics_->add("frames", [this](diagnostic_updater::DiagnosticStatusWrapper& stat) {
    const Stats s = stats();
    using diagnostic_msgs::DiagnosticStatus;
    if (s.bad_images > 0 || s.pairing.unknown > 0) {
      stat.summaryf(DiagnosticStatus::WARN, "%lu frame(s) without a trigger (laser unknown), %lu "
                    "bad image(s)", static_cast<unsigned long>(s.pairing.unknown),
                    static_cast<unsigned long>(s.bad_images));
    } else {
      stat.summary(DiagnosticStatus::OK, "every frame paired with its trigger");
    }
    stat.add("frames", s.pairing.frames);
    stat.add("lines published", s.published);
    stat.add("frames with a trigger", s.pairing.paired);
    stat.add("frames without a trigger", s.pairing.unknown);
    stat.add("triggers without a frame", s.pairing.triggers_unmatched);
    stat.add("frames with no trigger source", s.no_trigger_source);
    stat.add("bad images dropped", s.bad_images);
  });
  debug_pub_ = it_.advertise(topics::kLineExtractorDebugImage, 1);
  // The server starts from the private parameters, or its own defaults where none is set: put
  // the values in force there first. It then calls back at once with them.
  LineExtractorConfig start = LineExtractorConfig::__getDefault__();
  toConfig(settings_.extractor, &start);
  start.__toServer__(private_nh_);
  reconfigure_ = std::make_unique<dynamic_reconfigure::Server<LineExtractorConfig>>(private_nh_);
  reconfigure_->setCallback(
      [this](LineExtractorConfig& config, uint32_t level) { onReconfigure(config, level); });

  trigger_sub_ = nh_.subscribe(topics::kTriggerEvents,
                               static_cast<uint32_t>(pairing_options_.max_triggers),
                               &LineExtractorNode::onTrigger, this);
  image_sub_ = it_.subscribe(topics::kImage, static_cast<uint32_t>(options_.image_queue_size),
                             &LineExtractorNode::onImage, this,
                             image_transport::TransportHints(options_.image_transport));
  stage_ready_ = std::make_unique<StageReadyAnnouncer>(
      nh_, "line_extractor",
      std::vector<StageReadyAnnouncer::Input>{
          {image_sub_.getTopic(), [this] { return image_sub_.getNumPublishers(); }},
          {trigger_sub_.getTopic(), [this] { return trigger_sub_.getNumPublishers(); }}});
  // Waiting frames are expired often enough that none waits much past max_wait_s.
  const double period = std::clamp(0.25 * pairing_options_.max_wait_s, 0.01, 0.1);
  timer_ = nh_.createTimer(ros::Duration(period), &LineExtractorNode::onTimer, this);
  // Simulated time stops when its source does (the simulator done, a bag played to its end), and
  // with it the timer above: the last frames would wait for ever. On the wall clock, frames
  // left waiting with no input for max_wait_s are decided with the triggers there are.
  stall_timer_ = nh_.createWallTimer(ros::WallDuration(period), &LineExtractorNode::onStallTimer,
                                     this);
  const std::string what =
      coded_projector_
          ? "coded projector (" + std::to_string(coded_projector_->laser_ids.size()) +
                " sheets, " + (settings_.coded.decoding.decoder == CodedDecoder::kDp ? "dp" : "paper") +
                " decoder)"
          : laserColorName(settings_.extractor.segmentation.color);
  ROS_INFO_STREAM("line_extractor: " << what << " lines in " << image_sub_.getTopic() << " -> "
                                     << lines_pub_.getTopic() << ", laser ids from "
                                     << trigger_sub_.getTopic() << " (max latency "
                                     << pairing_options_.max_latency_s << " s)");
  ROS_INFO_STREAM("line_extractor: settings " << describeSettings(options_.settings));
}

LineExtractorNode::~LineExtractorNode() {
  diagnostics_.reset();  // its tasks read what the rest of this destructor takes down
  // Shutting the callbacks down first waits for those under way (roscpp removes them from the
  // queue under their lock), so none runs on a half-destroyed node.
  image_sub_.shutdown();
  trigger_sub_.shutdown();
  timer_.stop();
  reconfigure_.reset();
  const Stats s = stats();
  ROS_INFO_STREAM("line_extractor: " << s.published << " LaserLine(s); " << s.pairing.frames
                                     << " frame(s) paired by stamp: " << s.pairing.paired
                                     << " with a trigger, " << s.pairing.unknown << " without, "
                                     << s.pairing.triggers_unmatched
                                     << " trigger(s) without a frame; " << s.no_trigger_source
                                     << " frame(s) with no trigger source, " << s.bad_images
                                     << " bad image(s)");
  // The image subscriber drops the oldest image when its queue is full, silently; the triggers
  // tell (the last may come after the camera's last frame).
  if (s.pairing.triggers_unmatched > 1) {
    ROS_WARN_STREAM("line_extractor: " << s.pairing.triggers_unmatched
                                       << " trigger(s) had no image: the camera lost them, or this "
                                          "node fell behind and its queue of "
                                       << options_.image_queue_size
                                       << " image(s) dropped them. A replay keeps every frame at a "
                                          "slower rate (rate:=0.5) or a longer queue "
                                          "(image_queue_size:=100); reconstruct_bag reads each one");
  }
}

LineExtractorNode::Stats LineExtractorNode::stats() const {
  std::lock_guard<std::mutex> lock(pairing_mutex_);
  Stats s = stats_;
  s.pairing = pairing_.pairing().stats();
  return s;
}

void LineExtractorNode::onReconfigure(LineExtractorConfig& config, uint32_t level) {
  (void)level;  // every tunable rebuilds the extractor
  std::lock_guard<std::mutex> lock(extractor_mutex_);
  LineExtractionSettings wanted = settings_;  // the colour stays as read at start-up
  fromConfig(config, &wanted.extractor);
  const std::string coerced = coerceTunables(&wanted.extractor);
  if (!coerced.empty()) ROS_WARN_STREAM("line_extractor: " << coerced);
  try {
    extractor_ = makeFrameLineExtractor(options_.calibration, wanted);
    const std::vector<std::string> changes = settingsChanges(toYaml(settings_), toYaml(wanted));
    settings_ = wanted;
    if (!changes.empty()) {
      std::string text;
      for (const std::string& c : changes) text += (text.empty() ? "" : "; ") + c;
      ROS_INFO_STREAM("line_extractor: settings changed while running: " << text);
      publishSettings(settings_);
    }
  } catch (const std::invalid_argument& e) {
    ROS_WARN_STREAM("line_extractor: new settings rejected (" << e.what()
                                                               << "); the previous ones stay");
  }
  toConfig(settings_.extractor, &config);  // the server publishes what is in force
}

void LineExtractorNode::publishSettings(const LineExtractionSettings& settings) {
  std_msgs::String text;
  text.data = toYaml(settings);
  settings_pub_.publish(text);
}

void LineExtractorNode::takeDecided(std::vector<Pairing::Decided> decided) {
  for (Pairing::Decided& d : decided) ready_.push_back(Ready{std::move(d.frame), std::move(d.trigger)});
}

void LineExtractorNode::onTrigger(const TriggerEvent::ConstPtr& trigger) {
  {
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    last_input_wall_ = ros::WallTime::now();
    takeDecided(pairing_.addTrigger(trigger, trigger->header.stamp.toSec(), trigger->sequence));
  }
  processReady();
}

void LineExtractorNode::onImage(const sensor_msgs::ImageConstPtr& image) {
  const std::string problem = imageProblem(*image);
  if (!problem.empty()) {
    uint64_t held = 0;
    if (warn_bad_image_.due(&held)) {
      ROS_WARN_STREAM("line_extractor: dropped an image on " << image_sub_.getTopic() << ": "
                                                             << problem << heldBack(held));
    }
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    ++stats_.bad_images;
    return;
  }
  const double now_s = ros::Time::now().toSec();
  {
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    last_input_wall_ = ros::WallTime::now();
    if (trigger_sub_.getNumPublishers() == 0 && pairing_.pairing().waitingFrames() == 0 &&
        pairing_.pairing().queuedTriggers() == 0) {
      // Nobody publishes trigger events: waiting for one would only delay the frame.
      ready_.push_back(Ready{image, nullptr});
      ++stats_.no_trigger_source;
      uint64_t held = 0;
      if (warn_no_source_.due(&held)) {
        ROS_WARN_STREAM("line_extractor: nothing publishes "
                        << trigger_sub_.getTopic()
                        << ", so the lines' laser_id is -1 (unknown) and their stamp the image's; "
                           "start the trigger node" << heldBack(held));
      }
    } else {
      takeDecided(pairing_.addFrame(image, image->header.stamp.toSec(), now_s));
    }
  }
  processReady();
}

void LineExtractorNode::onStallTimer(const ros::WallTimerEvent& event) {
  {
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    if (pairing_.pairing().waitingFrames() == 0 ||
        (event.current_real - last_input_wall_).toSec() <= pairing_options_.max_wait_s) {
      return;
    }
    takeDecided(pairing_.flush());
  }
  processReady();
}

void LineExtractorNode::onTimer(const ros::TimerEvent& event) {
  (void)event;
  {
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    takeDecided(pairing_.expire(ros::Time::now().toSec()));
  }
  processReady();
}

void LineExtractorNode::processReady() {
  std::lock_guard<std::mutex> order(process_mutex_);
  for (;;) {
    Ready frame;
    {
      std::lock_guard<std::mutex> lock(pairing_mutex_);
      if (ready_.empty()) return;
      frame = std::move(ready_.front());
      ready_.pop_front();
    }
    std::shared_ptr<const FrameLineExtractor> extractor;
    {
      std::lock_guard<std::mutex> lock(extractor_mutex_);
      extractor = extractor_;
    }
    process(frame, *extractor);
  }
}

void LineExtractorNode::process(const Ready& frame, const FrameLineExtractor& extractor) {
  const sensor_msgs::Image& image = *frame.image;
  LineDetections detections;
  try {
    detections = extractor.extract(toImageMatrix(image), image.encoding);
  } catch (const std::invalid_argument& e) {
    uint64_t held = 0;
    if (warn_bad_encoding_.due(&held)) {
      ROS_WARN_STREAM("line_extractor: dropped an image on "
                      << image_sub_.getTopic() << ": " << e.what()
                      << "; set the camera driver to one of those" << heldBack(held));
    }
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    ++stats_.bad_images;
    return;
  }

  auto lines =
      boost::make_shared<LaserLine>(toFrameLaserLine(detections, image, frame.trigger.get()));
  const int32_t laser_id = lines->laser_id;
  if (!frame.trigger && trigger_sub_.getNumPublishers() > 0) {
    uint64_t held = 0;
    if (warn_unpaired_.due(&held)) {
      ROS_WARN_STREAM("line_extractor: a frame stamped "
                      << image.header.stamp << " has no trigger on " << trigger_sub_.getTopic()
                      << " that started within max_latency_s " << pairing_options_.max_latency_s
                      << " s before it; its laser_id is -1. Raise max_latency_s to cover "
                         "exposure plus image latency, or check the trigger node"
                      << heldBack(held));
    }
  }
  lines_pub_.publish(lines);
  lines_diag_->tick(lines->header.stamp);
  {
    std::lock_guard<std::mutex> lock(pairing_mutex_);
    ++stats_.published;
  }
  if (debug_pub_.getNumSubscribers() > 0) publishDebug(image, detections, laser_id);
}

void LineExtractorNode::publishDebug(const sensor_msgs::Image& image,
                                     const LineDetections& detections, int32_t laser_id) {
  // The frame is readable: it was extracted from.
  cv::Mat picture = drawableImage(toImageMatrix(image), image.encoding);
  std::ostringstream label;
  if (!detections.line_laser_ids.empty()) {
    const auto decoded = std::count_if(detections.line_laser_ids.begin(),
                                       detections.line_laser_ids.end(),
                                       [](int id) { return id >= 0; });
    label << "coded: " << decoded << " of " << detections.lines.size() << " line(s) decoded, "
          << detections.points() << " points";
  } else {
    label << "laser " << laser_id << ": " << detections.lines.size() << " line(s), "
          << detections.points() << " points";
  }
  // Magenta stands out against every laser colour; a coded line takes its sheet's colour.
  drawDetections(&picture, detections, cv::Scalar(255, 0, 255),
                 coded_projector_ ? &*coded_projector_ : nullptr, label.str());
  std_msgs::Header header = image.header;
  debug_pub_.publish(cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, picture)
                         .toImageMsg());
}

}  // namespace scanner
