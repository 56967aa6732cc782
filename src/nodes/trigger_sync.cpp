// trigger_sync (see include/scanner/ros/trigger_sync_node.h).
#include "scanner/ros/device_node_main.h"
#include "scanner/ros/trigger_sync_node.h"

int main(int argc, char** argv) {
  return scanner::runDeviceNode<scanner::TriggerSyncNode>(argc, argv, "trigger_sync",
                                                    &scanner::readTriggerSyncOptions);
}
