// The simulator as a nodelet, so that its images reach line extraction without a copy.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/nodelet_start.h"
#include "scanner/ros/sim_node.h"

namespace scanner {

class SimNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    node_ = startNodelet<SimNode>("scanner_sim", getNodeHandle(), getPrivateNodeHandle(),
                                  &readSimNodeOptions);
  }
  std::unique_ptr<SimNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::SimNodelet, nodelet::Nodelet)
