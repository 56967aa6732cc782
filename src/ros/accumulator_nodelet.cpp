// accumulator as a nodelet, beside the triangulator in one manager.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/accumulator_node.h"
#include "scanner/ros/nodelet_start.h"

namespace scanner {

class AccumulatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    node_ = startNodelet<AccumulatorNode>("accumulator", getNodeHandle(), getPrivateNodeHandle(),
                                          &readAccumulatorNodeOptions);
  }
  std::unique_ptr<AccumulatorNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::AccumulatorNodelet, nodelet::Nodelet)
