// triangulator: laser lines to per-frame points (see include/scanner/ros/triangulator_node.h).
#include "scanner/ros/triangulator_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::TriangulatorNode>(argc, argv, "triangulator",
                                                     &scanner::readTriangulatorNodeOptions, 1);
}
