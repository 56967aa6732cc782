// The device-to-host clock map from heartbeat exchanges: offset and drift under asymmetric,
// spiky latency; offset only at first; bad exchanges rejected; the window; reset.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include "scanner/core/clock_sync.h"

namespace scanner {
namespace {

// The truth of the simulated exchanges: host = offset + (1 + drift) * device.
struct TrueClock {
  double offset_s = 1234.567;
  double drift_ppm = 40.0;
  double toHost(double device_s) const { return offset_s + (1.0 + drift_ppm * 1e-6) * device_s; }
  uint64_t deviceUsAt(double host_s) const {
    return static_cast<uint64_t>(
        std::llround((host_s - offset_s) / (1.0 + drift_ppm * 1e-6) * 1e6));
  }
};

// Heartbeats every period_s: the request takes `up` to reach the device, which reads its clock at
// once; the reply takes `down` back. Up is uniform 0..3 ms, down exponential with mean 1 ms capped
// at 3 ms (the two directions differ), and 3% of either direction take an extra 50 ms spike.
class ClockSyncSimulation : public ::testing::Test {
 protected:
  double latency(bool up) {
    double s = up ? uniform_(rng_) * 3e-3 : std::min(exponential_(rng_), 3e-3);
    if (spike_(rng_) < 0.03) s += 0.050;
    return s;
  }
  // Feeds `count` exchanges starting at host time start_s; returns the host time after the last.
  double feed(ClockSync& sync, double start_s, int count, double period_s = 0.05) {
    double t = start_s;
    for (int i = 0; i < count; ++i, t += period_s) {
      const double up_s = latency(true), down_s = latency(false);
      const double read_s = t + up_s;
      sync.addExchange(t, truth_.deviceUsAt(read_s), read_s + down_s);
      legs_.push_back({up_s, down_s});
    }
    return t;
  }
  // The largest |toHost - truth| over device times spanning host [from_s, to_s].
  double maxError(const ClockSync& sync, double from_s, double to_s) const {
    double worst = 0.0;
    for (double h = from_s; h <= to_s; h += 0.01) {
      const uint64_t d = truth_.deviceUsAt(h);
      const auto mapped = sync.toHost(d);
      EXPECT_TRUE(mapped.has_value());
      if (!mapped) return INFINITY;
      worst = std::max(worst, std::abs(*mapped - truth_.toHost(d * 1e-6)));
    }
    return worst;
  }

  // The mean of (up - down) / 2 over the fastest `fraction` of the exchanges fed: what a midpoint
  // cannot see, the bias of any estimate from these exchanges.
  double hiddenAsymmetry(double fraction) const {
    std::vector<std::pair<double, double>> legs = legs_;
    std::sort(legs.begin(), legs.end(),
              [](const auto& l, const auto& r) { return l.first + l.second < r.first + r.second; });
    const size_t n = static_cast<size_t>(std::ceil(fraction * legs.size()));
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) sum += 0.5 * (legs[i].first - legs[i].second);
    return sum / n;
  }

  TrueClock truth_;
  std::vector<std::pair<double, double>> legs_;  // up, down of each exchange fed
  std::mt19937 rng_{20240605};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::exponential_distribution<double> exponential_{1.0 / 1e-3};
  std::uniform_real_distribution<double> spike_{0.0, 1.0};
};

TEST_F(ClockSyncSimulation, MapsTheWindowWithinTwoTenthsOfAMillisecondUnderAsymmetricSpikyLatency) {
  ClockSync sync;  // 60 s window, the fastest quarter fitted
  const double start_s = 2000.0;
  const double end_s = feed(sync, start_s, 1200);  // 60 s of 20 Hz heartbeats
  const ClockSyncEstimate& e = sync.estimate();
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.exchanges, 1200u);
  EXPECT_LE(e.used, 300u);
  EXPECT_GE(e.used, 250u);  // a few of the fastest quarter dropped as outliers at most
  const double error_s = maxError(sync, start_s, end_s);
  const double asymmetry_s = hiddenAsymmetry(0.25);
  std::printf(
      "clock sync, 60 s window: max |toHost error| %.1f us (hidden asymmetry of the fastest "
      "quarter %.1f us), drift %.2f ppm (truth 40), residual rms %.1f us, uncertainty "
      "%.1f us\n",
      error_s * 1e6, asymmetry_s * 1e6, e.drift_ppm, e.residual_rms_s * 1e6, e.uncertainty_s * 1e6);
  // What bounds the error: (1) the midpoints' hidden asymmetry, half of up - down over the fitted
  // exchanges, the same sign for all of them (a bias no fit can see): ~0.1 ms in this model;
  // (2) the slope's noise, residual rms / (sqrt(used) * std(device times)) = 0.3 ms / (17 * 17 s)
  // ~ 1 ppm, so 3 ppm at 3 sigma, i.e. 0.09 ms at the window's ends 30 s from its centre.
  // 0.1 + 0.09 ~ 0.2 ms. Measured: 0.155 ms, of which 0.096 ms asymmetry and 2 ppm of drift.
  EXPECT_LT(error_s, 0.2e-3);
  EXPECT_NEAR(e.drift_ppm, 40.0, 3.0);
  EXPECT_LT(e.uncertainty_s, 1.0e-3);  // half the fastest round trips' median
  // The offset is taken at the newest exchange's device time.
  const double device_ref_s = truth_.deviceUsAt(end_s) * 1e-6;
  EXPECT_NEAR(e.offset_s, truth_.toHost(device_ref_s) - device_ref_s, 0.2e-3);
  EXPECT_NEAR(e.round_trip_median_s, 3.0e-3, 1.0e-3);  // all exchanges: about two legs' medians
}

TEST_F(ClockSyncSimulation, KeepsItsPrecisionAtAWallClockEpoch) {
  // A host at CLOCK_REALTIME (1.7e9 s) and a device clock of years of microseconds.
  truth_.offset_s = 1.7e9;
  ClockSync sync;
  const double start_s = 1.7e9 + 3.0e7;
  const double end_s = feed(sync, start_s, 1200);
  const double error_s = maxError(sync, start_s, end_s);
  EXPECT_LT(error_s, 0.2e-3);
  EXPECT_NEAR(sync.estimate().drift_ppm, 40.0, 3.0);
}

TEST_F(ClockSyncSimulation, EstimatesTheOffsetOnlyBeforeMinExchanges) {
  ClockSyncOptions options;
  options.min_exchanges = 8;
  ClockSync sync(options);
  EXPECT_FALSE(sync.toHost(0).has_value());
  EXPECT_FALSE(sync.estimate().valid);

  truth_.drift_ppm = 5000.0;  // large enough that a fitted slope could not hide
  const double start_s = 1300.0;
  feed(sync, start_s, 7);
  ASSERT_TRUE(sync.estimate().valid);
  EXPECT_EQ(sync.estimate().drift_ppm, 0.0);
  EXPECT_EQ(sync.estimate().exchanges, 7u);
  // Offset only: right within the bracket of the fastest exchanges (3 ms) over the 0.35 s fed.
  const uint64_t d = truth_.deviceUsAt(start_s + 0.2);
  EXPECT_NEAR(*sync.toHost(d), truth_.toHost(d * 1e-6), 3e-3);

  feed(sync, start_s + 0.35, 200);  // 10 s more: now the slope is fitted
  EXPECT_NEAR(sync.estimate().drift_ppm, 5000.0, 30.0);
}

TEST(ClockSync, RejectsAReplyBeforeItsRequestAndOverlongRoundTrips) {
  ClockSyncOptions options;
  options.max_round_trip_s = 0.1;
  ClockSync sync(options);
  sync.addExchange(10.0, 5'000'000, 9.999);  // receive < send
  sync.addExchange(10.0, 5'000'000, 10.2);   // round trip 0.2 s > 0.1 s
  EXPECT_EQ(sync.rejected(), 2u);
  EXPECT_FALSE(sync.estimate().valid);
  EXPECT_FALSE(sync.toHost(5'000'000).has_value());

  sync.addExchange(10.0, 5'000'000, 10.002);
  EXPECT_EQ(sync.rejected(), 2u);
  ASSERT_TRUE(sync.toHost(5'000'000).has_value());
  EXPECT_NEAR(*sync.toHost(5'000'000), 10.001, 1e-9);  // the midpoint
  EXPECT_NEAR(*sync.toHost(6'000'000), 11.001, 1e-9);  // no drift yet
  EXPECT_NEAR(sync.estimate().offset_s, 5.001, 1e-9);
  EXPECT_NEAR(sync.estimate().uncertainty_s, 0.001, 1e-9);
}

TEST(ClockSync, ForgetsExchangesOlderThanTheWindow) {
  ClockSyncOptions options;
  options.window_s = 1.0;
  ClockSync sync(options);
  // Ten exchanges with offset 100 s, then 0.5 s later ones with offset 200 s (as if restarted
  // without a backwards jump): after the window, only the new offset remains.
  for (int i = 0; i < 10; ++i) {
    const double t = 0.1 * i;
    sync.addExchange(100.0 + t, static_cast<uint64_t>(t * 1e6), 100.0 + t + 1e-3);
  }
  EXPECT_EQ(sync.estimate().exchanges, 10u);
  for (int i = 0; i < 20; ++i) {
    const double t = 2.0 + 0.1 * i;
    sync.addExchange(200.0 + t, static_cast<uint64_t>(t * 1e6), 200.0 + t + 1e-3);
  }
  EXPECT_EQ(sync.estimate().exchanges, 11u);  // receive times within 1 s of the newest
  EXPECT_NEAR(sync.estimate().offset_s, 200.0005, 1e-6);
  EXPECT_NEAR(sync.estimate().drift_ppm, 0.0, 1e-3);
}

TEST(ClockSync, ResetForgetsEverything) {
  ClockSync sync;
  for (int i = 0; i < 20; ++i) sync.addExchange(50.0 + i, 1'000'000ull * i, 50.0 + i + 0.002);
  ASSERT_TRUE(sync.estimate().valid);
  EXPECT_NEAR(*sync.toHost(3'000'000), 53.001, 1e-9);
  sync.reset();
  EXPECT_FALSE(sync.estimate().valid);
  EXPECT_EQ(sync.estimate().exchanges, 0u);
  EXPECT_FALSE(sync.toHost(3'000'000).has_value());
  // The restarted device's clock starts at 0 again: the new map owes nothing to the old one.
  sync.addExchange(80.0, 1'000, 80.002);
  EXPECT_NEAR(*sync.toHost(1'000), 80.001, 1e-9);
}

TEST(ClockSync, RefusesAnEmptyWindowOrKeepFraction) {
  ClockSyncOptions options;
  options.window_s = 0.0;
  EXPECT_THROW(ClockSync{options}, std::invalid_argument);
  options = ClockSyncOptions();
  options.keep_fraction = 1.5;
  EXPECT_THROW(ClockSync{options}, std::invalid_argument);
  options.keep_fraction = 0.0;
  EXPECT_THROW(ClockSync{options}, std::invalid_argument);
}

}  // namespace
}  // namespace scanner
