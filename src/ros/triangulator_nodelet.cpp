// triangulator as a nodelet, beside the line extractor and accumulator in one manager.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/triangulator_node.h"
#include "scanner/ros/nodelet_start.h"

namespace scanner {

class TriangulatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    // A scan without triangulation is no scan: a bad option stops the manager, and the launch.
    node_ = startNodelet<TriangulatorNode>("triangulator", getNodeHandle(), getPrivateNodeHandle(),
                                           &readTriangulatorNodeOptions);
  }
  std::unique_ptr<TriangulatorNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::TriangulatorNodelet, nodelet::Nodelet)
