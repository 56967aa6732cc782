// The firmware inside the simulator: the host's frames go in with the link's latency, the trigger
// exposes the camera at the firmware's scheduled times with the scheduled lasers, the stepper
// turns the joint, and the watchdog switches the lasers off.
#include <gtest/gtest.h>

#include <cmath>

#include "protocol.h"
#include "scanner/core/color_code.h"
#include "scanner/core/geometry.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/sim_device.h"

namespace scanner {
namespace sim {
namespace {

using namespace scanner_fw;

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

RigConfig testRig() {
  RigConfig rig;
  SimLaser a, b;
  a.origin_camera = b.origin_camera = Point3::Zero();
  a.central_direction = b.central_direction = Point3::UnitZ();
  a.laser.id = 0;
  b.laser.id = 1;
  rig.lasers = {a, b};
  rig.wiring = {{0}, {1}};
  rig.encoder.bits = 12;
  rig.encoder.noise_rad = 0.0;
  rig.encoder.latency_s = 0.0;
  return rig;
}

std::vector<uint8_t> frame(uint8_t type, uint8_t seq, const std::vector<uint8_t>& payload = {}) {
  std::vector<uint8_t> out(kMaxFrame);
  out.resize(encodeFrame(type, seq, payload.data(), static_cast<uint8_t>(payload.size()),
                         out.data()));
  return out;
}

std::vector<uint8_t> u32s(std::initializer_list<uint32_t> values) {
  std::vector<uint8_t> out;
  for (uint32_t v : values) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  return out;
}

// Every frame the device sent on a channel, parsed.
std::vector<Frame> framesOf(const std::vector<SimBytes>& bytes, uint8_t channel) {
  FrameParser parser;
  std::vector<Frame> frames;
  for (const SimBytes& b : bytes) {
    if (b.channel != channel) continue;
    for (uint8_t byte : b.data) {
      if (parser.feed(byte, 0) == FrameParser::kFrame) frames.push_back(parser.frame());
    }
  }
  return frames;
}

class SimDeviceTest : public ::testing::Test {
 protected:
  SimDeviceTest() {
    options_.time_origin_s = 1.0;
    options_.clock_offset_s = 500.0;
    options_.clock_drift_ppm = 100.0;
    options_.link_latency_s = 0.001;
    options_.link_jitter_s = 0.0;
  }
  // Heartbeats on every channel every 50 ms from `from` to `to`, running the device meanwhile.
  void run(double from, double to, std::vector<SimExposure>* exposures,
           std::vector<SimBytes>* out, bool heartbeats = true) {
    for (double t = from; t < to - 1e-9; t += 0.001) {
      if (heartbeats && std::fmod(t - from + 1e-9, 0.05) < 0.001) {
        for (uint8_t ch = 0; ch < kChannelCount; ++ch) {
          device_->fromHost(ch, frame(kHeartbeat, seq_++, u32s({7})), t);
        }
      }
      for (const SimExposure& e : device_->advanceTo(t)) exposures->push_back(e);
      for (SimBytes& b : device_->toHost(t)) out->push_back(std::move(b));
    }
  }
  SimDeviceOptions options_;
  std::unique_ptr<SimDevice> device_;
  uint8_t seq_ = 0;
};

TEST_F(SimDeviceTest, DeviceClockHasItsOffsetAndDrift) {
  device_ = std::make_unique<SimDevice>(testRig(), options_);
  EXPECT_EQ(device_->deviceTime_us(1.0), 500000000u);
  // 1000 s later the 100 ppm fast clock is 0.1 s ahead.
  EXPECT_EQ(device_->deviceTime_us(1001.0), 1500100000u);
  EXPECT_NEAR(device_->simTime(1500100000u), 1001.0, 1e-9);
}

TEST_F(SimDeviceTest, TriggerExposesAtTheScheduledTimesWithAlternatingLasers) {
  device_ = std::make_unique<SimDevice>(testRig(), options_);
  std::vector<SimExposure> exposures;
  std::vector<SimBytes> out;
  device_->fromHost(kLaserChannel, frame(kLaserSchedule, 1, {2, 0x01, 0x00, 0x02, 0x00}), 1.0);
  device_->fromHost(kLaserChannel, frame(kLaserEnable, 2), 1.0);
  device_->fromHost(kTriggerChannel, frame(kTriggerStart, 3, u32s({50000, 400})), 1.0);
  run(1.0, 1.6, &exposures, &out);
  ASSERT_GE(exposures.size(), 10u);
  const std::vector<Frame> events = framesOf(out, kTriggerChannel);
  size_t n_events = 0;
  for (const Frame& f : events) n_events += f.type == kTriggerEvent;
  EXPECT_GE(n_events, exposures.size());
  for (size_t k = 0; k < exposures.size(); ++k) {
    // 50 ms apart in device time: 50 ms / (1 + 100 ppm) in simulated time.
    if (k > 0) {
      EXPECT_NEAR(exposures[k].start_s - exposures[k - 1].start_s, 0.05 / (1 + 1e-4), 2e-6);
    }
    EXPECT_NEAR(exposures[k].exposure_s, 400e-6 / (1 + 1e-4), 2e-6);
    EXPECT_EQ(exposures[k].lasers_mask, k % 2 == 0 ? 0x1 : 0x2) << "pulse " << k;
    EXPECT_EQ(exposures[k].sequence, exposures[0].sequence + k);
  }
  // The first command reached the device after the link's 1 ms latency.
  EXPECT_NEAR(exposures[0].start_s, 1.001, 0.0015);
}

TEST_F(SimDeviceTest, LaserWatchdogSwitchesTheLasersOffWithoutHeartbeats) {
  device_ = std::make_unique<SimDevice>(testRig(), options_);
  std::vector<SimExposure> exposures;
  std::vector<SimBytes> out;
  device_->fromHost(kLaserChannel, frame(kLaserSchedule, 1, {1, 0x03, 0x00}), 1.0);
  device_->fromHost(kLaserChannel, frame(kLaserEnable, 2), 1.0);
  device_->fromHost(kTriggerChannel, frame(kTriggerStart, 3, u32s({20000, 400})), 1.0);
  run(1.0, 1.5, &exposures, &out);
  ASSERT_FALSE(exposures.empty());
  EXPECT_EQ(exposures.back().lasers_mask, 0x3);
  // The host falls silent on the laser channel only: the trigger keeps running, lasers go dark.
  const double silent_from = 1.5;
  for (double t = silent_from; t < 2.0; t += 0.001) {
    if (std::fmod(t - silent_from + 1e-9, 0.05) < 0.001) {
      device_->fromHost(kTriggerChannel, frame(kHeartbeat, seq_++, u32s({1})), t);
      device_->fromHost(kJointChannel, frame(kHeartbeat, seq_++, u32s({1})), t);
    }
    for (const SimExposure& e : device_->advanceTo(t)) exposures.push_back(e);
    for (SimBytes& b : device_->toHost(t)) out.push_back(std::move(b));
  }
  double last_lit = 0.0;
  for (const SimExposure& e : exposures) {
    if (e.lasers_mask) last_lit = e.start_s;
  }
  EXPECT_GT(exposures.back().start_s, 1.9) << "the trigger stopped too";
  // The last heartbeat on the laser channel arrived at about 1.451 s; 200 ms later it trips.
  EXPECT_LT(last_lit, 1.451 + 0.2 + 1e-3);
  EXPECT_GT(last_lit, 1.451 + 0.2 - 0.025);
  EXPECT_FALSE(device_->firmware().lasersArmed());
  EXPECT_EQ(device_->firmware().counters(kLaserChannel).watchdog_trips, 1u);
}

TEST_F(SimDeviceTest, StepperTurnsTheJointAndTheEncoderReadsIt) {
  device_ = std::make_unique<SimDevice>(testRig(), options_);
  std::vector<SimExposure> exposures;
  std::vector<SimBytes> out;
  // 20 deg/s in micro-radians per second.
  const int32_t speed = static_cast<int32_t>(std::lround(degToRad(20.0) * 1e6));
  device_->fromHost(kJointChannel, frame(kJointVelocity, 1, u32s({static_cast<uint32_t>(speed)})),
                    1.0);
  run(1.0, 4.0, &exposures, &out);
  // Accelerating at 100 deg/s^2 takes 0.2 s (2 deg); then 20 deg/s.
  EXPECT_NEAR(radToDeg(device_->jointSpeed()), 20.0, 1e-3);
  const double turned = radToDeg(device_->jointAngleAt(4.0) - device_->jointAngleAt(3.0));
  EXPECT_NEAR(turned, 20.0, 1e-3);
  // The encoder samples follow the true angle to within a count.
  const std::vector<Frame> frames = framesOf(out, kJointChannel);
  int samples = 0;
  for (const Frame& f : frames) {
    if (f.type != kEncoderSample) continue;
    PayloadReader r(f.payload, f.size);
    const uint64_t t_us = r.u64();
    const uint16_t count = r.u16();
    const int32_t turns = r.i32();
    const double angle = (turns + count / 4096.0) * 2 * kPi;
    EXPECT_NEAR(angle, device_->jointAngleAt(device_->simTime(t_us)), 2 * kPi / 4096.0 + 1e-9);
    ++samples;
  }
  // 200 Hz for 3 s.
  EXPECT_NEAR(samples, 600, 3);
}

TEST(RigWiring, CrossLineIsOneLaserPerOutputAndCodedOneColourPerOutput) {
  EXPECT_EQ(loadRig(kConfig + "/sim_rig.yaml").wiring, (LaserWiring{{0}, {1}}));
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  ASSERT_EQ(rig.wiring.size(), 6u);
  std::vector<int> wired;
  for (size_t i = 0; i < rig.wiring.size(); ++i) {
    SCOPED_TRACE("output " + std::to_string(i));
    // Output i: every sheet of the i-th of red, yellow, green, cyan, blue, magenta.
    const std::string& color = sixColors()[i].name;
    std::vector<int> of_color;
    for (const SimLaser& l : rig.lasers) {
      if (l.laser.color == color) of_color.push_back(l.laser.id);
    }
    EXPECT_FALSE(of_color.empty());
    EXPECT_EQ(rig.wiring[i], of_color) << color;
    wired.insert(wired.end(), rig.wiring[i].begin(), rig.wiring[i].end());
  }
  std::sort(wired.begin(), wired.end());
  std::vector<int> all(54);
  for (int id = 0; id < 54; ++id) all[id] = id;
  EXPECT_EQ(wired, all) << "every sheet on exactly one output";
}

TEST_F(SimDeviceTest, CodedRigMasksLightTheirColoursSheets) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  device_ = std::make_unique<SimDevice>(rig, options_);
  EXPECT_EQ(device_->firmware().config().laser_count, 6);
  std::vector<SimExposure> exposures;
  std::vector<SimBytes> out;
  // Red alone, then green and magenta (outputs 0; 2 and 5), green at 40 %.
  device_->fromHost(kLaserChannel, frame(kLaserSchedule, 1, {2, 0x01, 0x00, 0x24, 0x00}), 1.0);
  device_->fromHost(kLaserChannel, frame(kLaserPower, 2, {2, 40}), 1.0);
  device_->fromHost(kLaserChannel, frame(kLaserEnable, 3), 1.0);
  device_->fromHost(kTriggerChannel, frame(kTriggerStart, 4, u32s({50000, 400})), 1.0);
  run(1.0, 1.3, &exposures, &out);
  ASSERT_GE(exposures.size(), 4u);
  auto sheetsOf = [&](const std::vector<std::string>& colors) {
    std::vector<int> ids;
    for (const SimLaser& l : rig.lasers) {
      if (std::find(colors.begin(), colors.end(), l.laser.color) != colors.end()) {
        ids.push_back(l.laser.id);
      }
    }
    return ids;
  };
  for (size_t k = 0; k < exposures.size(); ++k) {
    SCOPED_TRACE("pulse " + std::to_string(k));
    const LitLasers lit = litLasers(exposures[k], rig);
    ASSERT_EQ(lit.power_percent.size(), lit.laser_ids.size());
    if (k % 2 == 0) {
      EXPECT_EQ(exposures[k].lasers_mask, 0x01);
      EXPECT_EQ(lit.laser_ids, sheetsOf({"red"}));
      for (double p : lit.power_percent) EXPECT_EQ(p, 100.0);
    } else {
      EXPECT_EQ(exposures[k].lasers_mask, 0x24);
      EXPECT_EQ(lit.laser_ids, sheetsOf({"green", "magenta"}));
      for (size_t i = 0; i < lit.laser_ids.size(); ++i) {
        EXPECT_EQ(lit.power_percent[i], rig.lasers[lit.laser_ids[i]].laser.color == "green" ? 40.0
                                                                                           : 100.0)
            << "sheet " << lit.laser_ids[i];
      }
    }
  }
}

TEST_F(SimDeviceTest, MoreOutputsThanTheFirmwareHasAreRefused) {
  RigConfig rig = testRig();
  rig.wiring.assign(17, {0});
  try {
    SimDevice device(rig, options_);
    FAIL() << "accepted 17 outputs";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the rig wires its lasers to 17 outputs"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("the firmware drives at most 16"), std::string::npos)
        << e.what();
  }
  rig = testRig();
  rig.wiring = {{0}, {1, 7}};
  EXPECT_THROW(SimDevice(rig, options_), std::invalid_argument);  // no laser 7
}

}  // namespace
}  // namespace sim
}  // namespace scanner
