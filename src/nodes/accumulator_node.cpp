// accumulator: the 360-degree cloud (see include/scanner/ros/accumulator_node.h).
#include <csignal>

#include <ros/ros.h>

#include "scanner/ros/accumulator_node.h"

namespace {
// SIGTERM as well as SIGINT ends the spin, so the destructor saves what the scan has.
void onSignal(int) { ros::requestShutdown(); }
}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "accumulator", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  ros::NodeHandle nh, private_nh("~");
  try {
    const scanner::AccumulatorNodeOptions options =
        scanner::readAccumulatorNodeOptions(private_nh);
    scanner::AccumulatorNode node(nh, private_nh, options);
    // Two threads: a save requested on the service waits for the worker, not for the stream.
    ros::AsyncSpinner spinner(2);
    spinner.start();
    ros::waitForShutdown();
    spinner.stop();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("accumulator: " << e.what());
    return 1;
  }
  return 0;
}
