// line_extractor as a nodelet, so that camera frames reach it without a copy.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/line_extractor_node.h"
#include "scanner/ros/nodelet_start.h"

namespace scanner {

class LineExtractorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    // getNodeHandle() serialises this nodelet's callbacks; the node is safe without that too.
    node_ = startNodelet<LineExtractorNode>("line_extractor", getNodeHandle(),
                                            getPrivateNodeHandle(), &readLineExtractorNodeOptions);
  }
  std::unique_ptr<LineExtractorNode> node_;
};

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::LineExtractorNodelet, nodelet::Nodelet)
