// The main of a node that drives the microcontroller (trigger_sync, laser_controller,
// joint_driver). Ctrl-C and SIGTERM do not shut ROS down at once: the node is destroyed first,
// while its link still works, so that it can leave the device safe (trigger stopped, lasers
// disarmed, joint stopped); then ROS shuts down. A SIGKILL leaves that to the firmware's watchdog.
#pragma once

#include <atomic>
#include <chrono>
#include <csignal>
#include <exception>
#include <thread>

#include <ros/ros.h>

namespace scanner {

inline std::atomic<bool>& deviceNodeStopRequested() {
  static std::atomic<bool> stop{false};
  return stop;
}

// Runs Node(nh, private_nh, read(private_nh)) until SIGINT, SIGTERM or a ROS shutdown.
template <class Node, class Options>
int runDeviceNode(int argc, char** argv, const char* name,
                  Options (*read)(const ros::NodeHandle&)) {
  ros::init(argc, argv, name, ros::init_options::NoSigintHandler);
  auto on_signal = [](int) { deviceNodeStopRequested() = true; };
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ros::NodeHandle nh, private_nh("~");
  try {
    const Options options = read(private_nh);
    {
      Node node(nh, private_nh, options);
      ros::AsyncSpinner spinner(2);  // the simulator's link needs its callbacks while we wait
      spinner.start();
      while (!deviceNodeStopRequested() && ros::ok()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }  // the node leaves the device safe here, with ROS still up
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM(name << ": " << e.what());
    ros::shutdown();
    return 1;
  }
  ros::shutdown();
  return 0;
}

}  // namespace scanner
