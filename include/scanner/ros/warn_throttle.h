// The nodes' log lines that need more than rosconsole: throttled warnings (a bad message is
// logged, but not at the message rate), and lines that must be seen even after ROS shut down.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace scanner {

// Rate-limits one kind of warning on the wall clock. ROS's _THROTTLE macros use ros::Time, which
// in simulated time starts near 0 and would swallow every warning of the first period.
class WarnThrottle {
 public:
  explicit WarnThrottle(double period_s) : period_(std::chrono::duration<double>(period_s)) {}
  // True when the warning is to be logged now; then *suppressed is how many were held back since
  // the last one logged. Thread-safe.
  bool due(uint64_t* suppressed);

 private:
  std::mutex mutex_;
  const std::chrono::duration<double> period_;
  bool logged_ = false;
  std::chrono::steady_clock::time_point last_;
  uint64_t held_back_ = 0;
};

// " (N more like it since the last)", or "" when n is 0: the tail of a throttled warning.
std::string heldBack(uint64_t n);

// Logs a line that must be seen even when ROS has shut down already: a nodelet destroyed after
// its manager's shutdown (Ctrl-C reaches the manager first) saying where its cloud went.
// rosconsole prints nothing after ros::shutdown(), so the line then goes to stderr in its form.
void logInfoAlways(const std::string& text);
void logWarnAlways(const std::string& text);
void logErrorAlways(const std::string& text);

}  // namespace scanner
