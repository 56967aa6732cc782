// calibration_collector: live camera calibration (see
// include/scanner/ros/calibration_collector_node.h).
#include <ros/ros.h>

#include "scanner/ros/calibration_collector_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "calibration_collector");
  ros::NodeHandle nh, private_nh("~");
  try {
    const scanner::CalibrationCollectorOptions options =
        scanner::readCalibrationCollectorOptions(private_nh);
    scanner::CalibrationCollectorNode node(nh, private_nh, options);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("calibration_collector: " << e.what());
    return 1;
  }
  return 0;
}
