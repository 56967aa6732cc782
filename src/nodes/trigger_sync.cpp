// trigger_sync: the camera trigger; two threads: the simulator's link needs its callbacks while
// a command waits (see include/scanner/ros/trigger_sync_node.h).
#include "scanner/ros/trigger_sync_node.h"
#include "scanner/ros/scan_stage.h"

int main(int argc, char** argv) {
  return scanner::runNode<scanner::TriggerSyncNode>(argc, argv, "trigger_sync",
                                                    &scanner::readTriggerSyncOptions, 2);
}
