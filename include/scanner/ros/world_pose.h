// Mobile mapping: where the scanner's base stood at a frame's moment, the one lookup the
// accumulator node and the offline reconstruction (ros/bag_reconstruction.h) both make. The
// navigation watch (core/navigation_watch.h) decides first whether the navigation covers the
// moment at all; then tf2 interpolates world_frame <- base_frame there, never its latest.
#pragma once

#include <memory>
#include <string>

#include "scanner/core/frame_placement.h"
#include "scanner/core/navigation_watch.h"

namespace tf2 {
class BufferCore;
}
namespace nav_msgs {
template <class Allocator>
struct Odometry_;
}

namespace scanner {

// kWait: the navigation (or its tf) has not reached time_s yet; kBefore: time_s is before the
// first navigation sample; kFault: in a gap, jump or backwards stretch. *why (kWait, kFault):
// what the frame waits for or what the navigation did, naming navigation_topic.
WorldPose lookupWorldPose(const NavigationWatch& navigation, const tf2::BufferCore& tf,
                          const std::string& world_frame, const std::string& base_frame,
                          double time_s, const std::string& navigation_topic, std::string* why);

// One sample of the navigation: into the watch, and with tf (a navigation that publishes no tf,
// a replay that leaves the recorded /tf out) its pose into tf as header.frame_id ->
// child_frame_id. A sample the watch ignores (a duplicate, one back in time) stays out of tf too.
NavigationWatch::Sample addOdometry(const nav_msgs::Odometry_<std::allocator<void>>& odometry,
                                    NavigationWatch* navigation, tf2::BufferCore* tf);

// "" when the odometry describes world_frame -> vehicle_frame; else what it describes instead and
// how to fix it (a navigation in another frame: every tf lookup would fail).
std::string odometryFramesProblem(const nav_msgs::Odometry_<std::allocator<void>>& odometry,
                                  const std::string& world_frame,
                                  const std::string& vehicle_frame);

}  // namespace scanner
