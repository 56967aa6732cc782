// The simulator as a nodelet, so that its images reach line extraction without a copy.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/sim_node.h"

namespace scanner {

class SimNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    const SimNodeOptions options = readSimNodeOptions(getPrivateNodeHandle());
    node_ = std::make_unique<SimNode>(getNodeHandle(), getPrivateNodeHandle(), options);
  }
  std::unique_ptr<SimNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::SimNodelet, nodelet::Nodelet)
