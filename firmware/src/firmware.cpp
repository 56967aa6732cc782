#include "firmware.h"

#include <math.h>

namespace scanner_fw {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr uint8_t kAnyChannel = kChannelCount;
constexpr int kNotACommand = -1;
constexpr int kVariableSize = -2;
// A position move has arrived within this much of its target (counts) ...
constexpr double kArriveCounts = 0.5;
// ... at a speed it stops from within that distance again: v^2 / (2 a) <= 0.5 count.
inline double arriveSpeed(double accel_counts_s2) { return sqrt(accel_counts_s2); }

// The payload size of a host command, kVariableSize for kLaserSchedule, kNotACommand otherwise.
int commandSize(uint8_t type) {
  switch (type) {
    case kHeartbeat: return 4;
    case kGetStatus: return 0;
    case kSetWatchdog: return 2;
    case kTriggerStart: return 8;
    case kTriggerStop: return 0;
    case kLaserSchedule: return kVariableSize;
    case kLaserPower: return 2;
    case kLaserEnable: return 0;
    case kLaserDisable: return 0;
    case kJointVelocity: return 4;
    case kJointPosition: return 8;
    case kJointStop: return 0;
    case kJointHome: return 4;
    case kJointLimits: return 8;
    default: return kNotACommand;
  }
}

// The channel whose role a command belongs to (kAnyChannel for the common ones).
uint8_t commandChannel(uint8_t type) {
  if (type < kTriggerStart) return kAnyChannel;
  if (type < kLaserSchedule) return kTriggerChannel;
  if (type < kJointVelocity) return kLaserChannel;
  return kJointChannel;
}

inline double clampAbs(double v, double limit) { return v > limit ? limit : (v < -limit ? -limit : v); }

}  // namespace

Firmware::Firmware(Board& board, const FirmwareConfig& config)
    : board_(board),
      config_(config),
      max_speed_urad_s_(config.max_speed_urad_s),
      max_accel_urad_s2_(config.max_accel_urad_s2) {
  // No exceptions on a microcontroller: a configuration beyond the hardware's range is held to it.
  if (config_.laser_count < 1) config_.laser_count = 1;
  if (config_.laser_count > kMaxLasers) config_.laser_count = kMaxLasers;
  if (config_.encoder_bits < 1) config_.encoder_bits = 1;
  if (config_.encoder_bits > 16) config_.encoder_bits = 16;
  if (config_.encoder_period_us == 0) config_.encoder_period_us = 1;
  memset(schedule_, 0, sizeof(schedule_));
  memset(power_, 100, sizeof(power_));
  for (uint8_t c = 0; c < kChannelCount; ++c) {
    channels_[c].watchdog_ms =
        c == kLaserChannel ? config_.laser_watchdog_ms : config_.link_watchdog_ms;
  }
}

// ---- Input ---------------------------------------------------------------------------------------

void Firmware::receive(uint8_t channel, const uint8_t* data, uint16_t size, uint64_t now_us) {
  if (channel >= kChannelCount) return;
  // A frame arriving after an expiry the loop has not ticked yet must not hide that expiry.
  checkWatchdogs(now_us);
  FrameParser& parser = channels_[channel].parser;
  for (uint16_t i = 0; i < size; ++i) {
    const FrameParser::Result result = parser.feed(data[i], now_us);
    if (result == FrameParser::kFrame) {
      handleFrame(channel, parser.frame(), now_us);
    } else if (result == FrameParser::kErrorResult) {
      protocolError(channel, parser.lastError());
    }
  }
}

void Firmware::handleFrame(uint8_t channel, const Frame& frame, uint64_t now_us) {
  const int size = commandSize(frame.type);
  if (size == kNotACommand) {
    protocolError(channel, kUnknownType);
    return;
  }
  const bool size_ok = size == kVariableSize
                           ? frame.size >= 1 && frame.size == 1 + 2 * frame.payload[0]
                           : frame.size == size;
  if (!size_ok) {
    protocolError(channel, kBadLength);
    return;
  }
  // A well-formed command: it feeds the watchdog even when it is refused below.
  ChannelState& state = channels_[channel];
  ++state.counters.frames_ok;
  state.last_frame_us = now_us;
  state.watched = true;

  const uint8_t role = commandChannel(frame.type);
  if (role != kAnyChannel && role != channel) {
    nack(channel, frame, kWrongChannel);
    return;
  }
  if (frame.type == kHeartbeat) {
    PayloadReader in(frame.payload, frame.size);
    uint8_t out[13];
    PayloadWriter w(out);
    w.u32(in.u32());
    w.u64(now_us);
    w.u8(stateFlags());
    send(channel, kHeartbeatReply, frame.seq, out, w.size());
    return;
  }
  if (frame.type == kGetStatus) {
    sendStatus(channel, frame);
    return;
  }
  ErrorCode code = kOk;
  switch (role) {
    case kAnyChannel: code = anyChannelCommand(channel, frame); break;
    case kTriggerChannel: code = triggerCommand(frame, now_us); break;
    case kLaserChannel: code = laserCommand(frame); break;
    default: code = jointCommand(frame); break;
  }
  if (code == kOk) {
    ack(channel, frame);
  } else {
    nack(channel, frame, code);
  }
}

ErrorCode Firmware::anyChannelCommand(uint8_t channel, const Frame& frame) {
  PayloadReader in(frame.payload, frame.size);
  if (frame.type == kSetWatchdog) {
    const uint16_t timeout_ms = in.u16();
    if (timeout_ms < 50 || timeout_ms > 5000) return kBadArgument;
    channels_[channel].watchdog_ms = timeout_ms;
  }
  return kOk;
}

ErrorCode Firmware::triggerCommand(const Frame& frame, uint64_t now_us) {
  PayloadReader in(frame.payload, frame.size);
  if (frame.type == kTriggerStop) {
    stopTrigger();
    return kOk;
  }
  const uint32_t period_us = in.u32();
  const uint32_t exposure_us = in.u32();
  if (exposure_us < 10 || exposure_us >= period_us || period_us < config_.min_period_us) {
    return kBadArgument;
  }
  // A restart cuts the exposure in progress short and starts a new grid at now.
  if (exposing_) endPulse(now_us);
  triggering_ = true;
  period_us_ = period_us;
  exposure_us_ = exposure_us;
  next_pulse_us_ = now_us;
  pulse_index_ = 0;
  return kOk;
}

ErrorCode Firmware::laserCommand(const Frame& frame) {
  PayloadReader in(frame.payload, frame.size);
  const uint32_t wired = (1UL << config_.laser_count) - 1;
  switch (frame.type) {
    case kLaserSchedule: {
      const uint8_t steps = in.u8();
      if (steps < 1 || steps > kMaxScheduleSteps) return kBadArgument;
      uint16_t masks[kMaxScheduleSteps];
      for (uint8_t i = 0; i < steps; ++i) {
        masks[i] = in.u16();
        if (masks[i] & ~wired) return kBadArgument;
      }
      memcpy(schedule_, masks, sizeof(masks[0]) * steps);
      schedule_steps_ = steps;
      return kOk;
    }
    case kLaserPower: {
      const uint8_t laser = in.u8();
      const uint8_t percent = in.u8();
      if (laser >= config_.laser_count || percent > 100) return kBadArgument;
      power_[laser] = percent;
      if (lasers_on_ != 0) board_.setLasers(lasers_on_, power_);
      return kOk;
    }
    case kLaserEnable:
      if (schedule_steps_ == 0) return kNotAllowed;
      // From the next pulse on: an exposure already running stays dark.
      armed_ = true;
      laser_fault_ = false;
      return kOk;
    default:  // kLaserDisable
      armed_ = false;
      applyLasers();
      return kOk;
  }
}

ErrorCode Firmware::jointCommand(const Frame& frame) {
  PayloadReader in(frame.payload, frame.size);
  const double vmax = maxSpeedCounts();
  switch (frame.type) {
    case kJointVelocity: {
      const double speed = uradToCounts(in.i32());
      clamped_ = fabs(speed) > vmax;
      target_speed_ = static_cast<float>(clampAbs(speed, vmax));
      joint_mode_ = kVelocity;
      at_target_ = false;
      return kOk;
    }
    case kJointPosition:
    case kJointHome: {
      const int32_t target_urad = frame.type == kJointPosition ? in.i32() : 0;
      const uint32_t limit_urad_s = in.u32();
      const double limit = limit_urad_s == 0 ? vmax : uradToCounts(limit_urad_s);
      clamped_ = limit > vmax;
      move_speed_ = static_cast<float>(limit > vmax ? vmax : limit);
      at_target_ = false;
      if (frame.type == kJointPosition) {
        target_counts_ = uradToCounts(target_urad);
        joint_mode_ = kPosition;
        return kOk;
      }
      // The nearest raw zero, the shortest way round.
      updateEncoder();
      const double cpr = countsPerRev();
      const double here = static_cast<double>(encoderCounts());
      target_counts_ = last_raw_ < cpr / 2 ? here - last_raw_ : here + (cpr - last_raw_);
      joint_mode_ = kHoming;
      return kOk;
    }
    case kJointStop:
      joint_mode_ = kIdle;
      at_target_ = false;
      clamped_ = false;
      return kOk;
    default: {  // kJointLimits
      const uint32_t speed_urad_s = in.u32();
      const uint32_t accel_urad_s2 = in.u32();
      if (speed_urad_s == 0 || accel_urad_s2 == 0) return kBadArgument;
      max_speed_urad_s_ = speed_urad_s;
      max_accel_urad_s2_ = accel_urad_s2;
      return kOk;
    }
  }
}

// ---- Replies and errors ------------------------------------------------------------------------

void Firmware::send(uint8_t channel, uint8_t type, uint8_t seq, const uint8_t* payload,
                    uint8_t size) {
  uint8_t out[kMaxFrame];
  const uint16_t length = encodeFrame(type, seq, payload, size, out);
  if (length > 0) board_.write(channel, out, length);
}

void Firmware::ack(uint8_t channel, const Frame& request) {
  send(channel, kAck, request.seq, &request.type, 1);
}

void Firmware::nack(uint8_t channel, const Frame& request, ErrorCode code) {
  laserFault();  // the outputs safe first, then the report
  ++channels_[channel].counters.errors;
  const uint8_t out[2] = {request.type, static_cast<uint8_t>(code)};
  send(channel, kNack, request.seq, out, 2);
}

void Firmware::protocolError(uint8_t channel, ErrorCode code) {
  laserFault();
  ChannelState& state = channels_[channel];
  ++state.counters.errors;
  if (code == kBadCrc) ++state.counters.crc_errors;
  if (code == kTruncated) ++state.counters.truncated;
  uint8_t out[5];
  PayloadWriter w(out);
  w.u8(code);
  w.u32(state.counters.errors);
  send(channel, kError, state.tx_seq++, out, w.size());
}

void Firmware::sendStatus(uint8_t channel, const Frame& request) {
  const ChannelCounters& c = channels_[channel].counters;
  uint8_t out[kStatusPayloadSize];
  PayloadWriter w(out);
  w.u8(stateFlags());
  w.u16(lasers_on_);
  w.u32(c.frames_ok);
  w.u32(c.errors);
  w.u32(c.crc_errors);
  w.u32(c.truncated);
  w.u32(c.watchdog_trips);
  w.u32(pulses_);
  w.u32(laser_faults_);
  // The fields take 31 bytes; kStatusPayloadSize says 33: the last two are reserved, zero.
  while (w.size() < kStatusPayloadSize) w.u8(0);
  send(channel, kStatus, request.seq, out, w.size());
}

uint8_t Firmware::stateFlags() const {
  uint8_t flags = 0;
  if (triggering_) flags |= kFlagTriggering;
  if (armed_) flags |= kFlagLasersArmed;
  if (laser_fault_) flags |= kFlagLaserFault;
  if (speed_ != 0.0f) flags |= kFlagJointMoving;
  if (homed_) flags |= kFlagJointHomed;
  if (exposing_) flags |= kFlagExposing;
  return flags;
}

void Firmware::checkWatchdogs(uint64_t now_us) {
  for (uint8_t c = 0; c < kChannelCount; ++c) {
    ChannelState& state = channels_[c];
    if (!state.watched ||
        now_us < state.last_frame_us + static_cast<uint64_t>(state.watchdog_ms) * 1000) {
      continue;
    }
    state.watched = false;
    ++state.counters.watchdog_trips;
    ++state.counters.errors;
    if (c == kLaserChannel) {
      laserFault();
    } else if (c == kTriggerChannel) {
      stopTrigger();
    } else {
      joint_mode_ = kIdle;
      at_target_ = false;
    }
    uint8_t out[5];
    PayloadWriter w(out);
    w.u8(kWatchdog);
    w.u32(state.counters.errors);
    send(c, kError, state.tx_seq++, out, w.size());
  }
}

// ---- Trigger and lasers -----------------------------------------------------------------------

void Firmware::laserFault() {
  if (armed_) {
    armed_ = false;
    laser_fault_ = true;
    ++laser_faults_;
  }
  applyLasers();
}

void Firmware::applyLasers() {
  const uint16_t on = exposing_ && armed_ ? pulse_mask_ : 0;
  if (on == lasers_on_) return;
  lasers_on_ = on;
  board_.setLasers(on, power_);
}

void Firmware::stopTrigger() {
  triggering_ = false;
  if (exposing_) endPulse(0);
}

void Firmware::startPulse(uint64_t start_us) {
  exposing_ = true;
  pulse_end_us_ = start_us + exposure_us_;
  next_pulse_us_ = start_us + period_us_;
  const uint16_t wired = static_cast<uint16_t>((1UL << config_.laser_count) - 1);
  pulse_mask_ = armed_ && channels_[kLaserChannel].watched && schedule_steps_ > 0
                    ? schedule_[pulse_index_ % schedule_steps_] & wired
                    : 0;
  board_.setTrigger(true);  // the camera's exposure first, then the light inside it
  applyLasers();
  uint8_t out[18];
  PayloadWriter w(out);
  w.u32(pulses_);
  w.u64(start_us);
  w.u32(exposure_us_);
  w.u16(pulse_mask_);
  send(kTriggerChannel, kTriggerEvent, channels_[kTriggerChannel].tx_seq++, out, w.size());
  ++pulses_;
  ++pulse_index_;
}

void Firmware::endPulse(uint64_t /*now_us*/) {
  exposing_ = false;
  pulse_mask_ = 0;
  applyLasers();  // the light off before the exposure ends
  board_.setTrigger(false);
}

// ---- Joint ------------------------------------------------------------------------------------

double Firmware::uradToCounts(double urad) const { return urad * 1e-6 * countsPerRev() / kTwoPi; }

double Firmware::maxSpeedCounts() const { return uradToCounts(max_speed_urad_s_); }

double Firmware::maxAccelCounts() const { return uradToCounts(max_accel_urad_s2_); }

int64_t Firmware::encoderCounts() const {
  return static_cast<int64_t>(turns_) * (1L << config_.encoder_bits) + last_raw_ - zero_raw_;
}

void Firmware::updateEncoder() {
  const int32_t cpr = 1L << config_.encoder_bits;
  const uint16_t raw = static_cast<uint16_t>(board_.readEncoder() & (cpr - 1));
  if (!have_raw_) {
    have_raw_ = true;  // turns count from power-up: the multi-turn angle starts in [0, 2 pi)
  } else {
    const int32_t step = static_cast<int32_t>(raw) - last_raw_;
    if (step > cpr / 2) --turns_;
    if (step < -cpr / 2) ++turns_;
  }
  last_raw_ = raw;
}

void Firmware::arrive() {
  at_target_ = true;
  if (joint_mode_ == kHoming) {
    // target_counts_ is where the raw count is 0: that becomes the multi-turn zero.
    const double cpr = countsPerRev();
    const int32_t turns = static_cast<int32_t>(floor((target_counts_ + zero_raw_) / cpr + 0.5));
    turns_ -= turns;
    zero_raw_ = 0;
    position_counts_ -= target_counts_;
    target_counts_ = 0;
    homed_ = true;
  }
  joint_mode_ = kIdle;  // and the remaining (< kArriveCounts) is decelerated at the limit
}

void Firmware::runJoint(uint64_t now_us) {
  if (!have_raw_) {
    updateEncoder();
    position_counts_ = static_cast<double>(encoderCounts());
    last_joint_us_ = now_us;
  }
  const double dt_s = now_us > last_joint_us_ ? (now_us - last_joint_us_) * 1e-6 : 0.0;
  last_joint_us_ = now_us;
  position_counts_ += speed_ * dt_s;
  updateEncoder();
  // The stepper's open-loop position resolves below a count; the encoder bounds it (lost steps).
  const double measured = static_cast<double>(encoderCounts());
  if (position_counts_ > measured + 1) position_counts_ = measured + 1;
  if (position_counts_ < measured - 1) position_counts_ = measured - 1;

  const double vmax = maxSpeedCounts();
  const double accel = maxAccelCounts();
  double desired = 0.0;
  if (joint_mode_ == kVelocity) {
    desired = clampAbs(target_speed_, vmax);
  } else if (joint_mode_ == kPosition || joint_mode_ == kHoming) {
    const double error = target_counts_ - position_counts_;
    if (fabs(error) <= kArriveCounts && fabs(speed_) <= arriveSpeed(accel)) {
      arrive();
    } else {
      const double limit = move_speed_ < vmax ? move_speed_ : vmax;
      const double brake = sqrt(2.0 * accel * fabs(error));
      desired = (error > 0 ? 1.0 : -1.0) * (brake < limit ? brake : limit);
    }
  }
  const double change = clampAbs(desired - speed_, accel * dt_s);
  speed_ = static_cast<float>(speed_ + change);
  if (fabs(desired - speed_) < 1e-6) speed_ = static_cast<float>(desired);

  const float rate = static_cast<float>(speed_ * config_.microsteps_per_rev / countsPerRev());
  if (rate != step_rate_) {
    step_rate_ = rate;
    board_.setStepRate(rate);
  }
}

uint8_t Firmware::jointFlags() const {
  uint8_t flags = 0;
  if (speed_ != 0.0f) flags |= kJointMoving;
  if (homed_) flags |= kJointHomed;
  if (at_target_) flags |= kJointAtTarget;
  if (clamped_) flags |= kJointAtLimit;
  return flags;
}

void Firmware::sendEncoderSample(uint64_t now_us) {
  uint8_t out[19];
  PayloadWriter w(out);
  w.u64(now_us);
  w.u16(last_raw_);
  w.i32(turns_);
  const double speed_urad_s = speed_ * kTwoPi * 1e6 / countsPerRev();
  w.i32(static_cast<int32_t>(floor(speed_urad_s + 0.5)));
  w.u8(jointFlags());
  send(kJointChannel, kEncoderSample, channels_[kJointChannel].tx_seq++, out, w.size());
}

// ---- Timers -----------------------------------------------------------------------------------

void Firmware::tick(uint64_t now_us) {
  for (uint8_t c = 0; c < kChannelCount; ++c) {
    if (channels_[c].parser.poll(now_us) == FrameParser::kErrorResult) {
      protocolError(c, channels_[c].parser.lastError());
    }
  }
  checkWatchdogs(now_us);

  if (exposing_ && now_us >= pulse_end_us_) endPulse(now_us);
  if (triggering_ && !exposing_ && now_us >= next_pulse_us_) {
    // A tick so late that a whole exposure passed skips that pulse rather than shorten it to
    // nothing; the grid stays t0 + k * period.
    while (now_us >= next_pulse_us_ + exposure_us_) next_pulse_us_ += period_us_;
    if (now_us >= next_pulse_us_) startPulse(next_pulse_us_);
  }

  runJoint(now_us);
  if (next_sample_us_ == 0) next_sample_us_ = now_us;  // the first sample at the first tick
  if (now_us >= next_sample_us_) {
    sendEncoderSample(now_us);
    while (next_sample_us_ <= now_us) next_sample_us_ += config_.encoder_period_us;
  }
}

uint64_t Firmware::nextDeadline_us() const {
  uint64_t deadline = next_sample_us_;
  if (exposing_ && pulse_end_us_ < deadline) deadline = pulse_end_us_;
  if (triggering_ && !exposing_ && next_pulse_us_ < deadline) deadline = next_pulse_us_;
  for (uint8_t c = 0; c < kChannelCount; ++c) {
    const ChannelState& state = channels_[c];
    if (!state.watched) continue;
    const uint64_t expiry = state.last_frame_us + static_cast<uint64_t>(state.watchdog_ms) * 1000;
    if (expiry < deadline) deadline = expiry;
  }
  return deadline;
}

}  // namespace scanner_fw
