// The start of a scan waits for its image chain. Each stage (line_extractor, triangulator,
// accumulator) says so on topics::stageReadyTopic (latched std_msgs/String, its name) once every
// one of its inputs has a publisher connected, and trigger_sync, told which stages to wait for, fires
// the camera only when they all have. Without it, a stage loaded after the first exposures (a
// nodelet on a loaded machine, an accumulator that has not yet heard the encoder) misses frames
// that the recording has: the live cloud would lack what a replay of its bag gives.
#pragma once

#include <cstdint>
#include <functional>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <ros/ros.h>

namespace scanner {

class StageReadyAnnouncer {
 public:
  // An input: its topic, and how many publishers its subscriber has connected.
  using Input = std::pair<std::string, std::function<uint32_t()>>;

  // Checks the inputs on the wall clock and announces the stage once they are all connected;
  // after wait_note_s without, logs (once) which have no publisher yet.
  StageReadyAnnouncer(ros::NodeHandle nh, std::string stage, std::vector<Input> inputs,
                      double wait_note_s = 10.0);
  StageReadyAnnouncer(const StageReadyAnnouncer&) = delete;
  StageReadyAnnouncer& operator=(const StageReadyAnnouncer&) = delete;

 private:
  void onTimer(const ros::WallTimerEvent&);

  const std::string stage_;
  const std::vector<Input> inputs_;
  const ros::WallTime started_;
  const double wait_note_s_;
  ros::Publisher pub_;
  ros::WallTimer timer_;
  bool announced_ = false;  // note: the timer's callback only
  bool noted_ = false;
};

// trigger_sync's side: which of the stages it waits for have announced. Thread-safe.
class StageReadyWait {
 public:
  // Waits for the stages named (none: ready at once).
  StageReadyWait(ros::NodeHandle nh, std::vector<std::string> stages);
  StageReadyWait(const StageReadyWait&) = delete;
  StageReadyWait& operator=(const StageReadyWait&) = delete;

  // The stages not heard yet, in the order given (none: ready).
  std::vector<std::string> missing() const;

 private:
  const std::vector<std::string> stages_;
  std::vector<ros::Subscriber> subs_;
  mutable std::mutex mutex_;
  std::set<std::string> heard_;
};

}  // namespace scanner
