#include "scanner/core/clock_sync.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanner/core/geometry.h"

namespace scanner {
namespace {

// Fewer than this many fastest exchanges make a poor line even when keep_fraction of the window
// is smaller (a window of 8 keeps 2 at 0.25): the fit takes at least this many.
constexpr size_t kMinKept = 4;
// A robust sigma of zero (every midpoint on the line) must not drop everything that is off by a
// rounding error.
constexpr double kMinRobustSigma_s = 1e-9;

double median(const std::vector<double>& values) { return medianOf(values, 0.0); }

}  // namespace

ClockSync::ClockSync(const ClockSyncOptions& options) : options_(options) {
  if (!(options_.window_s > 0.0)) {
    throw std::invalid_argument(
        "ClockSync: window_s must be > 0 (seconds of exchanges kept), got " +
        std::to_string(options_.window_s));
  }
  if (!(options_.keep_fraction > 0.0 && options_.keep_fraction <= 1.0)) {
    throw std::invalid_argument(
        "ClockSync: keep_fraction must be in (0, 1] (the share of fastest exchanges fitted), got " +
        std::to_string(options_.keep_fraction));
  }
  if (!(options_.max_round_trip_s > 0.0)) {
    throw std::invalid_argument("ClockSync: max_round_trip_s must be > 0, got " +
                                std::to_string(options_.max_round_trip_s));
  }
  if (options_.max_exchanges < 1) {
    throw std::invalid_argument("ClockSync: max_exchanges must be >= 1");
  }
}

void ClockSync::addExchange(double host_send_s, uint64_t device_us, double host_receive_s) {
  const double round_trip_s = host_receive_s - host_send_s;
  if (!std::isfinite(round_trip_s) || round_trip_s < 0.0 ||
      round_trip_s > options_.max_round_trip_s) {
    ++rejected_;
    return;
  }
  exchanges_.push_back({host_send_s, host_receive_s, device_us});
  while (exchanges_.size() > options_.max_exchanges ||
         exchanges_.front().receive_s < host_receive_s - options_.window_s) {
    exchanges_.pop_front();
  }
  refit();
}

std::optional<double> ClockSync::toHost(uint64_t device_us) const {
  if (!estimate_.valid) return std::nullopt;
  // Signed difference first: the device times are large integers, their difference is small.
  const double dt_s = static_cast<double>(static_cast<int64_t>(device_us - reference_us_)) * 1e-6;
  return a_ + b_ * dt_s;
}

void ClockSync::reset() {
  exchanges_.clear();
  reference_us_ = 0;
  a_ = 0.0;
  b_ = 1.0;
  estimate_ = ClockSyncEstimate();
}

void ClockSync::refit() {
  const size_t n = exchanges_.size();
  estimate_ = ClockSyncEstimate();
  estimate_.exchanges = n;
  if (n == 0) return;

  // The newest exchange is the reference: offset_s is the offset now, and the extrapolation to
  // the events that arrive next is short.
  reference_us_ = exchanges_.back().device_us;
  const double host_ref_s = exchanges_.back().send_s;

  std::vector<double> round_trips(n);
  for (size_t i = 0; i < n; ++i) round_trips[i] = exchanges_[i].receive_s - exchanges_[i].send_s;
  estimate_.round_trip_median_s = median(round_trips);

  // The fastest round trips: least queueing, so their midpoints are closest to the device's read.
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  size_t kept = static_cast<size_t>(std::ceil(options_.keep_fraction * static_cast<double>(n)));
  kept = std::min(n, std::max(kept, std::min(n, kMinKept)));
  std::nth_element(order.begin(), order.begin() + (kept - 1), order.end(),
                   [&](size_t l, size_t r) { return round_trips[l] < round_trips[r]; });
  order.resize(kept);

  // x: device seconds from the reference; y: host midpoint seconds from host_ref_s. Both small,
  // so the sums keep their precision whatever the epochs.
  std::vector<double> x(kept), y(kept);
  for (size_t k = 0; k < kept; ++k) {
    const Exchange& e = exchanges_[order[k]];
    x[k] = static_cast<double>(static_cast<int64_t>(e.device_us - reference_us_)) * 1e-6;
    y[k] = 0.5 * (e.send_s - host_ref_s) + 0.5 * (e.receive_s - host_ref_s);
  }
  const bool fit_drift = n >= options_.min_exchanges;

  // Fits host = c + b * x over the selected exchanges (b fixed at 1 without drift).
  auto fit = [&](const std::vector<size_t>& use, double* c, double* b) {
    const double m = static_cast<double>(use.size());
    double sx = 0.0, sy = 0.0;
    for (size_t k : use) {
      sx += x[k];
      sy += y[k];
    }
    const double mx = sx / m, my = sy / m;
    double sxx = 0.0, sxy = 0.0;
    for (size_t k : use) {
      sxx += (x[k] - mx) * (x[k] - mx);
      sxy += (x[k] - mx) * (y[k] - my);
    }
    // All at one device instant (or too few): the slope is unknown, keep the nominal rate.
    *b = (fit_drift && use.size() >= 3 && sxx > 0.0) ? sxy / sxx : 1.0;
    *c = my - *b * mx;
  };

  std::vector<size_t> use(kept);
  for (size_t k = 0; k < kept; ++k) use[k] = k;
  double c = 0.0, b = 1.0;
  fit(use, &c, &b);

  // Drop the outliers of the first fit (a delay on one side only that a fast round trip hides)
  // and fit again.
  std::vector<double> abs_residuals(kept);
  for (size_t k = 0; k < kept; ++k) abs_residuals[k] = std::abs(y[k] - (c + b * x[k]));
  const double sigma_s = std::max(1.4826 * median(abs_residuals), kMinRobustSigma_s);
  std::vector<size_t> inliers;
  for (size_t k = 0; k < kept; ++k) {
    if (abs_residuals[k] <= 3.0 * sigma_s) inliers.push_back(k);
  }
  if (!inliers.empty() && inliers.size() < kept) {
    use = inliers;
    fit(use, &c, &b);
  }

  double sum_sq = 0.0;
  std::vector<double> used_round_trips;
  used_round_trips.reserve(use.size());
  for (size_t k : use) {
    const double r = y[k] - (c + b * x[k]);
    sum_sq += r * r;
    used_round_trips.push_back(round_trips[order[k]]);
  }

  a_ = host_ref_s + c;
  b_ = b;
  estimate_.valid = true;
  estimate_.offset_s = a_ - static_cast<double>(reference_us_) * 1e-6;
  estimate_.drift_ppm = (b_ - 1.0) * 1e6;
  estimate_.residual_rms_s = std::sqrt(sum_sq / static_cast<double>(use.size()));
  estimate_.uncertainty_s = 0.5 * median(used_round_trips);
  estimate_.used = use.size();
}

}  // namespace scanner
