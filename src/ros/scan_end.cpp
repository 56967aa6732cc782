#include "scanner/ros/scan_end.h"

#include <signal.h>
#include <unistd.h>

#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include <nodelet/NodeletList.h>
#include <nodelet/NodeletUnload.h>

#include "scanner/ros/topics.h"

namespace scanner {
namespace {

ScanEnd makeScanEnd(const std::string& node_name, bool complete, const std::string& reason) {
  ScanEnd msg;
  msg.header.stamp = ros::Time::now();
  msg.complete = complete;
  msg.node = node_name;
  msg.reason = reason;
  return msg;
}

// The parent of a process, from /proc; -1 when it cannot be read.
pid_t parentOf(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t name_end = stat.rfind(')');  // the command name may hold spaces
  if (name_end == std::string::npos) return -1;
  std::istringstream fields(stat.substr(name_end + 1));
  std::string state;
  pid_t ppid = -1;
  fields >> state >> ppid;
  return ppid;
}

// Tells the roslaunch that started this process that the scan is over, when it started the
// master too. roslaunch ends by itself once every node has exited, but not then: its core
// processes (rosmaster, rosout) keep it waiting. Asked to stop (SIGINT, as Ctrl-C does) it ends at
// once, stopping the core with it.
void endLaunch() {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  if (!ros::master::execute("getPid", args, result, payload, false)) return;
  const pid_t master = static_cast<int>(payload);
  const pid_t launch = getppid();
  if (master > 0 && parentOf(master) == launch) kill(launch, SIGINT);
}

// Stops the process. In a nodelet manager its nodelets are unloaded first, while ROS still works:
// each stops with its messages still going out, and each one's loader hears its bond broken at
// once and exits (rather than seconds later, when the bond times out); then the manager tells its
// launch that the scan is over, and shuts down. Elsewhere, ros::requestShutdown().
void stopProcess() {
  const std::string self = ros::this_node::getName();
  if (!ros::service::exists(self + "/list", false)) {
    ros::requestShutdown();
    return;
  }
  // Not on the caller's thread: that may be a nodelet's, which its unloading waits for.
  std::thread([self] {
    nodelet::NodeletList list;
    if (ros::service::call(self + "/list", list)) {
      for (const std::string& name : list.response.nodelets) {
        nodelet::NodeletUnload unload;
        unload.request.name = name;
        ros::service::call(self + "/unload_nodelet", unload);
      }
    }
    endLaunch();
    ros::requestShutdown();
  }).detach();
}

// The process's stop: its holders, whether an end was heard, and the announcements of nodes that
// are gone.
struct ProcessState {
  std::mutex mutex;
  std::set<const void*> holders;
  bool ended = false;
  bool stopping = false;
  std::function<void()> stop = stopProcess;
  std::vector<ros::Publisher> forever;  // announcements outliving their node
  ros::WallTimer orphan_check;          // stops a process no stage holds
  // A refused start's end is latched by this process's publisher while the launch's other nodes
  // may still be starting: the process stays up a little after it, so that they hear it.
  std::optional<ros::WallTime> refused_at;
  ros::WallTimer grace;
};

constexpr double kRefusedGrace_s = 3.0;

ProcessState& processState() {
  // Never destroyed: its publishers and timer must not outlive roscpp's own statics, which are
  // torn down at exit in an order nobody controls. The process's end reclaims it.
  static ProcessState* state = new ProcessState;
  return *state;
}

// Under state.mutex: stops the process once an end was heard and nothing holds it any more.
void stopIfDone(ProcessState& state) {
  if (!state.ended || !state.holders.empty() || state.stopping) return;
  if (state.refused_at) {
    const double left = kRefusedGrace_s - (ros::WallTime::now() - *state.refused_at).toSec();
    if (left > 0) {
      ros::NodeHandle nh;
      state.grace = nh.createWallTimer(
          ros::WallDuration(left + 0.01),
          [](const ros::WallTimerEvent&) {
            ProcessState& s = processState();
            std::lock_guard<std::mutex> l(s.mutex);
            stopIfDone(s);
          },
          true);
      return;
    }
  }
  state.stopping = true;
  state.stop();
}



}  // namespace

ScanEndWatch::ScanEndWatch(ros::NodeHandle nh, std::string node_name, Handler on_end)
    : node_name_(std::move(node_name)), on_end_(std::move(on_end)), nh_(nh) {
  pub_ = nh_.advertise<ScanEnd>(topics::kScanEnd, 1, true);
  sub_ = nh_.subscribe(topics::kScanEnd, 10, &ScanEndWatch::onEnd, this);
}

void ScanEndWatch::announce(bool complete, const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (announced_) return;
    announced_ = true;
  }
  pub_.publish(makeScanEnd(node_name_, complete, reason));
}

void ScanEndWatch::waitUntilHeard(double quiet_s, double max_s) const {
  const ros::WallTime start = ros::WallTime::now();
  ros::WallTime changed = start;
  uint32_t listeners = pub_.getNumSubscribers();
  while (ros::ok()) {
    const ros::WallTime now = ros::WallTime::now();
    if ((now - changed).toSec() >= quiet_s || (now - start).toSec() >= max_s) return;
    ros::WallDuration(0.05).sleep();
    const uint32_t n = pub_.getNumSubscribers();
    if (n != listeners) {
      listeners = n;
      changed = ros::WallTime::now();
    }
  }
}

bool ScanEndWatch::ended() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ended_;
}

void ScanEndWatch::onEnd(const ScanEnd::ConstPtr& end) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (ended_) return;
    ended_ = true;
  }
  {
    ProcessState& state = processState();
    std::lock_guard<std::mutex> lock(state.mutex);
    state.ended = true;
  }
  if (on_end_) on_end_(*end);
}

std::string describeScanEnd(const ScanEnd& end) {
  if (end.complete) return "complete: " + end.reason;
  return "ended early by " + end.node + ": " + end.reason;
}

void announceScanEndForever(const std::string& node_name, bool complete,
                            const std::string& reason) {
  ProcessState& state = processState();
  ros::NodeHandle nh;  // the global callback queue: it outlives any nodelet's
  ros::Publisher pub = nh.advertise<ScanEnd>(topics::kScanEnd, 1, true);
  pub.publish(makeScanEnd(node_name, complete, reason));
  std::lock_guard<std::mutex> lock(state.mutex);
  state.forever.push_back(pub);
  state.ended = true;
  if (!state.refused_at) state.refused_at = ros::WallTime::now();
  // The stages loaded after this one hear the end and let go; if none is left to, stop here.
  state.orphan_check = nh.createWallTimer(
      ros::WallDuration(1.0),
      [](const ros::WallTimerEvent&) {
        ProcessState& s = processState();
        std::lock_guard<std::mutex> l(s.mutex);
        stopIfDone(s);
      },
      true);
}

void ProcessStop::onStop(std::function<void()> stop) {
  ProcessState& state = processState();
  std::lock_guard<std::mutex> lock(state.mutex);
  state.stop = std::move(stop);
}

void ProcessStop::hold(const void* holder) {
  ProcessState& state = processState();
  std::lock_guard<std::mutex> lock(state.mutex);
  state.holders.insert(holder);
}

void ProcessStop::letGo(const void* holder) {
  ProcessState& state = processState();
  std::lock_guard<std::mutex> lock(state.mutex);
  if (state.holders.erase(holder) == 0) return;
  stopIfDone(state);
}

void ProcessStop::drop(const void* holder) {
  ProcessState& state = processState();
  std::lock_guard<std::mutex> lock(state.mutex);
  state.holders.erase(holder);
}

}  // namespace scanner
