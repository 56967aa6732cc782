// Whether a vehicle's navigation can place a frame taken at a given moment (mobile mapping,
// docs/design.md, "Mobile mapping"). The pose itself comes through tf2 (odom -> vehicle ->
// scanner_base); this watches the navigation's stream (nav/odometry) for what tf2 interpolates
// over silently: a stream that starts after the camera, stops, leaves a gap, jumps, or runs
// backwards in time. A frame between two samples with such a fault between them has no
// trustworthy pose. ROS-free; not thread-safe (the owner serialises).
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {

struct NavigationWatchOptions {
  double max_gap_s = 0.25;       // samples further apart than this leave a gap between them
  double max_speed_m_s = 5.0;    // a step faster than this between two samples is a jump
  double history_s = 120.0;      // faults and samples older than this are forgotten
};

class NavigationWatch {
 public:
  enum class Sample {
    kOk,
    kDuplicate,  // stamped like the newest: ignored
    kBackwards,  // stamped before the newest: ignored, and the stretch it falls in is faulty
    kGap,        // accepted; the stretch since the previous sample is a gap
    kJump,       // accepted; the stretch since the previous sample is a jump
  };
  enum class Query {
    kOk,
    kWait,    // after the newest sample: the navigation is late (or has stopped)
    kBefore,  // before the first sample: the navigation started after the camera
    kFault,   // in a gap, a jump or a stretch a sample went backwards in
  };
  struct Counters {
    uint64_t samples = 0, duplicates = 0, backwards = 0, gaps = 0, jumps = 0;
  };

  // Throws std::invalid_argument for a gap or speed that is not positive.
  explicit NavigationWatch(const NavigationWatchOptions& options = {});

  Sample add(double stamp_s, const Point3& position);
  Query at(double time_s) const;

  bool empty() const { return samples_.empty(); }
  double firstStamp() const { return first_s_; }
  double newestStamp() const { return samples_.empty() ? first_s_ : samples_.back().first; }
  const Counters& counters() const { return counters_; }
  // The fault that makes at(time_s) kFault, described ("a gap of 0.8 s", "a jump of 1.2 m at
  // 60 m/s", "a sample stamped 0.3 s before the newest"); empty when there is none.
  std::string faultAt(double time_s) const;
  // The last fault recorded, described as faultAt does; empty before any.
  const std::string& lastFault() const { return last_fault_; }

 private:
  struct Fault {
    double from_s, to_s;
    std::string what;
  };
  void forget(double now_s);

  NavigationWatchOptions options_;
  std::deque<std::pair<double, Point3>> samples_;  // accepted, in time order
  std::deque<Fault> faults_;
  double first_s_ = 0.0;
  std::string last_fault_;
  Counters counters_;
};

}  // namespace scanner
