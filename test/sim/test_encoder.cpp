#include <gtest/gtest.h>

#include <cmath>

#include "scanner/core/geometry.h"
#include "scanner/sim/rig.h"

namespace scanner {
namespace sim {
namespace {

TEST(Encoder, QuantisesToCountsAndWraps) {
  EncoderConfig enc;
  enc.bits = 12;
  const double count = 2.0 * kPi / 4096.0;
  EXPECT_NEAR(encoderReading(enc, 0.0, 0.0), 0.0, 1e-15);
  // 100.4 counts reads as 100 counts, 100.6 as 101.
  EXPECT_NEAR(encoderReading(enc, 100.4 * count, 0.0), 100 * count, 1e-12);
  EXPECT_NEAR(encoderReading(enc, 100.6 * count, 0.0), 101 * count, 1e-12);
  // Negative angles wrap into [0, 2 pi).
  EXPECT_NEAR(encoderReading(enc, -1.0 * count, 0.0), 4095 * count, 1e-12);
  enc.offset_rad = 0.5;
  EXPECT_NEAR(encoderReading(enc, 0.0, 0.0), std::round(0.5 / count) * count, 1e-12);
  enc.noise_rad = 10 * count;
  EXPECT_NEAR(encoderReading(enc, 0.0, 1.0), std::round((0.5 + 10 * count) / count) * count,
              1e-12);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
