#include "scanner/ros/stage_ready.h"

#include <std_msgs/String.h>

#include "scanner/ros/topics.h"

namespace scanner {

StageReadyAnnouncer::StageReadyAnnouncer(ros::NodeHandle nh, std::string stage,
                                         std::vector<Input> inputs, double wait_note_s)
    : stage_(std::move(stage)),
      inputs_(std::move(inputs)),
      started_(ros::WallTime::now()),
      wait_note_s_(wait_note_s) {
  pub_ = nh.advertise<std_msgs::String>(topics::stageReadyTopic(stage_), 1, /*latch=*/true);
  // On the wall clock: simulated time may not run until the camera does.
  timer_ = nh.createWallTimer(ros::WallDuration(0.05), &StageReadyAnnouncer::onTimer, this);
}

void StageReadyAnnouncer::onTimer(const ros::WallTimerEvent&) {
  if (announced_) return;
  std::string missing;
  for (const Input& input : inputs_) {
    if (input.second() == 0) missing += (missing.empty() ? "" : ", ") + input.first;
  }
  if (missing.empty()) {
    std_msgs::String name;
    name.data = stage_;
    pub_.publish(name);
    announced_ = true;
    timer_.stop();
    return;
  }
  if (!noted_ && (ros::WallTime::now() - started_).toSec() >= wait_note_s_) {
    noted_ = true;
    ROS_INFO_STREAM(stage_ << ": no publisher yet on " << missing << " (the trigger waits for "
                           "this stage before it fires the camera; is the camera driver or the "
                           "stage before this one running?)");
  }
}

StageReadyWait::StageReadyWait(ros::NodeHandle nh, std::vector<std::string> stages)
    : stages_(std::move(stages)) {
  for (const std::string& stage : stages_) {
    subs_.push_back(nh.subscribe<std_msgs::String>(
        topics::stageReadyTopic(stage), 1, [this, stage](const std_msgs::String::ConstPtr&) {
          std::lock_guard<std::mutex> lock(mutex_);
          heard_.insert(stage);
        }));
  }
}

std::vector<std::string> StageReadyWait::missing() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out;
  for (const std::string& s : stages_) {
    if (!heard_.count(s)) out.push_back(s);
  }
  return out;
}

}  // namespace scanner
