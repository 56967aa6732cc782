// joint_driver: the joint and its encoder; two threads: the simulator's link needs its callbacks
// while a command waits (see include/scanner/ros/joint_driver_node.h).
#include "scanner/ros/joint_driver_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::JointDriverNode>(argc, argv, "joint_driver",
                                                    &scanner::readJointDriverOptions, 2);
}
