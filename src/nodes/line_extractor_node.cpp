// line_extractor: laser lines from camera frames; one thread, so that extraction never competes
// with the callbacks that feed it (see include/scanner/ros/line_extractor_node.h).
#include "scanner/ros/line_extractor_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::LineExtractorNode>(argc, argv, "line_extractor",
                                                      &scanner::readLineExtractorNodeOptions, 1);
}
