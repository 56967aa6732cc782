// The image chain's stages as nodelets, so that they share one manager and camera frames reach
// line extraction without a copy: each runs its node as a ScanStage (scan_stage.h), as its plain
// node's main does. Each nodelet's callbacks run one at a time (getNodeHandle()).
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "scanner/ros/accumulator_node.h"
#include "scanner/ros/line_extractor_node.h"
#include "scanner/ros/scan_stage.h"
#include "scanner/ros/sim_node.h"
#include "scanner/ros/triangulator_node.h"

namespace scanner {

template <class Node, auto Read, const char* Name>
class StageNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    stage_ = std::make_unique<ScanStage<Node>>(Name, getNodeHandle(), getPrivateNodeHandle(), Read);
  }
  std::unique_ptr<ScanStage<Node>> stage_;
};

constexpr char kSimName[] = "scanner_sim";
constexpr char kLineExtractorName[] = "line_extractor";
constexpr char kTriangulatorName[] = "triangulator";
constexpr char kAccumulatorName[] = "accumulator";
using SimNodelet = StageNodelet<SimNode, &readSimNodeOptions, kSimName>;
using LineExtractorNodelet =
    StageNodelet<LineExtractorNode, &readLineExtractorNodeOptions, kLineExtractorName>;
using TriangulatorNodelet =
    StageNodelet<TriangulatorNode, &readTriangulatorNodeOptions, kTriangulatorName>;
using AccumulatorNodelet =
    StageNodelet<AccumulatorNode, &readAccumulatorNodeOptions, kAccumulatorName>;

}  // namespace scanner

PLUGINLIB_EXPORT_CLASS(scanner::SimNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(scanner::LineExtractorNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(scanner::TriangulatorNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(scanner::AccumulatorNodelet, nodelet::Nodelet)
