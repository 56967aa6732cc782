// joint_driver (see include/scanner/ros/joint_driver_node.h).
#include "scanner/ros/device_node_main.h"
#include "scanner/ros/joint_driver_node.h"

int main(int argc, char** argv) {
  return scanner::runDeviceNode<scanner::JointDriverNode>(argc, argv, "joint_driver",
                                                    &scanner::readJointDriverOptions);
}
