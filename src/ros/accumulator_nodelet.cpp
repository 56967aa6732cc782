// accumulator as a nodelet, beside the triangulator in one manager.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/accumulator_node.h"

namespace scanner {

class AccumulatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    try {
      const AccumulatorNodeOptions options = readAccumulatorNodeOptions(getPrivateNodeHandle());
      node_ = std::make_unique<AccumulatorNode>(getNodeHandle(), getPrivateNodeHandle(), options);
    } catch (const std::exception& e) {
      NODELET_FATAL_STREAM("accumulator: " << e.what());
      ros::requestShutdown();
    }
  }
  std::unique_ptr<AccumulatorNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::AccumulatorNodelet, nodelet::Nodelet)
