// A node of the scan, run the same way in a nodelet manager and in a process of its own: built
// from the options its private parameters give, and, with its parameter exit_when_done, letting
// its process stop at the scan's end (scan_end.h).
//
// A bad parameter or file throws from the options reader or the node. The reason is logged
// (FATAL, naming the node) and announced as the scan's end, so that a launch whose scan needs this
// stage stops, with the reason on screen; in a nodelet manager the exception then fails the load,
// which leaves the manager and its other nodelets running until they stop in turn.
#pragma once

#include <atomic>
#include <chrono>
#include <csignal>
#include <exception>
#include <memory>
#include <string>
#include <thread>

#include <ros/ros.h>

#include "scanner/ros/scan_end.h"

namespace scanner {

template <class Node>
class ScanStage {
 public:
  // Throws what read() or Node's constructor throws, after logging and announcing it.
  template <class Options>
  ScanStage(const std::string& name, const ros::NodeHandle& nh, const ros::NodeHandle& private_nh,
            Options (*read)(const ros::NodeHandle&)) {
    bool exit_when_done = false;
    private_nh.param(kExitWhenDoneParam, exit_when_done, false);
    try {
      const Options options = read(private_nh);
      node_ = std::make_unique<Node>(nh, private_nh, options);
    } catch (const std::exception& e) {
      ROS_FATAL_STREAM(name << ": " << e.what());
      announceScanEndForever(name, false, "could not start: " + std::string(e.what()));
      throw;
    }
    ProcessStop::hold(this);
    watch_ = std::make_unique<ScanEndWatch>(nh, name, [this, exit_when_done](const ScanEnd&) {
      if (exit_when_done) ProcessStop::letGo(this);
    });
  }
  ~ScanStage() {
    watch_.reset();
    ProcessStop::drop(this);
  }
  ScanStage(const ScanStage&) = delete;
  ScanStage& operator=(const ScanStage&) = delete;

  Node& node() { return *node_; }

 private:
  std::unique_ptr<Node> node_;
  std::unique_ptr<ScanEndWatch> watch_;
};

namespace detail {
inline std::atomic<bool>& nodeStopRequested() {
  static std::atomic<bool> stop{false};
  return stop;
}
}  // namespace detail

// The main of a node in a process of its own. Ctrl-C and SIGTERM, and the scan's end with
// exit_when_done, do not shut ROS down at once: the node is destroyed first, while ROS still
// works, so that a device node can leave its device safe (trigger stopped, lasers disarmed,
// joint stopped) and the accumulator save and say so; then ROS shuts down. `threads` spin the
// callbacks (1: one at a time, in order).
template <class Node, class Options>
int runNode(int argc, char** argv, const char* name, Options (*read)(const ros::NodeHandle&),
            int threads) {
  ros::init(argc, argv, name, ros::init_options::NoSigintHandler);
  auto on_signal = [](int) { detail::nodeStopRequested() = true; };
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ProcessStop::onStop([] { detail::nodeStopRequested() = true; });
  ros::NodeHandle nh, private_nh("~");
  // The spinner outlives the stage: a device node's last commands wait for replies that come
  // through its callbacks.
  ros::AsyncSpinner spinner(threads);
  spinner.start();
  try {
    ScanStage<Node> stage(name, nh, private_nh, read);
    while (!detail::nodeStopRequested() && ros::ok()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  } catch (const std::exception&) {
    // Logged and announced by the stage. The announcement is latched: give the other nodes a
    // moment to hear it before the process, and its publisher, go.
    ros::WallDuration(1.0).sleep();
    ros::shutdown();
    return 1;
  }
  ros::shutdown();
  return 0;
}

}  // namespace scanner
