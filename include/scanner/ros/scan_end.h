// The end of a scan, which every node of it hears (topics::kScanEnd, latched scanner/ScanEnd):
// the accumulator announces it once the cloud is saved, and any node announces it that cannot go
// on (a refused start, frames the calibration does not fit, a recorder that cannot write). Nodes
// started with the parameter exit_when_done then stop on their own, with no signal from roslaunch:
// the device nodes leave their device safe and exit, the recorder closes its bag, and a process
// of several stages (a nodelet manager) exits once every stage in it has let go (ProcessStop).
#pragma once

#include <functional>
#include <mutex>
#include <string>

#include <ros/ros.h>

#include "scanner/ScanEnd.h"
#include "scanner/ros/params.h"

namespace scanner {

class ScanEndWatch {
 public:
  using Handler = std::function<void(const ScanEnd& end)>;

  // Subscribes to the end. on_end (may be empty) runs once, on a callback thread of nh, for the
  // first end announced by any node, this one included. node_name names this node's
  // announcements.
  ScanEndWatch(ros::NodeHandle nh, std::string node_name, Handler on_end = {});
  ScanEndWatch(const ScanEndWatch&) = delete;
  ScanEndWatch& operator=(const ScanEndWatch&) = delete;

  // Announces the end, latched; only the first announcement of a watch is published.
  void announce(bool complete, const std::string& reason);
  // An end has been heard (or announced here).
  bool ended() const;
  // A node that announces an end and then exits must stay until the others have heard it (its
  // latched message goes with it): until no new node has subscribed for quiet_s, at most max_s.
  void waitUntilHeard(double quiet_s, double max_s) const;

 private:
  void onEnd(const ScanEnd::ConstPtr& end);

  const std::string node_name_;
  const Handler on_end_;
  ros::NodeHandle nh_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
  mutable std::mutex mutex_;  // guards the two flags
  bool announced_ = false;
  bool ended_ = false;
};

// "complete: <reason>" or "ended early by <node>: <reason>", for the log.
std::string describeScanEnd(const ScanEnd& end);

// Announces an end for a node that is not going to exist (a nodelet that refused to start): the
// latched announcement stays published for the life of the process, and a process left with no
// stage holding it (ProcessStop) stops.
void announceScanEndForever(const std::string& node_name, bool complete, const std::string& reason);

// The stop of a process that runs stages of a scan (a nodelet manager; a plain node is a process
// of one): each stage holds it while it runs and lets go when it is done after the scan's end;
// when the last holder lets go after an end, the process stops. A holder destroyed without
// letting go (unloaded, interrupted) only drops its hold. Thread-safe.
class ProcessStop {
 public:
  // What stopping does, unless set: in a nodelet manager, its nodelets unloaded (while ROS
  // works, so that their loaders exit at once) and then ros::requestShutdown(); elsewhere the
  // shutdown alone. A plain node's main sets its own: it stops its loop, so that its node is
  // destroyed while ROS still works.
  static void onStop(std::function<void()> stop);
  static void hold(const void* holder);
  static void letGo(const void* holder);  // done after the end; nothing for a holder not held
  static void drop(const void* holder);   // gone without an end
};

}  // namespace scanner
