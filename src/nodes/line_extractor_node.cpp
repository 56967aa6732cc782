// line_extractor: laser lines from camera frames (see include/scanner/ros/line_extractor_node.h).
#include <ros/ros.h>

#include "scanner/ros/line_extractor_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "line_extractor");
  ros::NodeHandle nh, private_nh("~");
  try {
    const scanner::LineExtractorNodeOptions options =
        scanner::readLineExtractorNodeOptions(private_nh);
    scanner::LineExtractorNode node(nh, private_nh, options);
    ros::spin();  // one thread: extraction never competes with the callbacks that feed it
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("line_extractor: " << e.what());
    return 1;
  }
  return 0;
}
