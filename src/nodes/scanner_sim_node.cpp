// scanner_sim: the simulated scanner in place of the hardware (see include/scanner/ros/sim_node.h).
#include <ros/ros.h>

#include "scanner/ros/sim_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "scanner_sim");
  ros::NodeHandle nh, private_nh("~");
  try {
    const scanner::SimNodeOptions options = scanner::readSimNodeOptions(private_nh);
    scanner::SimNode node(nh, private_nh, options);
    ros::AsyncSpinner spinner(1);
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("scanner_sim: " << e.what());
    return 1;
  }
  return 0;
}
