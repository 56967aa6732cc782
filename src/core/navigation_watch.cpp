#include "scanner/core/navigation_watch.h"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace scanner {

NavigationWatch::NavigationWatch(const NavigationWatchOptions& options) : options_(options) {
  if (!(options_.max_gap_s > 0) || !(options_.max_speed_m_s > 0) || !(options_.history_s > 0)) {
    throw std::invalid_argument("navigation watch: max_gap_s, max_speed_m_s and history_s must "
                                "be positive");
  }
}

NavigationWatch::Sample NavigationWatch::add(double stamp_s, const Point3& position) {
  ++counters_.samples;
  if (samples_.empty()) {
    first_s_ = stamp_s;
    samples_.emplace_back(stamp_s, position);
    return Sample::kOk;
  }
  const auto& [newest_s, newest_p] = samples_.back();
  if (stamp_s == newest_s) {
    ++counters_.duplicates;
    return Sample::kDuplicate;
  }
  std::ostringstream what;
  what << std::fixed << std::setprecision(3);
  if (stamp_s < newest_s) {
    // tf2 keeps it and interpolates through it: the stretch between its neighbours is faulty.
    ++counters_.backwards;
    const auto after = std::upper_bound(
        samples_.begin(), samples_.end(), stamp_s,
        [](double t, const std::pair<double, Point3>& s) { return t < s.first; });
    const double from = after == samples_.begin() ? stamp_s : std::prev(after)->first;
    what << "a sample stamped " << stamp_s << " s, " << newest_s - stamp_s
         << " s before the newest (the navigation ran backwards in time)";
    faults_.push_back({from, after == samples_.end() ? newest_s : after->first, what.str()});
    last_fault_ = what.str();
    return Sample::kBackwards;
  }
  const double dt = stamp_s - newest_s;
  const double step = (position - newest_p).norm();
  Sample result = Sample::kOk;
  if (dt > options_.max_gap_s) {
    ++counters_.gaps;
    what << "a gap of " << dt << " s in the navigation (from " << newest_s << " s)";
    faults_.push_back({newest_s, stamp_s, what.str()});
    last_fault_ = what.str();
    result = Sample::kGap;
  } else if (step > options_.max_speed_m_s * dt) {
    ++counters_.jumps;
    what << "a jump of " << step << " m in " << dt << " s in the navigation (at " << stamp_s
         << " s)";
    faults_.push_back({newest_s, stamp_s, what.str()});
    last_fault_ = what.str();
    result = Sample::kJump;
  }
  samples_.emplace_back(stamp_s, position);
  forget(stamp_s);
  return result;
}

void NavigationWatch::forget(double now_s) {
  const double keep = now_s - options_.history_s;
  while (samples_.size() > 2 && samples_[1].first < keep) samples_.pop_front();
  while (!faults_.empty() && faults_.front().to_s < keep) faults_.pop_front();
}

NavigationWatch::Query NavigationWatch::at(double time_s) const {
  if (samples_.empty() || time_s > samples_.back().first) return Query::kWait;
  if (time_s < first_s_) return Query::kBefore;
  return faultAt(time_s).empty() ? Query::kOk : Query::kFault;
}

std::string NavigationWatch::faultAt(double time_s) const {
  for (const Fault& f : faults_) {
    if (time_s > f.from_s && time_s < f.to_s) return f.what;
  }
  return {};
}

}  // namespace scanner
