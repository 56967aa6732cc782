#include "scanner/ros/warn_throttle.h"

#include <cstdio>

#include <ros/ros.h>

namespace scanner {
namespace {

enum class Level { kInfo, kWarn, kError };

// roscpp's shutdown() shuts rosconsole down first and clears ros::ok() only later: in between
// (a Ctrl-C racing a nodelet's unload) ROS_WARN prints nothing, so the line goes to stderr.
void logAlways(Level level, const std::string& text) {
  if (ros::ok() && !ros::isShuttingDown()) {
    switch (level) {
      case Level::kInfo: ROS_INFO_STREAM(text); break;
      case Level::kWarn: ROS_WARN_STREAM(text); break;
      case Level::kError: ROS_ERROR_STREAM(text); break;
    }
    return;
  }
  static const char* kTags[] = {"INFO", "WARN", "ERROR"};
  static const char* kColours[] = {"", "\033[33m", "\033[31m"};
  const int i = static_cast<int>(level);
  std::fprintf(stderr, "%s[ %s] [%.9f]: %s%s\n", kColours[i], kTags[i],
               ros::WallTime::now().toSec(), text.c_str(), i > 0 ? "\033[0m" : "");
}

}  // namespace

void logInfoAlways(const std::string& text) { logAlways(Level::kInfo, text); }
void logWarnAlways(const std::string& text) { logAlways(Level::kWarn, text); }
void logErrorAlways(const std::string& text) { logAlways(Level::kError, text); }

std::string heldBack(uint64_t n) {
  return n == 0 ? "" : " (" + std::to_string(n) + " more like it since the last)";
}

bool WarnThrottle::due(uint64_t* suppressed) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (logged_ && now - last_ < period_) {
    ++held_back_;
    return false;
  }
  logged_ = true;
  last_ = now;
  *suppressed = held_back_;
  held_back_ = 0;
  return true;
}

}  // namespace scanner
