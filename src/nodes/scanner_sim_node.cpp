// scanner_sim: the simulated scanner in place of the hardware (see include/scanner/ros/sim_node.h).
#include "scanner/ros/sim_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::SimNode>(argc, argv, "scanner_sim",
                                            &scanner::readSimNodeOptions, 1);
}
