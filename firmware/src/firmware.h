// The scanner microcontroller's logic: the camera trigger timer, the laser schedule, the joint's
// motion control and encoder stream, one protocol parser and heartbeat watchdog per channel.
// Hardware is reached only through Board, so the same code runs on the board (board_teensy/),
// in the emulated device on a pseudo-terminal (tools/firmware_emulator) and inside scanner_sim.
//
// Safety: a laser emits only while all of these hold: the lasers are armed (kLaserEnable), the
// trigger runs, an exposure is in progress, the schedule's mask for this pulse has its bit, and
// the laser channel's watchdog has been fed within its timeout. Any protocol error on any channel,
// the laser watchdog, kTriggerStop, the trigger channel's watchdog and kLaserDisable switch the
// lasers off at once; after a fault they stay off until the next kLaserEnable.
//
// Plain C++11, no heap, no standard library. Not thread-safe: one caller drives receive() and
// tick() (the board's main loop, or the emulator's and simulator's single thread).
#pragma once

#include <stdint.h>

#include "protocol.h"

namespace scanner_fw {

// What the firmware drives and reads. Times are the board's microsecond clock.
class Board {
 public:
  virtual ~Board() {}
  // The camera's trigger input: high for the exposure (the camera in trigger-width mode).
  virtual void setTrigger(bool high) = 0;
  // Laser i emits when bit i of `mask` is set, at power_percent[i] (PWM).
  virtual void setLasers(uint16_t mask, const uint8_t* power_percent) = 0;
  // The stepper's step rate, microsteps per second, signed (the board's step timer).
  virtual void setStepRate(float microsteps_per_s) = 0;
  // The absolute encoder's raw count, 0 .. 2^encoder_bits - 1.
  virtual uint16_t readEncoder() = 0;
  // Sends bytes to the host on a channel.
  virtual void write(uint8_t channel, const uint8_t* data, uint16_t size) = 0;
};

struct FirmwareConfig {
  uint8_t laser_count = 2;               // laser outputs wired (1..kMaxLasers)
  uint8_t encoder_bits = 12;             // counts per revolution = 2^bits
  float microsteps_per_rev = 288000.0f;  // joint revolution: 200 steps x 16 microsteps x 90:1 worm
  uint32_t encoder_period_us = 5000;     // kEncoderSample every 5 ms (200 Hz)
  uint16_t laser_watchdog_ms = 200;      // laser channel: no frame this long -> lasers off
  uint16_t link_watchdog_ms = 1000;      // trigger and joint channels: -> trigger stops, joint stops
  uint32_t max_speed_urad_s = 1047198;   // 60 deg/s
  uint32_t max_accel_urad_s2 = 1745329;  // 100 deg/s^2
  uint32_t min_period_us = 10000;        // fastest trigger: 100 Hz
};

// Counters of one channel, as kStatus reports them.
struct ChannelCounters {
  uint32_t frames_ok = 0;       // well-formed commands (CRC, type and length right), refused or not
  uint32_t errors = 0;          // every kError and kNack sent on the channel (watchdog trips too)
  uint32_t crc_errors = 0;
  uint32_t truncated = 0;
  uint32_t watchdog_trips = 0;
};

class Firmware {
 public:
  // Does not touch the board: its set-up leaves the trigger low, the lasers off and the stepper at
  // rest. A laser_count or encoder_bits beyond the hardware's range is held to that range.
  Firmware(Board& board, const FirmwareConfig& config);

  // Bytes received from the host on a channel at now_us.
  void receive(uint8_t channel, const uint8_t* data, uint16_t size, uint64_t now_us);
  // Runs the timers (trigger edges, watchdogs, joint control, encoder samples). Call at least
  // every 100 us on a board; the simulator calls it at every deadline (nextDeadline_us()).
  // An edge comes at the first tick at or after its time; kTriggerEvent reports the scheduled
  // time (t0 + k * period, t0 the kTriggerStart's arrival) and its sequence counts the pulses
  // since power-up (0 for the first), so that a device restart shows as a jump back.
  void tick(uint64_t now_us);
  // The next time at which tick() has something to do: a trigger edge, an encoder sample or a
  // watchdog expiry (a truncated frame is noticed at the first tick after its timeout).
  uint64_t nextDeadline_us() const;

  // State, for the emulator, the simulator and tests.
  uint16_t lasersOn() const { return lasers_on_; }
  bool lasersArmed() const { return armed_; }
  bool triggering() const { return triggering_; }
  uint32_t pulses() const { return pulses_; }
  uint32_t laserFaults() const { return laser_faults_; }
  const ChannelCounters& counters(uint8_t channel) const { return channels_[channel].counters; }
  uint8_t stateFlags() const;
  const FirmwareConfig& config() const { return config_; }

 private:
  struct ChannelState {
    FrameParser parser;
    ChannelCounters counters;
    uint64_t last_frame_us = 0;
    bool watched = false;  // armed by the first valid frame; reset when it trips
    uint16_t watchdog_ms = 0;
    uint8_t tx_seq = 0;
  };

  void handleFrame(uint8_t channel, const Frame& frame, uint64_t now_us);
  // The commands of each role; kOk is acknowledged, anything else refused with that code.
  ErrorCode anyChannelCommand(uint8_t channel, const Frame& frame);
  ErrorCode triggerCommand(const Frame& frame, uint64_t now_us);
  ErrorCode laserCommand(const Frame& frame);
  ErrorCode jointCommand(const Frame& frame);
  void protocolError(uint8_t channel, ErrorCode code);
  void send(uint8_t channel, uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t size);
  void ack(uint8_t channel, const Frame& request);
  void nack(uint8_t channel, const Frame& request, ErrorCode code);
  void sendStatus(uint8_t channel, const Frame& request);
  void laserFault();
  void applyLasers();
  void stopTrigger();
  void startPulse(uint64_t start_us);  // start_us: the scheduled time, on the period's grid
  void endPulse(uint64_t now_us);
  void runJoint(uint64_t now_us);
  void updateEncoder();  // reads the board's encoder and unwraps it into turns_
  void arrive();         // a position move or homing is within a count of its target
  uint8_t jointFlags() const;
  double countsPerRev() const { return static_cast<double>(1UL << config_.encoder_bits); }
  double uradToCounts(double urad) const;
  double maxSpeedCounts() const;  // counts/s
  double maxAccelCounts() const;  // counts/s^2
  void sendEncoderSample(uint64_t now_us);
  int64_t encoderCounts() const;  // multi-turn, counts from the home (or power-up) zero
  void checkWatchdogs(uint64_t now_us);

  Board& board_;
  FirmwareConfig config_;
  ChannelState channels_[kChannelCount];

  // Trigger and lasers.
  bool triggering_ = false;
  bool exposing_ = false;
  uint32_t period_us_ = 0;
  uint32_t exposure_us_ = 0;
  uint64_t next_pulse_us_ = 0;
  uint64_t pulse_end_us_ = 0;
  uint32_t pulses_ = 0;         // since power-up
  uint32_t pulse_index_ = 0;    // since kTriggerStart: picks the schedule step
  uint16_t schedule_[kMaxScheduleSteps];
  uint8_t schedule_steps_ = 0;
  uint8_t power_[kMaxLasers];
  bool armed_ = false;
  bool laser_fault_ = false;
  uint32_t laser_faults_ = 0;
  uint16_t pulse_mask_ = 0;     // the schedule's mask for the pulse in progress
  uint16_t lasers_on_ = 0;

  // Joint.
  enum JointMode : uint8_t { kIdle, kVelocity, kPosition, kHoming };
  JointMode joint_mode_ = kIdle;
  float speed_ = 0.0f;          // current, counts/s (encoder counts)
  float target_speed_ = 0.0f;   // velocity mode, counts/s
  float move_speed_ = 0.0f;     // position and homing: the speed limit of this move, counts/s
  double position_counts_ = 0;  // open-loop position integrated from the step rate, counts
  double target_counts_ = 0;    // position and homing
  bool homed_ = false;
  bool at_target_ = false;
  bool clamped_ = false;
  uint32_t max_speed_urad_s_;
  uint32_t max_accel_urad_s2_;
  uint16_t last_raw_ = 0;
  int32_t turns_ = 0;
  int32_t zero_raw_ = 0;        // raw count taken as zero (homing sets it to 0)
  bool have_raw_ = false;
  uint64_t last_joint_us_ = 0;
  float step_rate_ = 0.0f;      // last sent to the board, microsteps/s (the board starts at rest)
  uint64_t next_sample_us_ = 0;
};

}  // namespace scanner_fw
