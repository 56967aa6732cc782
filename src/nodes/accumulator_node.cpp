// accumulator: the 360-degree cloud; two threads, so that a save asked for on the service waits
// for the worker, not for the stream (see include/scanner/ros/accumulator_node.h).
#include "scanner/ros/accumulator_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::AccumulatorNode>(argc, argv, "accumulator",
                                                    &scanner::readAccumulatorNodeOptions, 2);
}
