// triangulator as a nodelet, beside the line extractor and accumulator in one manager.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/triangulator_node.h"

namespace scanner {

class TriangulatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    try {
      const TriangulatorNodeOptions options = readTriangulatorNodeOptions(getPrivateNodeHandle());
      node_ = std::make_unique<TriangulatorNode>(getNodeHandle(), getPrivateNodeHandle(), options);
    } catch (const std::exception& e) {
      // A scan without triangulation is no scan: stop the manager, and with it the launch.
      NODELET_FATAL_STREAM("triangulator: " << e.what());
      ros::requestShutdown();
    }
  }
  std::unique_ptr<TriangulatorNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::TriangulatorNodelet, nodelet::Nodelet)
