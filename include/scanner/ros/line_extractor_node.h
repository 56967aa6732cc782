// line_extractor as a ROS node (and nodelet): camera images in, one scanner/LaserLine per frame
// out, with the laser id and exposure stamp of the trigger event that exposed the frame (paired
// by stamp, include/scanner/core/frame_pairing.h), and a lazily computed debug image.
//
// Topics (relative, include/scanner/ros/topics.h): subscribes camera/image_raw (image_transport)
// and trigger_events; publishes laser_lines and line_extractor/debug_image. The tunables are in
// dynamic_reconfigure (cfg/LineExtractor.cfg) under the node's private namespace.
//
// Threading: the image, trigger, timer and reconfigure callbacks may run on different threads
// (a nodelet manager's pool; the plain node spins on one thread). The pairing state is guarded
// by pairing_mutex_, the current extractor by extractor_mutex_ (reconfigure swaps in a new one,
// a frame keeps the one it started with), and process_mutex_ makes extraction and publishing one
// frame at a time, in frame order.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <dynamic_reconfigure/server.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include "scanner/LineExtractorConfig.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/coded_decoding.h"
#include "scanner/core/calibration.h"
#include "scanner/core/frame_pairing.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/stage_settings.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/stage_ready.h"
#include "scanner/ros/warn_throttle.h"

namespace scanner {

struct LineExtractorNodeOptions {
  // Parameter `calibration` (optional; bag:FILE for a bag's): when its projector is coded, the
  // coloured lines are decoded into its sheets. Without one, the cross-line projector.
  Calibration calibration;
  // The settings (core/stage_settings.h): the defaults for the projector, or with the parameter
  // `settings: bag:FILE` what that bag recorded; then the file the parameter coded_config names;
  // then the parameters of the settings' names (min_signal, sigma_px, max_latency_s, ...).
  ResolvedSettings<LineExtractionSettings> settings;
  int image_queue_size = 4;         // ROS subscriber queue of images
  std::string image_transport = "raw";
};

// Reads and validates the private parameters (the settings' keys, image_queue_size,
// image_transport, calibration, coded_config, settings); throws std::invalid_argument or
// ConfigError naming the parameter, also for unknown ones.
LineExtractorNodeOptions readLineExtractorNodeOptions(const ros::NodeHandle& private_nh);

// Applies the constraints between tunables that their ranges cannot express; returns what it
// changed ("" when nothing), for the log.
std::string coerceTunables(LineExtractorOptions* options);

class LineExtractorNode {
 public:
  // Builds the extractor (throws std::invalid_argument for impossible options), subscribes and
  // advertises.
  LineExtractorNode(ros::NodeHandle nh, ros::NodeHandle private_nh,
                    const LineExtractorNodeOptions& options);
  ~LineExtractorNode();
  LineExtractorNode(const LineExtractorNode&) = delete;
  LineExtractorNode& operator=(const LineExtractorNode&) = delete;

  // Pairing counts since start, plus the frames the node itself decided or dropped.
  struct Stats {
    FramePairingStats pairing;
    uint64_t no_trigger_source = 0;  // frames passed on at once: nobody publishes triggers
    uint64_t bad_images = 0;         // dropped: unreadable encoding or size
    uint64_t published = 0;          // LaserLine messages
  };
  Stats stats() const;

 private:
  struct Ready {
    sensor_msgs::ImageConstPtr image;
    TriggerEvent::ConstPtr trigger;  // null: unknown
  };

  void onImage(const sensor_msgs::ImageConstPtr& image);
  void onTrigger(const TriggerEvent::ConstPtr& trigger);
  void onTimer(const ros::TimerEvent& event);
  void onStallTimer(const ros::WallTimerEvent& event);
  void onReconfigure(LineExtractorConfig& config, uint32_t level);
  using Pairing = FrameTriggerQueue<sensor_msgs::ImageConstPtr, TriggerEvent::ConstPtr>;
  // Under pairing_mutex_: moves decided frames, with their trigger messages, to ready_.
  void takeDecided(std::vector<Pairing::Decided> decided);
  // Extracts and publishes every ready frame, in order.
  void processReady();
  void process(const Ready& frame, const FrameLineExtractor& extractor);
  void publishDebug(const sensor_msgs::Image& image, const LineDetections& detections,
                    int32_t laser_id);
  void publishSettings(const LineExtractionSettings& settings);

  const LineExtractorNodeOptions options_;
  ros::NodeHandle nh_, private_nh_;
  image_transport::ImageTransport it_;
  image_transport::Subscriber image_sub_;
  image_transport::Publisher debug_pub_;
  ros::Subscriber trigger_sub_;
  ros::Publisher lines_pub_;
  ros::Timer timer_;
  ros::WallTimer stall_timer_;

  std::mutex extractor_mutex_;
  std::shared_ptr<const FrameLineExtractor> extractor_;  // guarded by extractor_mutex_
  LineExtractionSettings settings_;                 // the last good settings, likewise
  std::optional<CodedProjector> coded_projector_;   // for drawing the sheets' colours
  ros::Publisher settings_pub_;
  std::unique_ptr<dynamic_reconfigure::Server<LineExtractorConfig>> reconfigure_;

  const FramePairingOptions pairing_options_;  // the settings' (not reconfigured)
  mutable std::mutex pairing_mutex_;  // guards everything down to stats_
  Pairing pairing_;
  std::deque<Ready> ready_;
  Stats stats_;
  ros::WallTime last_input_wall_;  // the last image or trigger

  std::mutex process_mutex_;

  WarnThrottle warn_bad_image_{5.0}, warn_bad_encoding_{5.0}, warn_unpaired_{5.0};
  WarnThrottle warn_no_source_{30.0};

  // Its timer reads the subscribers above.
  std::unique_ptr<StageReadyAnnouncer> stage_ready_;
  // Last, so that it stops first: its timer calls the tasks, which read the members above.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* lines_diag_ = nullptr;
};

}  // namespace scanner
