// The scanner simulator as a ROS node (and nodelet): it owns simulated time (/clock), turns the
// joint, renders the frame each trigger asks for with the lasers that are on, and publishes the
// image, camera_info, the encoder's joint state, what the lasers emitted and the ground truth.
// In firmware mode the device nodes drive the firmware inside it: at the scan's end (scan_end.h)
// its process waits for them to leave the device (up to kDeviceLeaveWait_s), so that they stop
// their device's trigger, lasers and joint as on hardware before the simulator goes.
#pragma once

#include <atomic>
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <chrono>

#include <image_transport/image_transport.h>
#include <tf2_ros/transform_broadcaster.h>
#include <ros/ros.h>

#include "scanner/TriggerEvent.h"
#include "scanner/core/calibration.h"
#include "scanner/ros/node_diagnostics.h"
#include "scanner/ros/scan_end.h"
#include "scanner/ros/stage_ready.h"
#include "scanner/sim/navigation_model.h"

namespace scanner {

namespace sim {
struct Trajectory;
struct NavigationSample;
class Renderer;
class SimDevice;
struct SimExposure;
enum class PixelFormat;
}

struct SimNodeOptions {
  std::string scene_path;            // required: scene YAML
  std::string rig_path;              // required: rig YAML
  std::string encoding = "bgr8";     // image encoding (bgr8, mono8, bayer_rggb8, ...16)
  // internal: drives itself; external: renders the trigger events it is sent; firmware: the
  // microcontroller's firmware runs inside (sim/sim_device.h) and trigger_sync, laser_controller
  // and joint_driver drive it over the simulated serial links (topics::simDeviceTopic).
  std::string trigger_mode = "internal";
  double frame_rate_hz = 20.0;       // internal mode, in simulated time
  double speed_deg_s = 10.0;         // joint speed
  double start_angle_deg = 0.0;
  double revolutions = 1.0;          // then stop turning; 0: turn for ever
  double start_delay_s = 1.0;        // simulated seconds at rest before the joint starts
  double clock_step_s = 0.001;       // /clock resolution
  double max_real_time_factor = 1.0; // simulated time never runs faster than this; 0: no limit
  double image_latency_s = 0.015;    // readout and transfer: image stamp = exposure end + this
  bool noise = true;
  int seed = 1;
  std::string truth_dir;             // "": no files; else calibration.yaml and frames.csv there
  std::string frames_dir;            // "": no files; else every frame as PNG there
  bool shutdown_when_done = false;   // node only: exit once the revolutions are done
  bool lasers = true;                // internal trigger: false fires none (calibration images)
  std::string camera_frame = "camera_optical";
  // firmware mode: the device's clock and links (sim::SimDeviceOptions).
  double device_clock_offset_s = 1000.0;
  double device_clock_drift_ppm = 40.0;
  double link_latency_s = 0.0005;
  double link_jitter_s = 0.002;
  // Each frame takes at least this long on the wall clock, as on a slow or loaded machine
  // (simulated time stands still meanwhile): the tests of slow simulations set it. 0: as fast
  // as it renders.
  double min_frame_wall_s = 0.0;
  // The process stops at the scan's end (scan_end.h): then the frame being rendered is given up
  // and no more are, so that the firmware answers the device nodes leaving it at once.
  bool exit_when_done = false;
  // Mobile mapping (docs/design.md, "Mobile mapping"): "" is a static scan. Else the scanner's
  // base moves along this trajectory file from the first frame on (the scan lasts as long as
  // the trajectory; revolutions must be 0), and a navigation stream reports the vehicle's pose
  // with the errors of navigation_path ("": none) on nav/odometry and tf odom_frame ->
  // vehicle_frame; the truth goes to nav/truth. Internal trigger only.
  std::string trajectory_path;
  std::string navigation_path;
  // A static scan from another place: the scanner's base in the scene, a mount file's format
  // (translation_m, rpy_deg), as a file or as the YAML text itself ("{translation_m: [4, 0, 0],
  // rpy_deg: [0, 0, 0]}"); "": the scene's origin. Not with a trajectory.
  std::string base_pose;
  Rigid3 scene_T_base = Rigid3::Identity();  // read from it
  std::string odom_frame = "odom";
  std::string vehicle_frame = "vehicle";
  // > 0: the joint swings back and forth over this many degrees from start_angle_deg at
  // speed_deg_s (a mobile scan's sweep) instead of turning on.
  double sweep_deg = 0.0;
  // Internal trigger: simulated time starts only once these stages have announced that their
  // inputs are connected (stage_ready.h), so that the chain has every frame, the first too.
  std::vector<std::string> wait_for_stages;
};

// Reads and validates the private parameters; throws std::invalid_argument naming the parameter.
SimNodeOptions readSimNodeOptions(const ros::NodeHandle& private_nh);

class SimNode {
 public:
  // Loads scene and rig (throws ConfigError naming the file and key) and starts the clock thread.
  // private_nh names its diagnostics.
  SimNode(ros::NodeHandle nh, ros::NodeHandle private_nh, const SimNodeOptions& options);
  // Stops the clock thread, giving up a frame it is rendering.
  ~SimNode();
  SimNode(const SimNode&) = delete;
  SimNode& operator=(const SimNode&) = delete;

  bool done() const { return done_; }

 private:
  void loop();
  void onTrigger(const TriggerEvent::ConstPtr& trigger);
  double jointAngleAt(double t) const;
  void publishEncoder(double t);
  void renderAndPublish(uint64_t sequence, double exposure_start, double exposure_s,
                        const std::vector<int>& lasers,
                        const std::vector<double>& power_percent = {});
  void publishNavigation(double t);  // mobile: the samples due at t, the truth's at once
  void finishMobile();               // mobile: the trajectory ended; announces the scan's end
  void startDevice();
  void stepDevice(double t);  // firmware mode: one clock step of the device and its links
  // Firmware mode, after the scan's end: lets the process stop once no device node is linked.
  void onLeaveTimer(const ros::WallTimerEvent& event);

  SimNodeOptions options_;
  ros::NodeHandle nh_;
  std::unique_ptr<sim::Renderer> renderer_;
  sim::PixelFormat format_;  // options_.encoding, parsed once
  Calibration truth_;
  std::string frame_stem_;
  image_transport::ImageTransport it_;
  image_transport::Publisher image_pub_;
  ros::Publisher info_pub_, joint_pub_, clock_pub_, laser_pub_, truth_pub_, trigger_pub_;
  ros::Subscriber trigger_sub_;
  std::ofstream truth_csv_;

  // firmware mode. note: device_ is used by the clock thread only; the link callbacks queue.
  std::unique_ptr<sim::SimDevice> device_;
  std::vector<ros::Subscriber> link_subs_;
  std::vector<ros::Publisher> link_pubs_;
  std::mutex link_mutex_;
  std::deque<std::pair<uint8_t, std::vector<uint8_t>>> link_in_;
  std::deque<sim::SimExposure> exposures_;  // ended, waiting for their image's readout
  std::unique_ptr<ScanEndWatch> end_watch_;
  ros::WallTimer leave_timer_;
  ros::WallTime end_heard_;
  std::atomic<bool> end_seen_{false};
  std::atomic<bool> give_up_frames_{false};  // the scan ended or the node stops: render no more

  // Triggers from the callback threads, consumed by the clock thread.
  std::mutex trigger_mutex_;
  std::deque<TriggerEvent::ConstPtr> triggers_;

  double t_end_ = 0.0;  // simulated time at which the joint stops (mobile: the trajectory ends)

  // Mobile mapping. note: the clock thread alone uses them after construction.
  std::unique_ptr<StageReadyWait> stages_;
  std::unique_ptr<sim::Trajectory> trajectory_;
  std::vector<sim::NavigationSample> navigation_;
  double navigation_latency_s_ = 0.0;
  double navigation_time_offset_s_ = 0.0;
  sim::NavigationErrors::Faults navigation_faults_;
  bool stepped_back_ = false;  // the backwards fault's sample has gone
  size_t next_navigation_ = 0, next_truth_ = 0;
  ros::Publisher nav_pub_, nav_truth_pub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  std::ofstream vehicle_truth_csv_, base_truth_csv_;
  std::chrono::steady_clock::time_point last_render_wall_;
  std::atomic<uint64_t> frames_{0};  // rendered (the clock thread counts, diagnostics read)
  std::atomic<bool> done_{false};
  std::atomic<bool> stop_{false};
  std::thread thread_;

  // Last, so that it stops first: its tasks read the members above.
  std::unique_ptr<NodeDiagnostics> diagnostics_;
  diagnostic_updater::TopicDiagnostic* image_diag_ = nullptr;
};

}  // namespace scanner
