// The joint angle between encoder samples: interpolation, wrap-around, bad stamps, stalls, and
// the smoothing that averages quantisation and noise.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "scanner/core/encoder_track.h"
#include "scanner/core/geometry.h"

namespace scanner {
namespace {

constexpr double kTwoPi = 2 * kPi;

TEST(EncoderTrack, InterpolatesLinearlyBetweenTheSamplesAroundAMoment) {
  EncoderTrack track(EncoderTrackOptions{});
  for (int i = 0; i <= 10; ++i) track.add(0.005 * i, 0.35 * 0.005 * i);  // 0.35 rad/s, 200 Hz
  const auto q = track.at(0.0123);
  ASSERT_EQ(q.status, EncoderTrack::Status::kOk);
  EXPECT_NEAR(q.angle_rad, 0.35 * 0.0123, 1e-12);
  EXPECT_NEAR(track.at(0.01).angle_rad, 0.0035, 1e-15);  // exactly on a sample
  EXPECT_EQ(track.at(0.0501).status, EncoderTrack::Status::kWait);
  EXPECT_EQ(track.at(-0.001).status, EncoderTrack::Status::kTooOld);
}

TEST(EncoderTrack, UnwrapsTheAbsoluteEncodersSeam) {
  EncoderTrack track(EncoderTrackOptions{});
  // Readings run 6.2 .. 6.28 then 0.0 .. 0.1: the joint turns on through 2 pi.
  double angle = 6.2;
  for (int i = 0; i < 40; ++i, angle += 0.005) track.add(0.005 * i, std::fmod(angle, kTwoPi));
  EXPECT_EQ(track.stats().wraps, 1u);
  const auto q = track.at(0.005 * 20.5);
  ASSERT_EQ(q.status, EncoderTrack::Status::kOk);
  EXPECT_NEAR(q.angle_rad, 6.2 + 0.005 * 20.5, 1e-9);  // continuous, past 2 pi
  // Turning the other way wraps downwards.
  EncoderTrack back(EncoderTrackOptions{});
  for (int i = 0; i < 20; ++i) back.add(0.005 * i, std::fmod(0.05 - 0.005 * i + kTwoPi, kTwoPi));
  EXPECT_NEAR(back.at(0.005 * 15).angle_rad, 0.05 - 0.005 * 15, 1e-9);
}

TEST(EncoderTrack, DropsAndCountsDuplicateAndOutOfOrderSamples) {
  EncoderTrack track(EncoderTrackOptions{});
  EXPECT_TRUE(track.add(1.0, 0.1));
  EXPECT_TRUE(track.add(1.01, 0.2));
  EXPECT_FALSE(track.add(1.01, 0.9));   // duplicate stamp
  EXPECT_FALSE(track.add(1.005, 0.9));  // out of order
  EXPECT_TRUE(track.add(1.02, 0.3));
  EXPECT_EQ(track.stats().samples, 3u);
  EXPECT_EQ(track.stats().duplicates, 1u);
  EXPECT_EQ(track.stats().out_of_order, 1u);
  EXPECT_NEAR(track.at(1.015).angle_rad, 0.25, 1e-12);  // the dropped ones left no trace
}

TEST(EncoderTrack, AGapLongerThanMaxGapIsAStallNotAnInterpolation) {
  EncoderTrackOptions o;
  o.max_gap_s = 0.05;
  EncoderTrack track(o);
  track.add(0.0, 0.0);
  track.add(0.005, 0.001);
  track.add(0.5, 0.1);  // the encoder was silent for half a second
  EXPECT_EQ(track.at(0.2).status, EncoderTrack::Status::kGap);
  EXPECT_EQ(track.at(0.003).status, EncoderTrack::Status::kOk);
}

TEST(EncoderTrack, LatencyMovesTheSamplesBackInTime) {
  EncoderTrackOptions o;
  o.latency_s = 0.002;
  EncoderTrack track(o);
  for (int i = 0; i <= 10; ++i) track.add(0.005 * i + 0.002, 0.35 * 0.005 * i);
  EXPECT_NEAR(track.at(0.02).angle_rad, 0.35 * 0.02, 1e-12);
  EXPECT_EQ(track.at(0.0495).status, EncoderTrack::Status::kOk);  // newest measured at 0.05
}

// A 12-bit encoder with 0.3 mrad noise at 200 Hz on a joint turning at 20 deg/s: what the
// simulator's reference unit publishes.
double angleErrorRms(double smoothing_window_s) {
  EncoderTrackOptions o;
  o.smoothing_window_s = smoothing_window_s;
  EncoderTrack track(o);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.0003);
  const double step = kTwoPi / 4096, speed = degToRad(20.0);
  for (int i = 0; i < 2000; ++i) {
    const double t = 0.005 * i;
    track.add(t, std::fmod(std::round((speed * t + noise(rng)) / step), 4096.0) * step);
  }
  double sum = 0;
  int n = 0;
  for (double t = 0.5; t < 9.5; t += 0.0137) {
    const auto q = track.at(t);
    if (q.status != EncoderTrack::Status::kOk) return 1e9;
    sum += std::pow(q.angle_rad - speed * t, 2);
    ++n;
  }
  return std::sqrt(sum / n);
}

TEST(EncoderTrack, SmoothingAveragesQuantisationAndNoiseDown) {
  const double raw = angleErrorRms(0.0);
  // Quantisation (1.53 mrad steps: 0.44 mrad RMS) and noise, interpolated: about 0.45 mrad.
  EXPECT_GT(raw, 3.5e-4);
  EXPECT_LT(raw, 6e-4);
  // Nine samples in a 40 ms window: better by about 2.3 (the quantisation error is not white:
  // at 1.14 steps per sample it beats slowly); twenty-one in 100 ms: by about 4.
  EXPECT_LT(angleErrorRms(0.04), raw / 2.0);
  EXPECT_LT(angleErrorRms(0.1), raw / 3.0);
}

// A still encoder flickers by a count; a turning one travels on: the query says how far over the
// last travel_window_s (0.25 s), samples at 200 Hz.
TEST(EncoderTrack, TravelTellsAStandstillFromATurn) {
  EncoderTrackOptions o;
  o.smoothing_window_s = 0.04;
  EncoderTrack track(o);
  const double count = 2 * M_PI / 4096;
  for (int i = 0; i <= 400; ++i) {  // still for 1 s, flickering, then 1 deg/s
    const double t = 0.005 * i;
    const double angle = t < 1.0 ? (i % 7 == 3 ? count : 0.0) : (t - 1.0) * M_PI / 180.0;
    track.add(t, std::round(angle / count) * count);
  }
  const EncoderTrack::Query still = track.at(0.8);
  ASSERT_EQ(still.status, EncoderTrack::Status::kOk);
  EXPECT_NEAR(still.travel_rad, count, 1e-12);
  const EncoderTrack::Query turning = track.at(1.9);
  ASSERT_EQ(turning.status, EncoderTrack::Status::kOk);
  EXPECT_NEAR(turning.travel_rad, 0.27 * M_PI / 180.0, 1.5 * count);  // 0.25 s and the window's end
  EncoderTrackOptions bad;
  bad.travel_window_s = -1;
  EXPECT_THROW(EncoderTrack{bad}, std::invalid_argument);
}

TEST(EncoderTrack, SmoothingWaitsForItsWindowAndRejectsStallsInside) {
  EncoderTrackOptions o;
  o.smoothing_window_s = 0.04;
  EncoderTrack track(o);
  for (int i = 0; i <= 20; ++i) track.add(0.005 * i, 0.001 * i);
  EXPECT_EQ(track.at(0.09).status, EncoderTrack::Status::kWait);  // window ends at 0.11
  EXPECT_EQ(track.at(0.07).status, EncoderTrack::Status::kOk);
  EXPECT_NEAR(track.at(0.07).angle_rad, 0.014, 1e-12);  // exact on a straight line
  EXPECT_THROW(EncoderTrack(EncoderTrackOptions{0.05, 10.0, 0.0, 6.0}), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
