// Maps a device's microsecond clock to the host's clock from request/reply exchanges, robustly to
// the link's latency jitter. ROS-free.
//
// Each exchange brackets the device's reading: the host sent at host_send_s, the device read its
// clock (device_us) and the host received the reply at host_receive_s, so the device's instant lies
// in [send, receive] of host time. A long round trip means a wide bracket and is mostly queueing
// delay, so only the exchanges with the shortest round trips are trusted: within the window, the
// fastest `keep_fraction` of them are fitted with a straight line host = a + b * device (offset and
// drift), weighted evenly. Outliers beyond 3 robust sigmas of that fit are dropped and it is fitted
// again. Before `min_exchanges` have arrived, only the offset is estimated (drift 0).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>

namespace scanner {

struct ClockSyncOptions {
  double window_s = 60.0;        // exchanges older than this (host time) are forgotten
  double keep_fraction = 0.25;   // the fastest round trips used in the fit
  size_t min_exchanges = 8;      // before this many, offset only
  double max_round_trip_s = 0.5; // longer exchanges are ignored altogether
  size_t max_exchanges = 2000;   // kept in the window at most (the oldest go first)
};

struct ClockSyncEstimate {
  bool valid = false;
  double offset_s = 0.0;       // host - device at the reference device time
  double drift_ppm = 0.0;      // (host rate / device rate - 1) * 1e6
  double residual_rms_s = 0.0; // RMS of the fitted exchanges' midpoints about the line
  double uncertainty_s = 0.0;  // half the median round trip of the fitted exchanges: the bound
                               // on the error of a symmetric-latency assumption
  double round_trip_median_s = 0.0;  // of all exchanges in the window
  size_t exchanges = 0;        // in the window
  size_t used = 0;             // in the final fit
};

class ClockSync {
 public:
  // Throws std::invalid_argument for a non-positive window or keep_fraction outside (0, 1].
  explicit ClockSync(const ClockSyncOptions& options = ClockSyncOptions());

  // One exchange. An exchange with receive < send, or a round trip beyond max_round_trip_s, is
  // counted as rejected and not used. Refits.
  void addExchange(double host_send_s, uint64_t device_us, double host_receive_s);

  // The host time of a device instant; empty before the first usable exchange.
  std::optional<double> toHost(uint64_t device_us) const;

  const ClockSyncEstimate& estimate() const { return estimate_; }
  uint64_t rejected() const { return rejected_; }
  // Forgets every exchange (the device restarted: its clock jumped back).
  void reset();

 private:
  struct Exchange {
    double send_s, receive_s;
    uint64_t device_us;
  };
  void refit();

  ClockSyncOptions options_;
  std::deque<Exchange> exchanges_;
  uint64_t reference_us_ = 0;  // device time origin of the fit (keeps doubles precise)
  double a_ = 0.0, b_ = 1.0;   // host = a + b * (device - reference) seconds
  ClockSyncEstimate estimate_;
  uint64_t rejected_ = 0;
};

}  // namespace scanner
