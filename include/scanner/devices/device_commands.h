// Typed helpers over the microcontroller's protocol (firmware/src/protocol.h): event decoders and
// one sender per command, in SI units (seconds, radians, percent) converted to the wire's integer
// units here. ROS-free.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "protocol.h"
#include "scanner/devices/firmware_link.h"

namespace scanner {

// ---- Names for messages -------------------------------------------------------------------------

// "bad CRC", "bad length", "unknown type", "wrong channel", "bad argument", "not allowed",
// "truncated", "watchdog" ("error 42" otherwise).
std::string errorCodeName(uint8_t code);

// ---- Event decoders: empty when the frame is of another type or its payload size is wrong ------

// kTriggerEvent: one camera exposure.
struct TriggerPulse {
  uint32_t sequence = 0;  // pulse counter since power-up
  uint64_t start_us = 0;  // exposure start, device clock
  uint32_t exposure_us = 0;
  uint16_t laser_mask = 0;  // the schedule's lasers for this pulse (bit i: laser i)
};
std::optional<TriggerPulse> decodeTriggerEvent(const scanner_fw::Frame& frame);

// kEncoderSample: the joint's absolute encoder.
struct EncoderSampleRaw {
  uint64_t time_us = 0;      // device clock
  uint16_t count = 0;        // raw count, 0 .. 2^encoder_bits - 1
  int32_t turns = 0;         // whole turns from the home (or power-up) zero
  int32_t speed_urad_s = 0;  // commanded speed
  uint8_t flags = 0;         // scanner_fw::JointFlags
};
std::optional<EncoderSampleRaw> decodeEncoderSample(const scanner_fw::Frame& frame);

// kStatus.
std::optional<scanner_fw::StatusPayload> decodeStatus(const scanner_fw::Frame& frame);

// kError: a protocol error or a watchdog trip on the channel.
struct DeviceErrorEvent {
  uint8_t code = 0;           // scanner_fw::ErrorCode (errorCodeName)
  uint32_t errors_total = 0;  // the channel's count
};
std::optional<DeviceErrorEvent> decodeError(const scanner_fw::Frame& frame);

// ---- Commands: each sends one message on `link` and waits for its kAck -------------------------
// False with *error (FirmwareLink::command's, or "period_s 0.001 is out of range ...") on failure;
// arguments are range-checked here before anything is sent. error may be null.

// Trigger channel: pulses every period_s (10 ms .. 4294 s), high for exposure_s (< period_s).
bool triggerStart(FirmwareLink& link, double period_s, double exposure_s, std::string* error);
bool triggerStop(FirmwareLink& link, std::string* error);

// Laser channel: pulse k fires masks[k % size] (1..kMaxScheduleSteps masks).
bool laserSchedule(FirmwareLink& link, const std::vector<uint16_t>& masks, std::string* error);
// Laser output `laser` (0..kMaxLasers-1; every laser wired to it) at percent (0..100, rounded to
// whole percent).
bool laserPower(FirmwareLink& link, uint8_t laser, double percent, std::string* error);
bool laserEnable(FirmwareLink& link, std::string* error);
bool laserDisable(FirmwareLink& link, std::string* error);

// Any channel: this channel's watchdog timeout (0.05 .. 5 s).
bool setWatchdog(FirmwareLink& link, double timeout_s, std::string* error);

// Joint channel. Angles in radians of the encoder's multi-turn angle; speeds rad/s.
bool jointVelocity(FirmwareLink& link, double rad_s, std::string* error);
// max_speed_rad_s 0: the firmware's limit.
bool jointPosition(FirmwareLink& link, double target_rad, double max_speed_rad_s,
                   std::string* error);
bool jointStop(FirmwareLink& link, std::string* error);
bool jointHome(FirmwareLink& link, double max_speed_rad_s, std::string* error);
bool jointLimits(FirmwareLink& link, double max_speed_rad_s, double max_accel_rad_s2,
                 std::string* error);

// kGetStatus -> kStatus.
std::optional<scanner_fw::StatusPayload> getStatus(FirmwareLink& link, std::string* error);

// ---- Payload builders: the senders use these; tests and the simulator may too -----------------
// Each writes the payload into out (at least kMaxPayload bytes) and returns its size. Values are
// converted and rounded, not range-checked.
uint8_t buildTriggerStart(uint32_t period_us, uint32_t exposure_us, uint8_t* out);
uint8_t buildLaserSchedule(const std::vector<uint16_t>& masks, uint8_t* out);
uint8_t buildLaserPower(uint8_t laser, uint8_t percent, uint8_t* out);
uint8_t buildSetWatchdog(uint16_t timeout_ms, uint8_t* out);
uint8_t buildJointVelocity(int32_t speed_urad_s, uint8_t* out);
uint8_t buildJointPosition(int32_t target_urad, uint32_t max_speed_urad_s, uint8_t* out);
uint8_t buildJointHome(uint32_t max_speed_urad_s, uint8_t* out);
uint8_t buildJointLimits(uint32_t max_speed_urad_s, uint32_t max_accel_urad_s2, uint8_t* out);

}  // namespace scanner
