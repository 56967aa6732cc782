// calibration_collector: live camera calibration (see
// include/scanner/ros/calibration_collector_node.h).
#include "scanner/ros/calibration_collector_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::CalibrationCollectorNode>(
      argc, argv, "calibration_collector", &scanner::readCalibrationCollectorOptions, 1);
}
