#include "scanner/devices/device_commands.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace scanner {
namespace {

namespace fw = scanner_fw;

bool fail(std::string* error, const std::string& message) {
  if (error) *error = message;
  return false;
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", v);
  return text;
}

// Rounds to the wire's integer, or empty when the value does not fit (or is not finite).
template <typename Int>
std::optional<Int> toWire(double value) {
  if (!std::isfinite(value)) return std::nullopt;
  const double r = std::round(value);
  if (r < static_cast<double>(std::numeric_limits<Int>::min()) ||
      r > static_cast<double>(std::numeric_limits<Int>::max())) {
    return std::nullopt;
  }
  return static_cast<Int>(r);
}

bool send(FirmwareLink& link, uint8_t type, const uint8_t* payload, uint8_t size,
          std::string* error) {
  return link.command(type, payload, size, error);
}

}  // namespace

std::string errorCodeName(uint8_t code) {
  switch (code) {
    case fw::kOk:
      return "ok";
    case fw::kBadCrc:
      return "bad CRC";
    case fw::kBadLength:
      return "bad length";
    case fw::kUnknownType:
      return "unknown type";
    case fw::kWrongChannel:
      return "wrong channel";
    case fw::kBadArgument:
      return "bad argument";
    case fw::kNotAllowed:
      return "not allowed";
    case fw::kTruncated:
      return "truncated";
    case fw::kWatchdog:
      return "watchdog";
    default:
      return "error " + std::to_string(code);
  }
}

std::optional<TriggerPulse> decodeTriggerEvent(const fw::Frame& frame) {
  if (frame.type != fw::kTriggerEvent) return std::nullopt;
  fw::PayloadReader r(frame.payload, frame.size);
  TriggerPulse p;
  p.sequence = r.u32();
  p.start_us = r.u64();
  p.exposure_us = r.u32();
  p.laser_mask = r.u16();
  if (!r.ok()) return std::nullopt;
  return p;
}

std::optional<EncoderSampleRaw> decodeEncoderSample(const fw::Frame& frame) {
  if (frame.type != fw::kEncoderSample) return std::nullopt;
  fw::PayloadReader r(frame.payload, frame.size);
  EncoderSampleRaw s;
  s.time_us = r.u64();
  s.count = r.u16();
  s.turns = r.i32();
  s.speed_urad_s = r.i32();
  s.flags = r.u8();
  if (!r.ok()) return std::nullopt;
  return s;
}

std::optional<fw::StatusPayload> decodeStatus(const fw::Frame& frame) {
  // The fields take 31 of the 33 bytes; the rest are reserved.
  if (frame.type != fw::kStatus || frame.size != fw::kStatusPayloadSize) return std::nullopt;
  fw::PayloadReader r(frame.payload, frame.size);
  fw::StatusPayload s;
  s.state_flags = r.u8();
  s.lasers_on = r.u16();
  s.frames_ok = r.u32();
  s.errors = r.u32();
  s.crc_errors = r.u32();
  s.truncated = r.u32();
  s.watchdog_trips = r.u32();
  s.pulses = r.u32();
  s.laser_faults = r.u32();
  if (!r.ok(false)) return std::nullopt;
  return s;
}

std::optional<DeviceErrorEvent> decodeError(const fw::Frame& frame) {
  if (frame.type != fw::kError) return std::nullopt;
  fw::PayloadReader r(frame.payload, frame.size);
  DeviceErrorEvent e;
  e.code = r.u8();
  e.errors_total = r.u32();
  if (!r.ok()) return std::nullopt;
  return e;
}

// ---- Payload builders ---------------------------------------------------------------------------

uint8_t buildTriggerStart(uint32_t period_us, uint32_t exposure_us, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.u32(period_us);
  w.u32(exposure_us);
  return w.size();
}

uint8_t buildLaserSchedule(const std::vector<uint16_t>& masks, uint8_t* out) {
  fw::PayloadWriter w(out);
  const size_t steps = std::min<size_t>(masks.size(), fw::kMaxScheduleSteps);
  w.u8(static_cast<uint8_t>(steps));
  for (size_t i = 0; i < steps; ++i) w.u16(masks[i]);
  return w.size();
}

uint8_t buildLaserPower(uint8_t laser, uint8_t percent, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.u8(laser);
  w.u8(percent);
  return w.size();
}

uint8_t buildSetWatchdog(uint16_t timeout_ms, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.u16(timeout_ms);
  return w.size();
}

uint8_t buildJointVelocity(int32_t speed_urad_s, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.i32(speed_urad_s);
  return w.size();
}

uint8_t buildJointPosition(int32_t target_urad, uint32_t max_speed_urad_s, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.i32(target_urad);
  w.u32(max_speed_urad_s);
  return w.size();
}

uint8_t buildJointHome(uint32_t max_speed_urad_s, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.u32(max_speed_urad_s);
  return w.size();
}

uint8_t buildJointLimits(uint32_t max_speed_urad_s, uint32_t max_accel_urad_s2, uint8_t* out) {
  fw::PayloadWriter w(out);
  w.u32(max_speed_urad_s);
  w.u32(max_accel_urad_s2);
  return w.size();
}

// ---- Senders ------------------------------------------------------------------------------------

bool triggerStart(FirmwareLink& link, double period_s, double exposure_s, std::string* error) {
  const auto period_us = toWire<uint32_t>(period_s * 1e6);
  const auto exposure_us = toWire<uint32_t>(exposure_s * 1e6);
  if (!period_us || *period_us == 0) {
    return fail(error, "triggerStart: period_s " + number(period_s) +
                           " is out of range; give a period of 0.01 (100 Hz) .. 4294 s");
  }
  if (!exposure_us || *exposure_us == 0 || *exposure_us >= *period_us) {
    return fail(error, "triggerStart: exposure_s " + number(exposure_s) +
                           " must be > 0 and shorter than the period " + number(period_s) + " s");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kTriggerStart, payload,
              buildTriggerStart(*period_us, *exposure_us, payload), error);
}

bool triggerStop(FirmwareLink& link, std::string* error) {
  return send(link, fw::kTriggerStop, nullptr, 0, error);
}

bool laserSchedule(FirmwareLink& link, const std::vector<uint16_t>& masks, std::string* error) {
  if (masks.empty() || masks.size() > fw::kMaxScheduleSteps) {
    return fail(error, "laserSchedule: " + std::to_string(masks.size()) + " masks; give 1.." +
                           std::to_string(fw::kMaxScheduleSteps) +
                           " (pulse k fires masks[k % size])");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kLaserSchedule, payload, buildLaserSchedule(masks, payload), error);
}

bool laserPower(FirmwareLink& link, uint8_t laser, double percent, std::string* error) {
  if (laser >= fw::kMaxLasers) {
    return fail(error, "laserPower: laser " + std::to_string(laser) + " does not exist; give 0.." +
                           std::to_string(fw::kMaxLasers - 1));
  }
  const auto p = toWire<uint8_t>(percent);
  if (!p || *p > 100) {
    return fail(error, "laserPower: percent " + number(percent) + " is out of range; give 0..100");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kLaserPower, payload, buildLaserPower(laser, *p, payload), error);
}

bool laserEnable(FirmwareLink& link, std::string* error) {
  return send(link, fw::kLaserEnable, nullptr, 0, error);
}

bool laserDisable(FirmwareLink& link, std::string* error) {
  return send(link, fw::kLaserDisable, nullptr, 0, error);
}

bool setWatchdog(FirmwareLink& link, double timeout_s, std::string* error) {
  const auto ms = toWire<uint16_t>(timeout_s * 1e3);
  if (!ms || *ms < 50 || *ms > 5000) {
    return fail(error,
                "setWatchdog: timeout_s " + number(timeout_s) + " is out of range; give 0.05..5 s");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kSetWatchdog, payload, buildSetWatchdog(*ms, payload), error);
}

bool jointVelocity(FirmwareLink& link, double rad_s, std::string* error) {
  const auto v = toWire<int32_t>(rad_s * 1e6);
  if (!v) {
    return fail(error, "jointVelocity: rad_s " + number(rad_s) +
                           " does not fit the protocol's "
                           "micro-radians per second (|v| < 2147 rad/s)");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kJointVelocity, payload, buildJointVelocity(*v, payload), error);
}

bool jointPosition(FirmwareLink& link, double target_rad, double max_speed_rad_s,
                   std::string* error) {
  const auto target = toWire<int32_t>(target_rad * 1e6);
  if (!target) {
    return fail(error, "jointPosition: target_rad " + number(target_rad) +
                           " does not fit the protocol's micro-radians (|target| < 2147 rad)");
  }
  const auto speed = toWire<uint32_t>(max_speed_rad_s * 1e6);
  if (!speed) {
    return fail(error, "jointPosition: max_speed_rad_s " + number(max_speed_rad_s) +
                           " is out of range; give 0 (the limit) .. 4294 rad/s");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kJointPosition, payload, buildJointPosition(*target, *speed, payload),
              error);
}

bool jointStop(FirmwareLink& link, std::string* error) {
  return send(link, fw::kJointStop, nullptr, 0, error);
}

bool jointHome(FirmwareLink& link, double max_speed_rad_s, std::string* error) {
  const auto speed = toWire<uint32_t>(max_speed_rad_s * 1e6);
  if (!speed) {
    return fail(error, "jointHome: max_speed_rad_s " + number(max_speed_rad_s) +
                           " is out of range; give 0 (the limit) .. 4294 rad/s");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kJointHome, payload, buildJointHome(*speed, payload), error);
}

bool jointLimits(FirmwareLink& link, double max_speed_rad_s, double max_accel_rad_s2,
                 std::string* error) {
  const auto speed = toWire<uint32_t>(max_speed_rad_s * 1e6);
  const auto accel = toWire<uint32_t>(max_accel_rad_s2 * 1e6);
  if (!speed || *speed == 0 || !accel || *accel == 0) {
    return fail(error, "jointLimits: max_speed_rad_s " + number(max_speed_rad_s) +
                           " and max_accel_rad_s2 " + number(max_accel_rad_s2) +
                           " must be > 0 and < 4294");
  }
  uint8_t payload[fw::kMaxPayload];
  return send(link, fw::kJointLimits, payload, buildJointLimits(*speed, *accel, payload), error);
}

std::optional<fw::StatusPayload> getStatus(FirmwareLink& link, std::string* error) {
  fw::Frame reply;
  if (!link.request(fw::kGetStatus, nullptr, 0, &reply, error)) return std::nullopt;
  auto status = decodeStatus(reply);
  if (!status && error) {
    *error = "kGetStatus: the reply was " + messageTypeName(reply.type) + " of " +
             std::to_string(reply.size) + " bytes, not a kStatus of " +
             std::to_string(fw::kStatusPayloadSize);
  }
  return status;
}

}  // namespace scanner
