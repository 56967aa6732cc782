#include "scanner/ros/node_diagnostics.h"

namespace scanner {

NodeDiagnostics::NodeDiagnostics(ros::NodeHandle nh, ros::NodeHandle private_nh,
                                 const std::string& hardware_id)
    // Named by the private namespace: nodelets in one manager would all share its node name.
    : updater_(nh, private_nh, private_nh.getNamespace()) {
  updater_.setHardwareID(hardware_id);
  // The updater publishes at its own period (~diagnostic_period, 1 s); asking often is cheap.
  timer_ = nh.createWallTimer(ros::WallDuration(0.2),
                              [this](const ros::WallTimerEvent&) { updater_.update(); });
}

diagnostic_updater::TopicDiagnostic& NodeDiagnostics::addStream(const std::string& topic,
                                                                double min_hz, double max_hz,
                                                                double max_age_s) {
  rates_.emplace_back(min_hz, max_hz);
  streams_.push_back(std::make_unique<diagnostic_updater::TopicDiagnostic>(
      topic, updater_,
      diagnostic_updater::FrequencyStatusParam(&rates_.back().first, &rates_.back().second, 0.0,
                                               10),
      // (min, max) of the age now - stamp: a little in the future is clock jitter.
      diagnostic_updater::TimeStampStatusParam(-0.05, max_age_s)));
  return *streams_.back();
}

void NodeDiagnostics::add(const std::string& name, Task task) { updater_.add(name, task); }

}  // namespace scanner
