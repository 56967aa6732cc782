// triangulator: laser lines to per-frame points (see include/scanner/ros/triangulator_node.h).
#include <ros/ros.h>

#include "scanner/ros/triangulator_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "triangulator");
  ros::NodeHandle nh, private_nh("~");
  try {
    const scanner::TriangulatorNodeOptions options =
        scanner::readTriangulatorNodeOptions(private_nh);
    scanner::TriangulatorNode node(nh, private_nh, options);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("triangulator: " << e.what());
    return 1;
  }
  return 0;
}
