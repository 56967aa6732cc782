// The joint angle at any moment, from the encoder's samples (docs/design.md, "Time"): interpolated
// between the samples around the moment, never "the latest". ROS-free.
//
// Samples arrive in stamp order; a sample stamped at or before the newest one is a duplicate or
// out of order and is dropped (and counted). The encoder's reading wraps at 2 pi (an absolute
// encoder reads 0..2 pi); the track unwraps it into a continuous angle, assuming the joint turns
// less than half a revolution between two samples.
#pragma once

#include <cstdint>
#include <deque>

namespace scanner {

struct EncoderTrackOptions {
  // Two samples further apart than this do not bracket a moment: the encoder stalled between
  // them, and the angle there is unknown.
  double max_gap_s = 0.05;
  double history_s = 10.0;  // samples older than this before the newest are forgotten
  // Subtracted from each sample's stamp: the stamp is when the reading was published, the angle
  // was measured latency_s before.
  double latency_s = 0.0;
  // 0: linear interpolation between the two samples around the moment. > 0: a straight line
  // fitted by least squares to the samples within +-smoothing_window_s / 2 of it, which averages
  // the encoder's quantisation and noise down (the joint turns at a steady speed over a few tens
  // of milliseconds); a moment then waits until the samples up to its window's end have come.
  double smoothing_window_s = 0.0;
  // A query also says how far the joint travelled over this long up to the moment (the spread of
  // the samples): a still joint's encoder flickers by a count, a turning one moves on.
  double travel_window_s = 0.25;
};

struct EncoderTrackStats {
  uint64_t samples = 0;       // accepted
  uint64_t duplicates = 0;    // stamped the same as the newest: dropped
  uint64_t out_of_order = 0;  // stamped before the newest: dropped
  uint64_t wraps = 0;         // readings that crossed the 0 / 2 pi seam
};

class EncoderTrack {
 public:
  enum class Status {
    kOk,
    kWait,      // the moment lies after the newest sample: ask again when more have come
    kTooOld,    // before the oldest sample kept
    kGap,       // the samples around it are more than max_gap_s apart (a stall)
  };
  struct Query {
    Status status = Status::kWait;
    double angle_rad = 0.0;  // continuous (unwrapped) encoder angle, valid when kOk
    double travel_rad = 0.0;  // the samples' spread over travel_window_s up to it, when kOk
  };

  // Throws std::invalid_argument for a non-positive max_gap_s or history_s.
  explicit EncoderTrack(const EncoderTrackOptions& options);

  // Adds a reading (radians, any range) published at stamp_s. False when dropped (see above).
  bool add(double stamp_s, double reading_rad);

  // The angle at time_s (same clock as the stamps).
  Query at(double time_s) const;

  bool empty() const { return samples_.empty(); }
  double newestStamp() const;  // measurement time of the newest sample; call when !empty()
  double oldestStamp() const;
  const EncoderTrackStats& stats() const { return stats_; }

  // Wraps an angle into [-pi, pi).
  static double wrapPi(double angle_rad);

 private:
  Query angleAt(double time_s) const;
  double travelUpTo(double time_s) const;

  struct Sample {
    double t;
    double angle;  // unwrapped
  };
  EncoderTrackOptions options_;
  std::deque<Sample> samples_;
  double last_stamp_ = 0.0;     // as published, for the order check
  double last_reading_ = 0.0;   // raw reading of the newest sample
  EncoderTrackStats stats_;
};

}  // namespace scanner
