// laser_controller (see include/scanner/ros/laser_controller_node.h).
#include "scanner/ros/device_node_main.h"
#include "scanner/ros/laser_controller_node.h"

int main(int argc, char** argv) {
  return scanner::runDeviceNode<scanner::LaserControllerNode>(argc, argv, "laser_controller",
                                                    &scanner::readLaserControllerOptions);
}
