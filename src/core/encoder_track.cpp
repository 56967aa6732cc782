#include "scanner/core/encoder_track.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace scanner {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
}

EncoderTrack::EncoderTrack(const EncoderTrackOptions& options) : options_(options) {
  if (!(options.max_gap_s > 0) || !(options.history_s > 0)) {
    throw std::invalid_argument("encoder track: max_gap_s and history_s must be > 0");
  }
  if (!(options.smoothing_window_s >= 0) || options.smoothing_window_s > options.history_s / 2) {
    throw std::invalid_argument(
        "encoder track: smoothing_window_s must be >= 0 and at most half of history_s");
  }
  if (!(options.travel_window_s >= 0) || options.travel_window_s > options.history_s / 2) {
    throw std::invalid_argument(
        "encoder track: travel_window_s must be >= 0 and at most half of history_s");
  }
}

double EncoderTrack::wrapPi(double angle_rad) {
  double a = std::fmod(angle_rad + kTwoPi / 2, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - kTwoPi / 2;
}

bool EncoderTrack::add(double stamp_s, double reading_rad) {
  if (!samples_.empty()) {
    if (stamp_s == last_stamp_) {
      ++stats_.duplicates;
      return false;
    }
    if (stamp_s < last_stamp_) {
      ++stats_.out_of_order;
      return false;
    }
  }
  double angle = reading_rad;
  if (!samples_.empty()) {
    const double step = wrapPi(reading_rad - last_reading_);
    // A raw jump of more than pi that unwraps to a small step crossed the seam.
    if (std::abs(reading_rad - last_reading_) > kTwoPi / 2) ++stats_.wraps;
    angle = samples_.back().angle + step;
  }
  samples_.push_back({stamp_s - options_.latency_s, angle});
  last_stamp_ = stamp_s;
  last_reading_ = reading_rad;
  ++stats_.samples;
  while (samples_.size() > 2 && samples_.front().t < samples_.back().t - options_.history_s) {
    samples_.pop_front();
  }
  return true;
}

double EncoderTrack::newestStamp() const { return samples_.back().t; }
double EncoderTrack::oldestStamp() const { return samples_.front().t; }

EncoderTrack::Query EncoderTrack::at(double time_s) const {
  Query q = angleAt(time_s);
  if (q.status == Status::kOk) q.travel_rad = travelUpTo(time_s);
  return q;
}

double EncoderTrack::travelUpTo(double time_s) const {
  const double end = time_s + options_.smoothing_window_s / 2;  // the samples a query waits for
  auto it = std::lower_bound(samples_.begin(), samples_.end(), time_s - options_.travel_window_s,
                             [](const Sample& s, double t) { return s.t < t; });
  if (it == samples_.end()) return 0.0;
  double lo = it->angle, hi = it->angle;
  for (; it != samples_.end() && it->t <= end; ++it) {
    lo = std::min(lo, it->angle);
    hi = std::max(hi, it->angle);
  }
  return hi - lo;
}

EncoderTrack::Query EncoderTrack::angleAt(double time_s) const {
  Query q;
  const double half = options_.smoothing_window_s / 2;
  if (samples_.empty() || time_s + half > samples_.back().t) {
    q.status = Status::kWait;
    return q;
  }
  if (time_s < samples_.front().t) {
    q.status = Status::kTooOld;
    return q;
  }
  // The first sample at or after time_s; the one before it brackets the moment.
  auto hi = std::lower_bound(samples_.begin(), samples_.end(), time_s,
                             [](const Sample& s, double t) { return s.t < t; });
  if (hi->t == time_s) {
    q.status = Status::kOk;
    q.angle_rad = hi->angle;
    return q;
  }
  const auto lo = hi - 1;
  if (hi->t - lo->t > options_.max_gap_s) {
    q.status = Status::kGap;
    return q;
  }
  q.status = Status::kOk;
  if (half > 0) {
    // Least-squares line through the window's samples, evaluated at time_s; centred on time_s
    // so that the sums stay well conditioned. Any gap inside the window is a stall too.
    auto first = std::lower_bound(samples_.begin(), samples_.end(), time_s - half,
                                  [](const Sample& s, double t) { return s.t < t; });
    double n = 0, st = 0, sa = 0, stt = 0, sta = 0;
    const double a0 = lo->angle;
    for (auto it = first; it != samples_.end() && it->t <= time_s + half; ++it) {
      if (it != first && it->t - (it - 1)->t > options_.max_gap_s) {
        q.status = Status::kGap;
        return q;
      }
      const double t = it->t - time_s, a = it->angle - a0;
      n += 1;
      st += t;
      sa += a;
      stt += t * t;
      sta += t * a;
    }
    const double det = n * stt - st * st;
    if (n >= 3 && det > 1e-12 * n * n * half * half) {
      q.angle_rad = a0 + (sa * stt - st * sta) / det;  // the intercept at t = 0
      return q;
    }
    // Too few samples in the window (a slow encoder): fall back to interpolation.
  }
  const double w = (time_s - lo->t) / (hi->t - lo->t);
  q.angle_rad = lo->angle + w * (hi->angle - lo->angle);
  return q;
}

}  // namespace scanner
