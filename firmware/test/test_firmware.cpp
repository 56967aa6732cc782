// The firmware's logic on a fake board: framing, the trigger and laser timing, the watchdogs, the
// joint's motion control, and a fuzz of the link. Links the firmware library only.
#include <gtest/gtest.h>
#include <math.h>
#include <stdio.h>

#include <algorithm>
#include <memory>
#include <random>
#include <vector>

#include "firmware.h"
#include "protocol.h"

namespace scanner_fw {
namespace {

// Little-endian payload bytes, written independently of PayloadWriter.
struct Bytes {
  std::vector<uint8_t> v;
  Bytes& u8(uint8_t x) { return put(x, 1); }
  Bytes& u16(uint16_t x) { return put(x, 2); }
  Bytes& u32(uint32_t x) { return put(x, 4); }
  Bytes& i32(int32_t x) { return put(static_cast<uint32_t>(x), 4); }
  Bytes& u64(uint64_t x) { return put(x, 8); }
  Bytes& put(uint64_t x, int n) {
    for (int i = 0; i < n; ++i) v.push_back(static_cast<uint8_t>(x >> (8 * i)));
    return *this;
  }
};

std::vector<uint8_t> frameOf(uint8_t type, uint8_t seq, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> out(kMaxFrame + 8);
  const uint16_t n = encodeFrame(type, seq, payload.data(), static_cast<uint8_t>(payload.size()),
                                 out.data());
  out.resize(n);
  return out;
}

std::vector<uint8_t> payloadOf(const Frame& f) {
  return std::vector<uint8_t>(f.payload, f.payload + f.size);
}

// ---- Framing ------------------------------------------------------------------------------------

TEST(Crc16, CcittFalseCheckValue) {
  const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc16(check, 9), 0x29B1);
  EXPECT_EQ(crc16(check + 4, 5, crc16(check, 4)), 0x29B1);  // continued over two parts
  EXPECT_EQ(crc16(check, 0), 0xFFFF);
}

TEST(Framing, HeartbeatFrameBytes) {
  // The worked example of docs/serial_protocol.md; its CRC from Python's binascii.crc_hqx(.., 0xFFFF).
  const std::vector<uint8_t> expected = {0xA5, 0x5A, 0x04, 0x01, 0x07, 0x78,
                                         0x56, 0x34, 0x12, 0x86, 0xC2};
  EXPECT_EQ(frameOf(kHeartbeat, 7, Bytes().u32(0x12345678).v), expected);
}

TEST(Framing, EncodeRefusesAPayloadBeyondTheMaximum) {
  uint8_t payload[kMaxPayload + 1] = {};
  uint8_t out[kMaxFrame + 1];
  EXPECT_EQ(encodeFrame(kAck, 0, payload, kMaxPayload, out), 47);
  EXPECT_EQ(encodeFrame(kAck, 0, payload, kMaxPayload + 1, out), 0);
}

TEST(Framing, PayloadWriterAndReaderAreLittleEndian) {
  uint8_t buffer[kMaxPayload];
  PayloadWriter w(buffer);
  w.u8(0x12);
  w.u16(0x3456);
  w.u32(0x789ABCDE);
  w.i32(-2);
  w.u64(0x0102030405060708ULL);
  const std::vector<uint8_t> expected = {0x12, 0x56, 0x34, 0xDE, 0xBC, 0x9A, 0x78, 0xFE, 0xFF, 0xFF,
                                         0xFF, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01};
  EXPECT_EQ(std::vector<uint8_t>(buffer, buffer + w.size()), expected);

  PayloadReader r(buffer, w.size());
  EXPECT_EQ(r.u8(), 0x12);
  EXPECT_EQ(r.u16(), 0x3456);
  EXPECT_EQ(r.u32(), 0x789ABCDEu);
  EXPECT_FALSE(r.ok());  // not all read yet
  EXPECT_EQ(r.i32(), -2);
  EXPECT_EQ(r.u64(), 0x0102030405060708ULL);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.u8(), 0);  // beyond the end
  EXPECT_FALSE(r.ok(false));
}

// Feeds bytes at one time; collects what the parser yields.
struct ParseLog {
  std::vector<Frame> frames;
  std::vector<ErrorCode> errors;
  void feed(FrameParser& parser, const std::vector<uint8_t>& bytes, uint64_t now_us) {
    for (uint8_t b : bytes) {
      const FrameParser::Result r = parser.feed(b, now_us);
      if (r == FrameParser::kFrame) frames.push_back(parser.frame());
      if (r == FrameParser::kErrorResult) errors.push_back(parser.lastError());
    }
  }
};

std::vector<uint8_t> concat(std::vector<uint8_t> a, const std::vector<uint8_t>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(FrameParser, RoundTripsEveryMessageType) {
  // Each type with a payload of the size its layout has.
  const struct {
    uint8_t type, size;
  } types[] = {{kHeartbeat, 4},     {kGetStatus, 0},    {kSetWatchdog, 2},   {kTriggerStart, 8},
               {kTriggerStop, 0},   {kLaserSchedule, 7}, {kLaserPower, 2},   {kLaserEnable, 0},
               {kLaserDisable, 0},  {kJointVelocity, 4}, {kJointPosition, 8}, {kJointStop, 0},
               {kJointHome, 4},     {kJointLimits, 8},  {kAck, 1},           {kHeartbeatReply, 13},
               {kStatus, kStatusPayloadSize}, {kNack, 2}, {kTriggerEvent, 18}, {kEncoderSample, 19},
               {kError, 5}};
  std::vector<uint8_t> stream;
  std::vector<std::vector<uint8_t>> payloads;
  for (size_t i = 0; i < sizeof(types) / sizeof(types[0]); ++i) {
    std::vector<uint8_t> payload;
    for (uint8_t k = 0; k < types[i].size; ++k) payload.push_back(static_cast<uint8_t>(37 * k + i));
    payloads.push_back(payload);
    stream = concat(stream, frameOf(types[i].type, static_cast<uint8_t>(200 + i), payload));
  }
  FrameParser parser;
  ParseLog log;
  log.feed(parser, stream, 1000);
  EXPECT_TRUE(log.errors.empty());
  ASSERT_EQ(log.frames.size(), sizeof(types) / sizeof(types[0]));
  for (size_t i = 0; i < log.frames.size(); ++i) {
    EXPECT_EQ(log.frames[i].type, types[i].type);
    EXPECT_EQ(log.frames[i].seq, 200 + i);
    EXPECT_EQ(payloadOf(log.frames[i]), payloads[i]) << "type " << int(types[i].type);
  }
}

TEST(FrameParser, ResynchronisesAfterGarbage) {
  const std::vector<uint8_t> frame = frameOf(kHeartbeat, 1, Bytes().u32(99).v);
  // Lone sync bytes and a doubled first sync byte: A5 A5 A5 5A still starts the frame.
  const std::vector<uint8_t> garbage = {0x00, 0xFF, 0xA5, 0x00, 0x5A, 0x5A, 0xA5, 0xA5};
  FrameParser parser;
  ParseLog log;
  log.feed(parser, concat(garbage, frame), 0);
  EXPECT_TRUE(log.errors.empty());
  ASSERT_EQ(log.frames.size(), 1u);
  EXPECT_EQ(payloadOf(log.frames[0]), Bytes().u32(99).v);
}

TEST(FrameParser, BadCrcThenTheNextFrameBackToBack) {
  std::vector<uint8_t> bad = frameOf(kHeartbeat, 1, Bytes().u32(1).v);
  bad[6] ^= 0x10;  // a payload bit
  const std::vector<uint8_t> good = frameOf(kHeartbeat, 2, Bytes().u32(2).v);
  FrameParser parser;
  ParseLog log;
  log.feed(parser, concat(bad, good), 0);
  ASSERT_EQ(log.errors.size(), 1u);
  EXPECT_EQ(log.errors[0], kBadCrc);
  ASSERT_EQ(log.frames.size(), 1u);
  EXPECT_EQ(log.frames[0].seq, 2);
}

TEST(FrameParser, BadLengthFindsTheSyncInsideIt) {
  const std::vector<uint8_t> good = frameOf(kTriggerStop, 3, {});
  FrameParser parser;
  ParseLog log;
  // A5 5A then a length of 0xA5 (too long): that length byte is itself the next sync.
  log.feed(parser, concat({0xA5, 0x5A}, good), 0);
  // A length of 41, one beyond the maximum.
  log.feed(parser, concat({0xA5, 0x5A, 41}, good), 10);
  ASSERT_EQ(log.errors.size(), 2u);
  EXPECT_EQ(log.errors[0], kBadLength);
  EXPECT_EQ(log.errors[1], kBadLength);
  ASSERT_EQ(log.frames.size(), 2u);
  EXPECT_EQ(log.frames[0].type, kTriggerStop);
  EXPECT_EQ(log.frames[1].seq, 3);
}

TEST(FrameParser, TruncatedFrameIsReportedOnceByPoll) {
  const std::vector<uint8_t> frame = frameOf(kHeartbeat, 4, Bytes().u32(4).v);
  FrameParser parser;
  ParseLog log;
  log.feed(parser, std::vector<uint8_t>(frame.begin(), frame.begin() + 6), 1000);
  EXPECT_EQ(parser.poll(1000 + kInterByteTimeout_us - 1), FrameParser::kNone);
  EXPECT_EQ(parser.poll(1000 + kInterByteTimeout_us), FrameParser::kErrorResult);
  EXPECT_EQ(parser.lastError(), kTruncated);
  EXPECT_EQ(parser.poll(1000 + 2 * kInterByteTimeout_us), FrameParser::kNone);
  log.feed(parser, frame, 50000);
  EXPECT_TRUE(log.errors.empty());
  EXPECT_EQ(log.frames.size(), 1u);
}

TEST(FrameParser, TruncatedFrameIsReportedByALateByteThatStartsTheNextFrame) {
  const std::vector<uint8_t> frame = frameOf(kHeartbeat, 5, Bytes().u32(5).v);
  FrameParser parser;
  ParseLog log;
  log.feed(parser, std::vector<uint8_t>(frame.begin(), frame.begin() + 3), 1000);
  log.feed(parser, frame, 1000 + kInterByteTimeout_us);
  ASSERT_EQ(log.errors.size(), 1u);
  EXPECT_EQ(log.errors[0], kTruncated);
  ASSERT_EQ(log.frames.size(), 1u);
  EXPECT_EQ(log.frames[0].seq, 5);
}

TEST(FrameParser, ALoneSyncByteTimesOutSilently) {
  FrameParser parser;
  EXPECT_EQ(parser.feed(kSync0, 0), FrameParser::kNone);
  EXPECT_EQ(parser.poll(kInterByteTimeout_us), FrameParser::kNone);
  // And without the poll: a late 5A after a lone A5 is no sync.
  EXPECT_EQ(parser.feed(kSync0, 100000), FrameParser::kNone);
  ParseLog log;
  log.feed(parser, concat({kSync1}, frameOf(kGetStatus, 6, {})), 100000 + kInterByteTimeout_us);
  EXPECT_TRUE(log.errors.empty());
  ASSERT_EQ(log.frames.size(), 1u);
  EXPECT_EQ(log.frames[0].seq, 6);
}

// ---- The fake board ---------------------------------------------------------------------------

struct Sent {
  uint64_t t_us;
  uint8_t channel;
  Frame frame;
};
struct Level {
  uint64_t t_us;
  uint32_t value;
};
struct Rate {
  uint64_t t_us;
  float microsteps_per_s;
};

// Records the outputs with their times, integrates the stepper into an encoder, parses what the
// firmware sends, and watches the laser safety rule from the outside: after a kError or kNack the
// lasers must stay off until a kLaserEnable is acknowledged, and they are never on while the
// camera's trigger is low.
class FakeBoard : public Board {
 public:
  uint64_t now_us = 0;
  bool record = true;
  // Joint model: the encoder reads floor(initial + travelled) modulo a revolution.
  double initial_counts = 0.0;
  double counts_per_rev = 4096.0;
  double microsteps_per_rev = 288000.0;

  std::vector<Level> trigger, lasers;
  std::vector<Rate> rates;
  std::vector<Sent> sent;
  uint8_t power[kMaxLasers] = {};
  uint16_t mask_now = 0;  // the lasers on at this moment

  // The monitor.
  bool lasers_allowed = false;
  bool trigger_high = false;
  uint64_t violations = 0;       // lasers on while not allowed, or outside an exposure
  // After each call into the firmware: an error it reported has switched the lasers off.
  void checkSafe() {
    if (mask_now != 0 && !lasers_allowed) ++violations;
  }
  uint64_t laser_on_calls = 0;   // setLasers with a nonzero mask
  uint64_t errors_seen[kChannelCount] = {};  // kError and kNack frames
  uint64_t faults_seen = 0;      // errors while the lasers were allowed
  uint64_t clean_replies[kChannelCount] = {};  // heartbeat replies with tokens below kMixedToken
  uint64_t output_errors = 0;    // the firmware's own frames failing to parse
  static constexpr uint32_t kMixedToken = 0xF0000000u;

  void setTrigger(bool high) override {
    trigger_high = high;
    if (record) trigger.push_back({now_us, high});
  }
  void setLasers(uint16_t mask, const uint8_t* power_percent) override {
    if (mask != 0) {
      ++laser_on_calls;
      if (!lasers_allowed || !trigger_high) ++violations;
    }
    memcpy(power, power_percent, sizeof(power));
    mask_now = mask;
    if (record) lasers.push_back({now_us, mask});
  }
  void setStepRate(float microsteps_per_s) override {
    integrate();
    rate_ = microsteps_per_s;
    if (record) rates.push_back({now_us, microsteps_per_s});
  }
  uint16_t readEncoder() override {
    const double c = floor(trueCounts());
    const double wrapped = c - counts_per_rev * floor(c / counts_per_rev);
    return static_cast<uint16_t>(wrapped);
  }
  void write(uint8_t channel, const uint8_t* data, uint16_t size) override {
    for (uint16_t i = 0; i < size; ++i) {
      const FrameParser::Result r = out_[channel].feed(data[i], now_us);
      if (r == FrameParser::kErrorResult) ++output_errors;
      if (r == FrameParser::kFrame) onFrame(channel, out_[channel].frame());
    }
  }

  // The joint's position in encoder counts, multi-turn, from the fake's own start.
  double trueCounts() {
    integrate();
    return initial_counts + microsteps_ * counts_per_rev / microsteps_per_rev;
  }
  float rate() const { return rate_; }

 private:
  void integrate() {
    microsteps_ += rate_ * (now_us - integrated_us_) * 1e-6;
    integrated_us_ = now_us;
  }
  void onFrame(uint8_t channel, const Frame& f) {
    if (f.type == kError || f.type == kNack) {
      ++errors_seen[channel];
      if (lasers_allowed) ++faults_seen;
      lasers_allowed = false;
    }
    if (f.type == kAck && channel == kLaserChannel && f.payload[0] == kLaserEnable) {
      lasers_allowed = true;
    }
    if (f.type == kAck && f.payload[0] == kLaserDisable) lasers_allowed = false;
    if (f.type == kHeartbeatReply) {
      PayloadReader r(f.payload, f.size);
      if (r.u32() < kMixedToken) ++clean_replies[channel];
    }
    if (record) sent.push_back({now_us, channel, f});
  }
  FrameParser out_[kChannelCount];
  double microsteps_ = 0.0;
  uint64_t integrated_us_ = 0;
  float rate_ = 0.0f;
};

class FirmwareTest : public ::testing::Test {
 protected:
  void start() {
    board.counts_per_rev = 1 << config.encoder_bits;
    board.microsteps_per_rev = config.microsteps_per_rev;
    fw.reset(new Firmware(board, config));
  }
  void send(uint8_t channel, uint8_t type, const Bytes& payload = Bytes()) {
    const std::vector<uint8_t> bytes = frameOf(type, seq_++, payload.v);
    deliver(channel, bytes);
  }
  void deliver(uint8_t channel, const std::vector<uint8_t>& bytes) {
    board.now_us = now_us;
    fw->receive(channel, bytes.data(), static_cast<uint16_t>(bytes.size()), now_us);
    board.checkSafe();
  }
  void tickAt(uint64_t t_us) {
    now_us = t_us;
    board.now_us = t_us;
    fw->tick(t_us);
    board.checkSafe();
  }
  // The main loop up to until_us: a tick now (the one after what was just received), then on a
  // grid of step_us and, with tick_at_deadlines, at every deadline the firmware names.
  void runTo(uint64_t until_us, uint64_t step_us = 100) {
    tickAt(now_us);
    for (;;) {
      uint64_t next = (now_us / step_us + 1) * step_us;
      if (tick_at_deadlines) {
        const uint64_t deadline = fw->nextDeadline_us();
        if (deadline > now_us && deadline < next) next = deadline;
      }
      if (next > until_us) break;
      tickAt(next);
    }
    now_us = until_us;
    board.now_us = until_us;
  }
  // runTo with heartbeats on the channels in `mask` (bit per channel) every 50 ms at phase_us.
  void runWithHeartbeats(uint64_t until_us, uint8_t mask, uint64_t phase_us = 0) {
    uint64_t heartbeat_us = phase_us;
    while (heartbeat_us < now_us) heartbeat_us += 50000;
    for (; heartbeat_us <= until_us; heartbeat_us += 50000) {
      runTo(heartbeat_us);
      for (uint8_t c = 0; c < kChannelCount; ++c) {
        if (mask & (1 << c)) send(c, kHeartbeat, Bytes().u32(static_cast<uint32_t>(heartbeat_us)));
      }
    }
    runTo(until_us);
  }
  std::vector<Sent> sentOf(uint8_t channel, uint8_t type) const {
    std::vector<Sent> out;
    for (const Sent& s : board.sent) {
      if (s.channel == channel && s.frame.type == type) out.push_back(s);
    }
    return out;
  }
  // The lasers armed with a schedule, the trigger started at now.
  void startScanning(const std::vector<uint16_t>& masks, uint32_t period_us, uint32_t exposure_us) {
    Bytes schedule;
    schedule.u8(static_cast<uint8_t>(masks.size()));
    for (uint16_t m : masks) schedule.u16(m);
    send(kLaserChannel, kLaserSchedule, schedule);
    send(kLaserChannel, kLaserEnable);
    send(kTriggerChannel, kTriggerStart, Bytes().u32(period_us).u32(exposure_us));
  }

  FirmwareConfig config;
  FakeBoard board;
  bool tick_at_deadlines = true;  // false: only the 100 us grid, as a board's loop
  std::unique_ptr<Firmware> fw;
  uint64_t now_us = 0;

 private:
  uint8_t seq_ = 0;
};

// ---- Replies ------------------------------------------------------------------------------------

TEST_F(FirmwareTest, HeartbeatIsRepliedWithTokenTimeAndFlags) {
  start();
  now_us = 123456789;
  deliver(kLaserChannel, frameOf(kHeartbeat, 42, Bytes().u32(0xDEADBEEF).v));
  std::vector<Sent> replies = sentOf(kLaserChannel, kHeartbeatReply);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].frame.seq, 42);  // echoes the request
  const std::vector<uint8_t> expected = {0xEF, 0xBE, 0xAD, 0xDE, 0x15, 0xCD, 0x5B,
                                         0x07, 0x00, 0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(payloadOf(replies[0].frame), expected);

  send(kTriggerChannel, kTriggerStart, Bytes().u32(10000).u32(2000));
  runTo(now_us + 500);  // inside the first exposure
  deliver(kTriggerChannel, frameOf(kHeartbeat, 43, Bytes().u32(1).v));
  replies = sentOf(kTriggerChannel, kHeartbeatReply);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].frame.payload[12], kFlagTriggering | kFlagExposing);
  EXPECT_EQ(sentOf(kTriggerChannel, kAck).size(), 1u);
  EXPECT_EQ(sentOf(kTriggerChannel, kAck)[0].frame.payload[0], kTriggerStart);
}

TEST_F(FirmwareTest, StatusPayloadBytes) {
  start();
  startScanning({0x3}, 10000, 2000);  // pulses at 0, 10000, 20000
  runTo(25000);
  std::vector<uint8_t> corrupt = frameOf(kHeartbeat, 9, Bytes().u32(9).v);
  corrupt[5] ^= 0xFF;
  deliver(kLaserChannel, corrupt);  // a CRC error: the lasers are disarmed by a fault
  send(kLaserChannel, kHeartbeat, Bytes().u32(1));
  deliver(kLaserChannel, frameOf(kGetStatus, 77, {}));
  std::vector<Sent> status = sentOf(kLaserChannel, kStatus);
  ASSERT_EQ(status.size(), 1u);
  EXPECT_EQ(status[0].frame.seq, 77);
  const std::vector<uint8_t> laser_channel = {
      0x05,                    // triggering | laser fault
      0x00, 0x00,              // lasers on
      0x04, 0x00, 0x00, 0x00,  // frames ok: schedule, enable, heartbeat, get status
      0x01, 0x00, 0x00, 0x00,  // errors
      0x01, 0x00, 0x00, 0x00,  // crc errors
      0x00, 0x00, 0x00, 0x00,  // truncated
      0x00, 0x00, 0x00, 0x00,  // watchdog trips
      0x03, 0x00, 0x00, 0x00,  // pulses
      0x01, 0x00, 0x00, 0x00,  // laser faults
      0x00, 0x00};             // reserved
  EXPECT_EQ(payloadOf(status[0].frame), laser_channel);

  // Re-armed, then asked on the trigger channel during the pulse at 30000.
  send(kLaserChannel, kLaserEnable);
  runTo(31000);
  send(kTriggerChannel, kGetStatus);
  status = sentOf(kTriggerChannel, kStatus);
  ASSERT_EQ(status.size(), 1u);
  const std::vector<uint8_t> trigger_channel = {
      0x23,                    // triggering | armed | exposing
      0x03, 0x00,              // lasers 0 and 1 on
      0x02, 0x00, 0x00, 0x00,  // frames ok: trigger start, get status
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00,  // no errors of any kind on this channel
      0x04, 0x00, 0x00, 0x00,  // pulses
      0x01, 0x00, 0x00, 0x00,  // laser faults
      0x00, 0x00};
  EXPECT_EQ(payloadOf(status[0].frame), trigger_channel);
}

TEST_F(FirmwareTest, UnknownChannelIsIgnored) {
  start();
  const std::vector<uint8_t> frame = frameOf(kHeartbeat, 1, Bytes().u32(1).v);
  fw->receive(kChannelCount, frame.data(), static_cast<uint16_t>(frame.size()), 0);
  fw->receive(200, frame.data(), static_cast<uint16_t>(frame.size()), 0);
  EXPECT_TRUE(board.sent.empty());
  for (uint8_t c = 0; c < kChannelCount; ++c) EXPECT_EQ(fw->counters(c).frames_ok, 0u);
}

// ---- Trigger and lasers -----------------------------------------------------------------------

TEST_F(FirmwareTest, AlternatingScheduleFiresExactPulses) {
  start();
  now_us = 1000;
  startScanning({0x1, 0x2}, 20000, 5000);
  runTo(151000);  // pulses at 1000 + 20000 k, k = 0..7
  ASSERT_EQ(board.trigger.size(), 16u);
  ASSERT_EQ(board.lasers.size(), 16u);
  const std::vector<Sent> events = sentOf(kTriggerChannel, kTriggerEvent);
  ASSERT_EQ(events.size(), 8u);
  for (uint32_t k = 0; k < 8; ++k) {
    const uint64_t start_us = 1000 + 20000 * k;
    const uint16_t mask = k % 2 == 0 ? 0x1 : 0x2;
    EXPECT_EQ(board.trigger[2 * k].t_us, start_us);
    EXPECT_EQ(board.trigger[2 * k].value, 1u);
    EXPECT_EQ(board.trigger[2 * k + 1].t_us, start_us + 5000);
    EXPECT_EQ(board.trigger[2 * k + 1].value, 0u);
    EXPECT_EQ(board.lasers[2 * k].t_us, start_us);
    EXPECT_EQ(board.lasers[2 * k].value, mask);
    EXPECT_EQ(board.lasers[2 * k + 1].t_us, start_us + 5000);
    EXPECT_EQ(board.lasers[2 * k + 1].value, 0u);

    PayloadReader r(events[k].frame.payload, events[k].frame.size);
    EXPECT_EQ(r.u32(), k);          // pulses before this one since power-up
    EXPECT_EQ(r.u64(), start_us);   // the scheduled start
    EXPECT_EQ(r.u32(), 5000u);
    EXPECT_EQ(r.u16(), mask);
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(events[k].frame.seq, k);  // the trigger channel's own counter
  }
  EXPECT_EQ(fw->pulses(), 8u);
  EXPECT_EQ(board.violations, 0u);
}

TEST_F(FirmwareTest, PulsesStayOnTheirGridWhenTheTicksAreLate) {
  config.laser_watchdog_ms = 2000;  // no heartbeats needed: their ticks would be off the grid
  start();
  tick_at_deadlines = false;
  now_us = 1037;
  startScanning({0x1}, 10030, 3000);
  // A board's loop ticking every 100 us only: each edge comes at the first tick after it is due
  // (the first pulse at the tick right after the command), but the schedule is t0 + k * period
  // with no drift, and the events report the scheduled times.
  runTo(1000000);
  const std::vector<Sent> events = sentOf(kTriggerChannel, kTriggerEvent);
  ASSERT_EQ(events.size(), 100u);  // 1037 + 10030 k <= 1000000 for k = 0 .. 99
  for (uint32_t k = 0; k < events.size(); ++k) {
    PayloadReader r(events[k].frame.payload, events[k].frame.size);
    r.u32();
    const uint64_t scheduled_us = 1037 + 10030ULL * k;
    EXPECT_EQ(r.u64(), scheduled_us);
    EXPECT_EQ(board.trigger[2 * k].t_us, k == 0 ? 1037 : (scheduled_us + 99) / 100 * 100) << k;
    EXPECT_EQ(board.trigger[2 * k + 1].t_us, (scheduled_us + 3000 + 99) / 100 * 100);
  }
}

TEST_F(FirmwareTest, AmbientFrameScheduleLeavesEveryThirdPulseDark) {
  start();
  startScanning({0x1, 0x2, 0x0}, 10000, 3000);
  runTo(55000);  // pulses at 0 .. 50000
  const std::vector<Sent> events = sentOf(kTriggerChannel, kTriggerEvent);
  ASSERT_EQ(events.size(), 6u);
  const uint16_t expected[6] = {0x1, 0x2, 0x0, 0x1, 0x2, 0x0};
  for (size_t k = 0; k < 6; ++k) {
    PayloadReader r(events[k].frame.payload, events[k].frame.size);
    r.u32();
    EXPECT_EQ(r.u64(), 10000 * k);
    r.u32();
    EXPECT_EQ(r.u16(), expected[k]) << "pulse " << k;
  }
  // Lasers switched on for the four lit pulses only; the camera triggered for all six.
  ASSERT_EQ(board.lasers.size(), 8u);
  EXPECT_EQ(board.lasers[4].t_us, 30000u);
  EXPECT_EQ(board.lasers[4].value, 0x1u);
  EXPECT_EQ(board.trigger.size(), 12u);
  EXPECT_EQ(board.trigger[4].t_us, 20000u);  // the dark pulse
  EXPECT_EQ(board.trigger[4].value, 1u);
}

TEST_F(FirmwareTest, LaserWatchdogDisarmsTheLasers200msAfterTheLastHeartbeat) {
  config.laser_count = 1;
  start();
  tick_at_deadlines = false;
  now_us = 1000;
  startScanning({0x1}, 10000, 8000);  // lit from 1000 + 10000 k for 8 ms
  // A board's loop: ticks every 100 us only. Heartbeats every 50 ms off that grid: on the trigger
  // and joint channels at 3037 + 50000 k, on the laser channel 25 ms later until 478037.
  const uint64_t last_laser_heartbeat_us = 478037;
  for (uint64_t t = 3037; t <= 1000000; t += 25000) {
    const bool laser_turn = (t - 3037) / 25000 % 2 == 1;
    if (laser_turn && t > last_laser_heartbeat_us) continue;
    runTo(t);  // and the loop ticks once right after what it received
    if (laser_turn) {
      send(kLaserChannel, kHeartbeat, Bytes().u32(1));
    } else {
      send(kTriggerChannel, kHeartbeat, Bytes().u32(1));
      send(kJointChannel, kHeartbeat, Bytes().u32(1));
    }
  }
  runTo(1000000);

  const std::vector<Sent> errors = sentOf(kLaserChannel, kError);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(payloadOf(errors[0].frame), Bytes().u8(kWatchdog).u32(1).v);
  const uint64_t reaction_us = errors[0].t_us - last_laser_heartbeat_us;
  printf("laser watchdog: disarmed %.3f ms after the last heartbeat (timeout 200 ms, tick 0.1 ms)\n",
         reaction_us / 1000.0);
  EXPECT_GE(reaction_us, 200000u);
  EXPECT_LE(reaction_us, 200100u);  // within one tick
  EXPECT_EQ(reaction_us, 200063u);  // the first tick of the grid at or after 678037

  // It tripped inside the exposure begun at 671000: the lasers went off then, not at its end.
  ASSERT_GE(board.lasers.size(), 2u);
  const Level& last_off = board.lasers.back();
  EXPECT_EQ(last_off.value, 0u);
  EXPECT_EQ(last_off.t_us, errors[0].t_us);
  EXPECT_EQ(board.lasers[board.lasers.size() - 2].t_us, 671000u);
  EXPECT_EQ(board.lasers[board.lasers.size() - 2].value, 0x1u);
  EXPECT_FALSE(fw->lasersArmed());
  EXPECT_EQ(fw->laserFaults(), 1u);
  EXPECT_EQ(fw->counters(kLaserChannel).watchdog_trips, 1u);
  EXPECT_EQ(fw->stateFlags() & (kFlagLaserFault | kFlagLasersArmed), kFlagLaserFault);
  // The camera keeps triggering (its channel is fed); the pulses stay dark.
  EXPECT_TRUE(fw->triggering());
  EXPECT_EQ(fw->pulses(), 100u);
  const std::vector<Sent> events = sentOf(kTriggerChannel, kTriggerEvent);
  EXPECT_EQ(events.back().frame.payload[16], 0u);
  EXPECT_EQ(board.violations, 0u);
  EXPECT_EQ(fw->counters(kTriggerChannel).watchdog_trips, 0u);
}

TEST_F(FirmwareTest, AHeartbeatAfterTheTimeoutTripsTheWatchdogEvenBeforeATick) {
  start();
  startScanning({0x1}, 10000, 2000);  // the laser channel's last frame at 0
  runTo(100000);
  now_us = 200000;  // due now; the loop has not ticked yet when the heartbeat arrives
  send(kLaserChannel, kHeartbeat, Bytes().u32(1));
  EXPECT_FALSE(fw->lasersArmed());
  const std::vector<Sent> errors = sentOf(kLaserChannel, kError);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].frame.payload[0], kWatchdog);
  EXPECT_EQ(fw->counters(kLaserChannel).watchdog_trips, 1u);
  EXPECT_EQ(sentOf(kLaserChannel, kHeartbeatReply).size(), 1u);  // and then the heartbeat counts
}

TEST_F(FirmwareTest, TriggerStopSwitchesTheLasersOffAtOnce) {
  start();
  startScanning({0x3}, 10000, 8000);
  runTo(3000);
  send(kTriggerChannel, kTriggerStop);
  ASSERT_EQ(board.lasers.size(), 2u);
  EXPECT_EQ(board.lasers[1].t_us, 3000u);
  EXPECT_EQ(board.lasers[1].value, 0u);
  ASSERT_EQ(board.trigger.size(), 2u);
  EXPECT_EQ(board.trigger[1].t_us, 3000u);
  EXPECT_EQ(board.trigger[1].value, 0u);
  runTo(40000);
  EXPECT_EQ(board.trigger.size(), 2u);  // no more pulses
  EXPECT_FALSE(fw->triggering());
  // Not a fault: a new start lights the lasers again, and the sequence goes on from power-up.
  EXPECT_TRUE(fw->lasersArmed());
  send(kTriggerChannel, kTriggerStart, Bytes().u32(10000).u32(8000));
  runTo(41000);
  EXPECT_EQ(fw->lasersOn(), 0x3);
  const std::vector<Sent> events = sentOf(kTriggerChannel, kTriggerEvent);
  ASSERT_EQ(events.size(), 2u);
  PayloadReader r(events[1].frame.payload, events[1].frame.size);
  EXPECT_EQ(r.u32(), 1u);
  EXPECT_EQ(r.u64(), 40000u);
}

TEST_F(FirmwareTest, TriggerChannelWatchdogStopsThePulses) {
  start();
  now_us = 1000;
  startScanning({0x1}, 10000, 2000);  // the trigger channel's last frame at 1000
  runWithHeartbeats(1500000, 1 << kLaserChannel, 1000 + 50000);
  // Link watchdog 1000 ms: the pulses at 1000 .. 991000 ran, the one due at 1001000 did not.
  EXPECT_EQ(fw->pulses(), 100u);
  EXPECT_FALSE(fw->triggering());
  const std::vector<Sent> errors = sentOf(kTriggerChannel, kError);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].t_us, 1001000u);
  EXPECT_EQ(payloadOf(errors[0].frame), Bytes().u8(kWatchdog).u32(1).v);
  EXPECT_EQ(board.trigger.back().value, 0u);
  EXPECT_EQ(board.trigger.back().t_us, 993000u);
  EXPECT_EQ(fw->counters(kTriggerChannel).watchdog_trips, 1u);
  // Un-watched until its next frame: no second trip.
  EXPECT_EQ(fw->laserFaults(), 0u);
}

TEST_F(FirmwareTest, CommandOnTheWrongChannelIsRefusedAndDisarms) {
  start();
  startScanning({0x1}, 10000, 2000);
  ASSERT_TRUE(fw->lasersArmed());
  deliver(kTriggerChannel, frameOf(kLaserEnable, 50, {}));
  deliver(kJointChannel, frameOf(kTriggerStart, 51, Bytes().u32(20000).u32(1000).v));
  const std::vector<Sent> nacks_trigger = sentOf(kTriggerChannel, kNack);
  ASSERT_EQ(nacks_trigger.size(), 1u);
  EXPECT_EQ(nacks_trigger[0].frame.seq, 50);
  EXPECT_EQ(payloadOf(nacks_trigger[0].frame), Bytes().u8(kLaserEnable).u8(kWrongChannel).v);
  const std::vector<Sent> nacks_joint = sentOf(kJointChannel, kNack);
  ASSERT_EQ(nacks_joint.size(), 1u);
  EXPECT_EQ(payloadOf(nacks_joint[0].frame), Bytes().u8(kTriggerStart).u8(kWrongChannel).v);
  EXPECT_FALSE(fw->lasersArmed());
  EXPECT_EQ(fw->laserFaults(), 1u);
  EXPECT_EQ(fw->counters(kTriggerChannel).errors, 1u);
  EXPECT_EQ(fw->counters(kJointChannel).errors, 1u);
  EXPECT_EQ(fw->counters(kJointChannel).frames_ok, 1u);  // well formed: it fed the watchdog
}

TEST_F(FirmwareTest, BadArgumentsAreRefusedWithTheirCode) {
  start();
  const struct {
    uint8_t channel, type;
    Bytes payload;
    ErrorCode code;
  } cases[] = {
      {kLaserChannel, kLaserEnable, Bytes(), kNotAllowed},  // no schedule yet
      {kTriggerChannel, kTriggerStart, Bytes().u32(20000).u32(9), kBadArgument},  // exposure < 10
      {kTriggerChannel, kTriggerStart, Bytes().u32(20000).u32(20000), kBadArgument},  // = period
      {kTriggerChannel, kTriggerStart, Bytes().u32(9999).u32(1000), kBadArgument},  // < min period
      {kLaserChannel, kLaserSchedule, Bytes().u8(0), kBadArgument},
      {kLaserChannel, kLaserSchedule, Bytes().u8(9).u16(1).u16(1).u16(1).u16(1).u16(1).u16(1)
                                          .u16(1).u16(1).u16(1), kBadArgument},
      {kLaserChannel, kLaserSchedule, Bytes().u8(2).u16(0x1).u16(0x4), kBadArgument},  // laser 2
      {kLaserChannel, kLaserPower, Bytes().u8(2).u8(50), kBadArgument},
      {kLaserChannel, kLaserPower, Bytes().u8(1).u8(101), kBadArgument},
      {kJointChannel, kSetWatchdog, Bytes().u16(49), kBadArgument},
      {kLaserChannel, kSetWatchdog, Bytes().u16(5001), kBadArgument},
      {kJointChannel, kJointLimits, Bytes().u32(0).u32(1000), kBadArgument},
      {kJointChannel, kJointLimits, Bytes().u32(1000).u32(0), kBadArgument},
  };
  uint8_t seq = 100;
  for (const auto& c : cases) {
    const size_t before = sentOf(c.channel, kNack).size();
    deliver(c.channel, frameOf(c.type, seq, c.payload.v));
    const std::vector<Sent> nacks = sentOf(c.channel, kNack);
    ASSERT_EQ(nacks.size(), before + 1) << "type " << int(c.type);
    EXPECT_EQ(nacks.back().frame.seq, seq);
    EXPECT_EQ(payloadOf(nacks.back().frame), Bytes().u8(c.type).u8(c.code).v)
        << "type " << int(c.type) << " seq " << int(seq);
    ++seq;
  }
  EXPECT_FALSE(fw->triggering());
  EXPECT_TRUE(sentOf(kLaserChannel, kAck).empty());
  EXPECT_EQ(fw->counters(kLaserChannel).errors, 7u);

  // Framing-level problems are errors, not refusals: a payload of the wrong size for its type,
  // a schedule whose size disagrees with its steps, an unknown or a device-to-host type.
  deliver(kTriggerChannel, frameOf(kTriggerStart, 1, Bytes().u32(20000).v));
  deliver(kLaserChannel, frameOf(kLaserSchedule, 2, Bytes().u8(3).u16(1).u16(2).v));
  deliver(kJointChannel, frameOf(0x7F, 3, {}));
  deliver(kJointChannel, frameOf(kAck, 4, Bytes().u8(1).v));
  std::vector<Sent> errors = sentOf(kTriggerChannel, kError);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].frame.payload[0], kBadLength);
  errors = sentOf(kLaserChannel, kError);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(payloadOf(errors[0].frame), Bytes().u8(kBadLength).u32(8).v);  // the 8th error
  errors = sentOf(kJointChannel, kError);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0].frame.payload[0], kUnknownType);
  EXPECT_EQ(errors[1].frame.payload[0], kUnknownType);
  EXPECT_FALSE(fw->triggering());
}

// ---- Joint ----------------------------------------------------------------------------------------
// Defaults: 4096 counts/rev, 288000 microsteps/rev; 60 deg/s = 48000 microsteps/s,
// 100 deg/s^2 = 80000 microsteps/s^2.
constexpr double kMaxRate = 48000.0;
constexpr double kTwoPi = 6.283185307179586;
constexpr uint8_t kJointMask = 1 << kJointChannel;
constexpr double kMaxRateChange = 80000.0;  // per second

TEST_F(FirmwareTest, JointVelocityRampRespectsTheAcceleration) {
  start();
  send(kJointChannel, kJointVelocity, Bytes().i32(500000));  // 0.5 rad/s
  const uint64_t command_us = now_us;
  runWithHeartbeats(1000000, kJointMask);
  // 0.5 rad/s = 22918.3 microsteps/s, reached after 22918.3 / 80000 = 0.28648 s.
  ASSERT_GE(board.rates.size(), 2u);
  const double target = 500000e-6 / kTwoPi * 288000.0;
  EXPECT_NEAR(board.rates.back().microsteps_per_s, target, 0.01);
  // Between any two rate changes, no more than the acceleration allows (float rounding aside).
  double excess = -1.0;
  for (size_t i = 1; i < board.rates.size(); ++i) {
    const double change = fabs(board.rates[i].microsteps_per_s - board.rates[i - 1].microsteps_per_s);
    const double allowed = kMaxRateChange * (board.rates[i].t_us - board.rates[i - 1].t_us) * 1e-6;
    excess = std::max(excess, change - allowed);
  }
  EXPECT_LT(excess, 0.01);
  const double reached_s = (board.rates.back().t_us - command_us) * 1e-6;
  EXPECT_NEAR(reached_s, 0.28648, 0.0002);  // so it does use the whole acceleration
  EXPECT_FALSE(sentOf(kJointChannel, kEncoderSample).back().frame.payload[18] & kJointAtLimit);

  // Beyond the limit: clamped to 60 deg/s, and the samples say so.
  send(kJointChannel, kJointVelocity, Bytes().i32(-2000000));
  runWithHeartbeats(1900000, kJointMask);
  EXPECT_NEAR(board.rate(), -kMaxRate, 0.05);  // float rounding
  const Frame& sample = sentOf(kJointChannel, kEncoderSample).back().frame;
  PayloadReader r(sample.payload, sample.size);
  r.u64();
  r.u16();
  r.i32();
  EXPECT_NEAR(r.i32(), -1047198, 1);  // the commanded speed, urad/s
  EXPECT_EQ(r.u8(), kJointMoving | kJointAtLimit);

  // Without heartbeats the joint channel's watchdog (1000 ms) decelerates it to rest.
  runTo(4000000);
  EXPECT_EQ(board.rate(), 0.0f);
  const std::vector<Sent> errors = sentOf(kJointChannel, kError);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].t_us, 2900000u);
  EXPECT_EQ(errors[0].frame.payload[0], kWatchdog);
  // From -48000 at 80000 per second: at rest 0.6 s later.
  size_t at_rest = board.rates.size() - 1;
  EXPECT_NEAR((board.rates[at_rest].t_us - errors[0].t_us) * 1e-6, 0.6, 0.0002);
}

// Reads an encoder sample: multi-turn count = turns * 4096 + count.
struct Sample {
  uint64_t t_us;
  uint16_t count;
  int32_t turns;
  int32_t speed_urad_s;
  uint8_t flags;
};
Sample readSample(const Frame& f) {
  PayloadReader r(f.payload, f.size);
  Sample s;
  s.t_us = r.u64();
  s.count = r.u16();
  s.turns = r.i32();
  s.speed_urad_s = r.i32();
  s.flags = r.u8();
  EXPECT_TRUE(r.ok());
  return s;
}

TEST_F(FirmwareTest, PositionMoveArrivesWithinOneCount) {
  board.initial_counts = 100.0;
  start();
  runTo(1000);
  // 5000 counts ahead: 5100 counts = 7823302 urad. Trapezoid: 5000 / 682.667 + 682.667 / 1137.78
  // = 7.3242 + 0.6000 s.
  send(kJointChannel, kJointPosition, Bytes().i32(7823302).u32(0));
  const uint64_t command_us = now_us;
  runWithHeartbeats(10000000, kJointMask);
  const Sample last = readSample(sentOf(kJointChannel, kEncoderSample).back().frame);
  EXPECT_EQ(last.flags, kJointAtTarget);
  EXPECT_EQ(last.speed_urad_s, 0);
  EXPECT_NEAR(last.turns * 4096 + last.count, 5100, 1);
  EXPECT_NEAR(board.trueCounts(), 5100.0, 1.0);
  double peak = 0.0;
  for (const Rate& r : board.rates) peak = r.microsteps_per_s > peak ? r.microsteps_per_s : peak;
  EXPECT_NEAR(peak, kMaxRate, 0.05);
  EXPECT_EQ(board.rates.back().microsteps_per_s, 0.0f);
  const double duration_s = (board.rates.back().t_us - command_us) * 1e-6;
  printf("position move of 5000 counts: at rest after %.4f s (trapezoid 7.9242 s), %.3f counts "
         "from the target\n", duration_s, board.trueCounts() - 5100.0);
  EXPECT_NEAR(duration_s, 7.9242, 0.005);
  EXPECT_EQ(fw->stateFlags() & kFlagJointMoving, 0);
}

TEST_F(FirmwareTest, HomingTakesTheShortWayAndZeroesTheTurns) {
  board.initial_counts = 3000.0;  // nearest zero: 1096 counts ahead
  start();
  runTo(1000);
  send(kJointChannel, kJointHome, Bytes().u32(0));
  runWithHeartbeats(3000000, kJointMask);
  Sample last = readSample(sentOf(kJointChannel, kEncoderSample).back().frame);
  EXPECT_EQ(last.flags, kJointHomed | kJointAtTarget);
  EXPECT_NEAR(last.turns * 4096.0 + last.count, 0.0, 1.0);
  EXPECT_NEAR(board.trueCounts(), 4096.0, 1.0);
  for (const Rate& r : board.rates) EXPECT_GE(r.microsteps_per_s, 0.0f);  // forward only
  EXPECT_TRUE(fw->stateFlags() & kFlagJointHomed);

  // A position move from home is counted from there: -90 deg = -1024 counts.
  send(kJointChannel, kJointPosition, Bytes().i32(-1570796).u32(0));
  runWithHeartbeats(6000000, kJointMask);
  last = readSample(sentOf(kJointChannel, kEncoderSample).back().frame);
  EXPECT_EQ(last.turns, -1);
  EXPECT_NEAR(last.count, 3072, 1);
  EXPECT_NEAR(board.trueCounts(), 4096.0 - 1024.0, 1.0);
}

TEST_F(FirmwareTest, HomingAfterTwoTurnsGoesBackToTheNearestZero) {
  board.initial_counts = 1000.0;
  start();
  runTo(1000);
  // Two turns ahead: 9192 counts = 14100351 urad.
  send(kJointChannel, kJointPosition, Bytes().i32(14100351).u32(0));
  runWithHeartbeats(14000000, kJointMask);
  Sample last = readSample(sentOf(kJointChannel, kEncoderSample).back().frame);
  EXPECT_EQ(last.turns, 2);
  EXPECT_NEAR(last.count, 1000, 1);
  EXPECT_EQ(last.flags & kJointHomed, 0);

  const size_t rates_before = board.rates.size();
  send(kJointChannel, kJointHome, Bytes().u32(0));
  runWithHeartbeats(17000000, kJointMask);
  last = readSample(sentOf(kJointChannel, kEncoderSample).back().frame);
  EXPECT_TRUE(last.flags & kJointHomed);
  EXPECT_NEAR(last.turns * 4096.0 + last.count, 0.0, 1.0);
  EXPECT_NEAR(board.trueCounts(), 2 * 4096.0, 1.0);  // 1000 counts back, not 3096 ahead
  for (size_t i = rates_before; i < board.rates.size(); ++i) {
    EXPECT_LE(board.rates[i].microsteps_per_s, 0.0f);
  }
}

TEST_F(FirmwareTest, EncoderSamplesArePeriodicAndUnwrapTheTurns) {
  board.initial_counts = 4000.0;
  start();
  send(kJointChannel, kJointVelocity, Bytes().i32(500000));  // 325.95 counts/s
  runWithHeartbeats(1000000, kJointMask);
  const std::vector<Sent> samples = sentOf(kJointChannel, kEncoderSample);
  ASSERT_EQ(samples.size(), 201u);  // at 0, 5000 .. 1000000
  int64_t previous = -1;
  int wraps = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample s = readSample(samples[i].frame);
    EXPECT_EQ(s.t_us, 5000 * i);
    EXPECT_EQ(samples[i].t_us, s.t_us);
    const int64_t counts = s.turns * 4096LL + s.count;
    EXPECT_GE(counts, previous);  // forward, through the wrap
    if (i > 0 && s.count < readSample(samples[i - 1].frame).count) ++wraps;
    previous = counts;
  }
  EXPECT_EQ(wraps, 1);
  const Sample last = readSample(samples.back().frame);
  EXPECT_EQ(last.turns, 1);
  // 4000 + 325.95 * (1 - 0.28648 / 2) = 4279.3 counts travelled to: count 183.
  EXPECT_NEAR(last.count, 183, 1);
  EXPECT_NEAR(last.speed_urad_s, 500000, 1);
  EXPECT_EQ(last.flags, kJointMoving);
}

// ---- Fuzz -----------------------------------------------------------------------------------------

// A genuine command with random fields, none of its bytes after the sync equal to kSync0 (so that
// once it is broken, nothing in it can start a frame again).
std::vector<uint8_t> randomCommandFrame(std::mt19937& rng) {
  for (;;) {
    Bytes p;
    uint8_t type = 0;
    switch (rng() % 7) {
      case 0: type = kHeartbeat; p.u32(rng() % FakeBoard::kMixedToken); break;
      case 1: type = kTriggerStop; break;
      case 2: type = kLaserEnable; break;
      case 3: type = kTriggerStart; p.u32(10000 + rng() % 50000).u32(10 + rng() % 9000); break;
      case 4: type = kLaserSchedule; p.u8(1).u16(rng() % 4); break;
      case 5: type = kJointVelocity; p.i32(static_cast<int32_t>(rng() % 2000000) - 1000000); break;
      default: type = kGetStatus; break;
    }
    const std::vector<uint8_t> f = frameOf(type, static_cast<uint8_t>(rng()), p.v);
    bool clean = true;
    for (size_t i = 2; i < f.size(); ++i) clean = clean && f[i] != kSync0;
    if (clean) return f;
  }
}

TEST_F(FirmwareTest, FuzzedLinksNeverLeaveTheLasersOnAfterAnError) {
  std::mt19937 rng(20261213);
  board.record = false;
  start();
  startScanning({0x1, 0x2, 0x3}, 10000, 4000);  // the trigger's grid: 10000 k from 0
  const uint64_t trigger_start_us = now_us;
  send(kJointChannel, kHeartbeat, Bytes().u32(0));
  ASSERT_TRUE(board.lasers_allowed);

  // A reference parser per channel sees the same bytes: every frame it yields must be exactly the
  // bytes that arrived last, with their CRC.
  FrameParser reference[kChannelCount];
  std::vector<uint8_t> history[kChannelCount];
  uint64_t reference_frames = 0, reference_mismatches = 0;
  uint64_t garbage_bytes[kChannelCount] = {};

  // The link at 10 us per byte, in random pieces, with the loop running between them.
  auto deliverSlowly = [&](uint8_t channel, const std::vector<uint8_t>& bytes) {
    size_t i = 0;
    while (i < bytes.size()) {
      const size_t n = std::min(bytes.size() - i, static_cast<size_t>(1 + rng() % 64));
      const std::vector<uint8_t> piece(bytes.begin() + i, bytes.begin() + i + n);
      deliver(channel, piece);
      for (uint8_t b : piece) {
        history[channel].push_back(b);
        if (reference[channel].feed(b, now_us) == FrameParser::kFrame) {
          ++reference_frames;
          const Frame& f = reference[channel].frame();
          const std::vector<uint8_t> wire = frameOf(f.type, f.seq, payloadOf(f));
          const std::vector<uint8_t>& h = history[channel];
          if (h.size() < wire.size() ||
              !std::equal(wire.begin(), wire.end(), h.end() - wire.size())) {
            ++reference_mismatches;
          }
        }
      }
      if (history[channel].size() > 4096) {
        history[channel].erase(history[channel].begin(), history[channel].end() - 64);
      }
      i += n;
      runTo(now_us + 10 * n);
    }
  };
  auto randomBytes = [&](size_t n) {
    std::vector<uint8_t> v(n);
    for (uint8_t& b : v) b = static_cast<uint8_t>(rng());
    return v;
  };

  enum Kind { kGarbage, kFlipped, kBadLengthByte, kTruncatedCopy, kMixed, kEnable, kKinds };
  uint64_t rounds[kKinds] = {}, exact_mismatches[kKinds] = {};
  uint64_t flipped_crc_errors = 0, bad_length_errors = 0, truncated_errors = 0;
  uint64_t clean_heartbeats[kChannelCount] = {0, 0, 1};  // the joint's first, above
  uint32_t token = 1;
  const uint64_t kGarbagePerChannel = 2000000;
  while (garbage_bytes[0] < kGarbagePerChannel || garbage_bytes[1] < kGarbagePerChannel ||
         garbage_bytes[2] < kGarbagePerChannel) {
    // The parsers are idle after the last round's quiet gap: these heartbeats must get through.
    for (uint8_t c = 0; c < kChannelCount; ++c) {
      deliverSlowly(c, frameOf(kHeartbeat, static_cast<uint8_t>(token), Bytes().u32(token).v));
      ++token;
      ++clean_heartbeats[c];
    }
    const uint32_t pick = rng() % 10;
    const Kind kind = pick < 4 ? kGarbage
                      : pick == 4 ? kFlipped
                      : pick == 5 ? kBadLengthByte
                      : pick == 6 ? kTruncatedCopy
                      : pick < 9 ? kMixed : kEnable;
    const uint8_t channel =
        kind == kEnable ? static_cast<uint8_t>(kLaserChannel) : static_cast<uint8_t>(rng() % 3);
    const ChannelCounters before = fw->counters(channel);
    ++rounds[kind];
    std::vector<uint8_t> bytes;
    if (kind == kGarbage) {
      bytes = randomBytes(1 + rng() % 512);
      garbage_bytes[channel] += bytes.size();
    } else if (kind == kFlipped) {
      bytes = randomCommandFrame(rng);
      bytes[3 + rng() % (bytes.size() - 3)] ^= static_cast<uint8_t>(1 + rng() % 255);
    } else if (kind == kBadLengthByte) {
      bytes = randomCommandFrame(rng);
      do bytes[2] = static_cast<uint8_t>(kMaxPayload + 1 + rng() % (255 - kMaxPayload));
      while (bytes[2] == kSync0);
    } else if (kind == kTruncatedCopy) {
      bytes = randomCommandFrame(rng);
      bytes.resize(2 + rng() % (bytes.size() - 2));
    } else if (kind == kMixed) {
      for (uint32_t k = 1 + rng() % 8; k > 0; --k) {
        std::vector<uint8_t> part;
        switch (rng() % 5) {
          case 0: part = randomBytes(1 + rng() % 64); garbage_bytes[channel] += part.size(); break;
          case 1: part = frameOf(kHeartbeat, 0, Bytes().u32(FakeBoard::kMixedToken + k).v); break;
          case 2: part = randomCommandFrame(rng); part.resize(1 + rng() % (part.size() - 1)); break;
          case 3: part = randomCommandFrame(rng); part[2 + rng() % (part.size() - 2)] ^= 0x40; break;
          default: part = frameOf(kLaserEnable, 0, {}); break;
        }
        bytes = concat(bytes, part);
      }
    } else {
      bytes = frameOf(kLaserEnable, static_cast<uint8_t>(token), {});
    }
    deliverSlowly(channel, bytes);
    runTo(now_us + 25000);  // quiet: every parser times out to idle
    const ChannelCounters& after = fw->counters(channel);
    const uint32_t errors = after.errors - before.errors;
    const uint32_t crc = after.crc_errors - before.crc_errors;
    const uint32_t truncated = after.truncated - before.truncated;
    if (kind == kFlipped) {
      flipped_crc_errors += crc;
      if (errors != 1 || crc != 1) ++exact_mismatches[kind];
    } else if (kind == kBadLengthByte) {
      bad_length_errors += errors - crc - truncated;
      if (errors != 1 || crc != 0 || truncated != 0) ++exact_mismatches[kind];
    } else if (kind == kTruncatedCopy) {
      truncated_errors += truncated;
      if (errors != 1 || truncated != 1) ++exact_mismatches[kind];
    } else if (kind == kEnable) {
      if (errors != 0 || !fw->lasersArmed()) ++exact_mismatches[kind];
    }
  }
  const uint64_t end_us = now_us;

  printf("fuzz: %llu/%llu/%llu garbage bytes, rounds: %llu garbage, %llu flipped, %llu bad length, "
         "%llu truncated, %llu mixed, %llu enable; %llu pulses, %llu with lasers on; %.0f s simulated\n",
         (unsigned long long)garbage_bytes[0], (unsigned long long)garbage_bytes[1],
         (unsigned long long)garbage_bytes[2], (unsigned long long)rounds[kGarbage],
         (unsigned long long)rounds[kFlipped], (unsigned long long)rounds[kBadLengthByte],
         (unsigned long long)rounds[kTruncatedCopy], (unsigned long long)rounds[kMixed],
         (unsigned long long)rounds[kEnable], (unsigned long long)fw->pulses(),
         (unsigned long long)board.laser_on_calls, end_us * 1e-6);

  // Safety: never on after an error until a genuine re-enable; never outside an exposure.
  EXPECT_EQ(board.violations, 0u);
  EXPECT_GT(board.laser_on_calls, 5000u);  // the property was exercised
  EXPECT_EQ(fw->laserFaults(), board.faults_seen);
  // Each deliberately broken frame is exactly one error of its kind.
  for (int k = 0; k < kKinds; ++k) EXPECT_EQ(exact_mismatches[k], 0u) << "kind " << k;
  EXPECT_EQ(flipped_crc_errors, rounds[kFlipped]);
  EXPECT_EQ(bad_length_errors, rounds[kBadLengthByte]);
  EXPECT_EQ(truncated_errors, rounds[kTruncatedCopy]);
  // Every error was reported on its channel; no watchdog tripped (the heartbeats got through).
  for (uint8_t c = 0; c < kChannelCount; ++c) {
    EXPECT_EQ(fw->counters(c).errors, board.errors_seen[c]) << "channel " << int(c);
    EXPECT_EQ(fw->counters(c).watchdog_trips, 0u);
    EXPECT_EQ(board.clean_replies[c], clean_heartbeats[c]);
  }
  EXPECT_EQ(board.output_errors, 0u);
  // The parser yields nothing but what was sent.
  EXPECT_EQ(reference_mismatches, 0u);
  EXPECT_GE(reference_frames, clean_heartbeats[0] * 3 + rounds[kEnable]);
  // No broken frame stopped or changed the trigger: a pulse every 10 ms throughout.
  EXPECT_TRUE(fw->triggering());
  EXPECT_EQ(fw->pulses(), (end_us - trigger_start_us) / 10000 + 1);
}

}  // namespace
}  // namespace scanner_fw
