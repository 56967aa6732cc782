// One diagnostic_updater per node, the way every node of the suite reports (on /diagnostics):
// rate and stamp monitors of the streams it publishes, and tasks of its own (counters, the device
// link). Updated from a wall-clock timer, so the reports go on while simulated time stands still.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/publisher.h>
#include <ros/ros.h>

namespace scanner {

class NodeDiagnostics {
 public:
  using Task = std::function<void(diagnostic_updater::DiagnosticStatusWrapper&)>;

  // hardware_id: what the node drives or reads ("serial /dev/ttyACM0", "simulator", "none").
  NodeDiagnostics(ros::NodeHandle nh, ros::NodeHandle private_nh, const std::string& hardware_id);
  NodeDiagnostics(const NodeDiagnostics&) = delete;
  NodeDiagnostics& operator=(const NodeDiagnostics&) = delete;

  // A monitor of a published stream, reported as "<topic> topic status": WARN outside
  // [min_hz, max_hz] over the last 10 reports, and stamps older than max_age_s or in the future.
  // tick() it with each message's stamp. The reference stays valid for the object's life.
  diagnostic_updater::TopicDiagnostic& addStream(const std::string& topic, double min_hz,
                                                 double max_hz, double max_age_s);
  // A task reported as "<node>: <name>"; it runs on the timer's thread.
  void add(const std::string& name, Task task);
  // No task runs once this returns (a running one is waited for); the streams' monitors may
  // still be ticked. For a node taking down what its tasks read.
  void stop() { timer_.stop(); }

 private:
  diagnostic_updater::Updater updater_;
  std::deque<std::pair<double, double>> rates_;  // the monitors point at these
  std::deque<std::unique_ptr<diagnostic_updater::TopicDiagnostic>> streams_;
  ros::WallTimer timer_;
};

}  // namespace scanner
