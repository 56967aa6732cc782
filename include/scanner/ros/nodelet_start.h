// A nodelet's node, built from the options its private parameters give. A bad parameter or file
// throws from the options reader or the node; a nodelet manager would report only "Failed to load
// nodelet", so the reason is logged here (FATAL, naming the node) and the manager is shut down,
// and with it a launch whose scan needs this stage.
#pragma once

#include <exception>
#include <memory>

#include <ros/ros.h>

namespace scanner {

template <class Node, class Options>
std::unique_ptr<Node> startNodelet(const char* name, const ros::NodeHandle& nh,
                                   const ros::NodeHandle& private_nh,
                                   Options (*read)(const ros::NodeHandle&)) {
  try {
    const Options options = read(private_nh);
    return std::make_unique<Node>(nh, private_nh, options);
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM(name << ": " << e.what());
    ros::requestShutdown();
    return nullptr;
  }
}

}  // namespace scanner
