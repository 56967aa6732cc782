#include "scanner/ros/warn_throttle.h"

namespace scanner {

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
