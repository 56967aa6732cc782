// Benchmark player (not a test): replays frames pre-rendered by the simulator at a fixed wall-clock
// rate, with their trigger events and a 200 Hz encoder, into the pipeline's nodelets in the same
// manager (launch/bench_pipeline.launch), and reports what came out of the accumulator: the
// sustained rate, the frames dropped anywhere on the way, and the latency from exposure to the
// accumulated cloud. Wall time throughout (no simulated clock).
//
// Parameters (private): scene, rig (the simulator's files), frames (distinct frames pre-rendered
// round a revolution, 72), rate_hz (41), duration_s (30), report_every_s (0: only the end; else a
// line per period while it plays: the frames lost so far, that period's latency percentiles and
// the manager's resident memory, for a soak: scripts/soak.sh).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>

#include "scanner/ScanProgress.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/params.h"
#include "scanner/ros/topics.h"
#include "scanner/sim/renderer.h"

namespace scanner {

class BenchPlayerNodelet : public nodelet::Nodelet {
 public:
  ~BenchPlayerNodelet() override {
    stop_ = true;
    if (player_.joinable()) player_.join();
    if (encoder_.joinable()) encoder_.join();
  }

 private:
  void onInit() override {
    ros::NodeHandle nh = getNodeHandle();
    ParamReader p(getPrivateNodeHandle());
    scene_ = p.required<std::string>("scene");
    rig_ = p.required<std::string>("rig");
    frames_ = p.integer("frames", 72, 2, 3600);
    rate_hz_ = p.inRange("rate_hz", 41.0, 1.0, 1000.0);
    duration_s_ = p.inRange("duration_s", 30.0, 1.0, 3600.0);
    report_every_s_ = p.inRange("report_every_s", 0.0, 0.0, 3600.0);
    p.rejectUnknown();
    it_ = std::make_unique<image_transport::ImageTransport>(nh);
    image_pub_ = it_->advertise(topics::kImage, 4);
    trigger_pub_ = nh.advertise<TriggerEvent>(topics::kTriggerEvents, 64);
    joint_pub_ = nh.advertise<sensor_msgs::JointState>(topics::kJointStates, 400);
    progress_sub_ =
        nh.subscribe(topics::kScanProgress, 1000, &BenchPlayerNodelet::onProgress, this);
    player_ = std::thread([this] { play(); });
  }

  void onProgress(const ScanProgress::ConstPtr& msg) {
    const double latency_ms = (ros::WallTime::now().toSec() - msg->header.stamp.toSec()) * 1e3;
    std::lock_guard<std::mutex> lock(mutex_);
    last_ = msg;
    if (measuring_) latencies_ms_.push_back(latency_ms);
  }

  // Joint angle of the replayed scan: one distinct frame's step per frame period.
  double angleAt(double t) const { return speed_rad_s_ * (t - t_start_); }

  void play() {
    std::vector<cv::Mat> images;
    std::vector<int> lasers;
    try {
      sim::Renderer renderer(sim::loadScene(scene_), sim::loadRig(rig_));
      NODELET_INFO_STREAM("bench_player: rendering " << frames_ << " frames...");
      for (int i = 0; i < frames_ && !stop_; ++i) {
        sim::FrameSpec spec;
        spec.joint_angle_rad = degToRad(360.0 * i / frames_);
        lasers.push_back(renderer.rig().lasers[i % renderer.rig().lasers.size()].laser.id);
        spec.lasers_on = {lasers.back()};
        images.push_back(renderer.render(spec, sim::PixelFormat::kBgr8, 100 + i));
      }
    } catch (const std::exception& e) {
      NODELET_FATAL_STREAM("bench_player: " << e.what());
      ros::requestShutdown();
      return;
    }
    // Let the pipeline's subscriptions connect.
    ros::WallDuration(2.0).sleep();
    const double period = 1.0 / rate_hz_;
    speed_rad_s_ = degToRad(360.0 / frames_) / period;
    t_start_ = ros::WallTime::now().toSec();
    encoder_ = std::thread([this] { encoderLoop(); });
    ros::WallDuration(0.1).sleep();
    const int total = static_cast<int>(duration_s_ * rate_hz_);
    uint64_t frames_before = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      frames_before = last_ ? last_->frames + last_->dropped_frames : 0;
      measuring_ = true;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const double wall0 = ros::WallTime::now().toSec();
    double copy_ms = 0;
    const int report_every = report_every_s_ > 0
                                 ? std::max(1, static_cast<int>(report_every_s_ * rate_hz_))
                                 : 0;
    size_t reported = 0;  // latencies already reported
    for (int i = 0; i < total && !stop_ && ros::ok(); ++i) {
      if (report_every > 0 && i > 0 && i % report_every == 0) {
        reported = report(i, frames_before, reported);
      }
      std::this_thread::sleep_until(t0 + std::chrono::duration<double>(i * period));
      // Stamped on the schedule, as a hardware-triggered camera's frames are, even when this
      // thread publishes late: the pairing relies on exposures being a period apart.
      const ros::Time now = ros::Time(wall0 + i * period);
      const double exposure_s = 0.0004, latency_s = 0.015;
      const ros::Time start = now - ros::Duration(exposure_s + latency_s);
      auto trigger = boost::make_shared<TriggerEvent>();
      trigger->header.stamp = start;
      trigger->sequence = static_cast<uint64_t>(i);
      trigger->exposure_s = exposure_s;
      trigger->laser_ids = {lasers[i % frames_]};
      trigger_pub_.publish(trigger);
      // A camera driver fills a new message per frame; so does this (the copy is counted).
      const auto c0 = std::chrono::steady_clock::now();
      std_msgs::Header header;
      header.stamp = now;
      header.frame_id = topics::kCameraFrame;
      sensor_msgs::ImagePtr image =
          cv_bridge::CvImage(header, "bgr8", images[i % frames_]).toImageMsg();
      copy_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0)
                     .count();
      image_pub_.publish(image);
    }
    const double played_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // Drain: whatever is still on the way has a second and a half.
    ros::WallDuration(1.5).sleep();
    stop_ = true;
    std::vector<double> lat;
    ScanProgress::ConstPtr last;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      lat = latencies_ms_;
      last = last_;
    }
    std::sort(lat.begin(), lat.end());
    const uint64_t out = last ? last->frames + last->dropped_frames - frames_before : 0;
    const uint64_t accumulated = last ? last->frames : 0;
    std::printf(
        "\nbench_pipeline (nodelets in one manager): played %d frames (1920x1200 bgr8) at %.1f "
        "frames/s for %.1f s\n"
        "  accumulated %lu frames (%lu reached the accumulator, %lu dropped by it); lost on the "
        "way: %ld\n"
        "  latency mid-exposure -> accumulated: median %.1f ms, p95 %.1f ms, max %.1f ms; %zu "
        "frames over 100 ms\n"
        "  the player's own message fill: %.2f ms per frame; the manager's resident memory "
        "%.1f MB\n",
        total, total / played_s, played_s, static_cast<unsigned long>(accumulated),
        static_cast<unsigned long>(out),
        static_cast<unsigned long>(last ? last->dropped_frames : 0),
        static_cast<long>(total) - static_cast<long>(out),
        lat.empty() ? 0 : lat[lat.size() / 2],
        lat.empty() ? 0 : lat[std::min(lat.size() - 1, lat.size() * 95 / 100)],
        lat.empty() ? 0 : lat.back(),
        static_cast<size_t>(lat.end() - std::upper_bound(lat.begin(), lat.end(), 100.0)),
        copy_ms / std::max(1, total), residentMb());
    std::fflush(stdout);
    ros::requestShutdown();
  }

  // The manager's resident memory, MB (/proc/self/statm: the nodelets share its process).
  static double residentMb() {
    std::ifstream statm("/proc/self/statm");
    long total = 0, resident = 0;
    statm >> total >> resident;
    return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1e6;
  }

  // One soak line after `played` frames: the latencies since `from`; returns where they end.
  size_t report(int played, uint64_t frames_before, size_t from) {
    std::vector<double> window;
    uint64_t out = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      window.assign(latencies_ms_.begin() + static_cast<std::ptrdiff_t>(from),
                    latencies_ms_.end());
      from = latencies_ms_.size();
      out = last_ ? last_->frames + last_->dropped_frames - frames_before : 0;
    }
    std::sort(window.begin(), window.end());
    auto at = [&](double q) {
      return window.empty() ? 0.0
                            : window[std::min(window.size() - 1,
                                              static_cast<size_t>(q * window.size()))];
    };
    // Frames still on the way are not lost: about the latency's worth.
    std::printf("soak: %.0f s played, %d frames, %lu through the accumulator; latency median "
                "%.1f ms, p95 %.1f ms, p99 %.1f ms, max %.1f ms; resident %.1f MB\n",
                played / rate_hz_, played, static_cast<unsigned long>(out), at(0.5), at(0.95),
                at(0.99), window.empty() ? 0.0 : window.back(), residentMb());
    std::fflush(stdout);
    return from;
  }

  void encoderLoop() {
    const auto t0 = std::chrono::steady_clock::now();
    const double wall0 = ros::WallTime::now().toSec();
    for (int k = 0; !stop_ && ros::ok(); ++k) {
      std::this_thread::sleep_until(t0 + std::chrono::duration<double>(k * 0.005));
      sensor_msgs::JointState js;
      const double t = wall0 + k * 0.005;  // sampled on the encoder's clock, if published late
      js.header.stamp = ros::Time(t);
      js.name = {topics::kJointName};
      js.position = {std::fmod(angleAt(t), 2 * kPi)};
      joint_pub_.publish(js);
    }
  }

  std::string scene_, rig_;
  int frames_ = 72;
  double rate_hz_ = 41, duration_s_ = 30, report_every_s_ = 0;
  double speed_rad_s_ = 0, t_start_ = 0;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Publisher image_pub_;
  ros::Publisher trigger_pub_, joint_pub_;
  ros::Subscriber progress_sub_;
  std::thread player_, encoder_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  ScanProgress::ConstPtr last_;
  bool measuring_ = false;
  std::vector<double> latencies_ms_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::BenchPlayerNodelet, nodelet::Nodelet)
