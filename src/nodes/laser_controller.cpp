// laser_controller: the lasers' schedule, power and arming; two threads: the simulator's link
// needs its callbacks while a command waits (see include/scanner/ros/laser_controller_node.h).
#include "scanner/ros/laser_controller_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::LaserControllerNode>(argc, argv, "laser_controller",
                                                        &scanner::readLaserControllerOptions, 2);
}
