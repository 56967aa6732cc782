// The serial protocol between the host and the scanner's microcontroller: framing, message types,
// payloads and error codes. Written down in docs/serial_protocol.md; this header is the one source
// of the numbers, shared by the firmware, the emulated device and the host's device code.
//
// Plain C++11 with no heap and no standard library beyond <stdint.h> and <string.h>, so that it
// compiles for an Arduino-class board as it does on the host.
#pragma once

#include <stdint.h>
#include <string.h>

namespace scanner_fw {

// ---- Framing -------------------------------------------------------------------------------
//   0xA5 0x5A | length | type | seq | payload[length] | crc_lo crc_hi
// length: payload bytes, 0..kMaxPayload. seq: the sender's frame counter (a reply echoes the
// request's). crc: CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over length, type, seq and the
// payload. Multi-byte fields are little-endian.
constexpr uint8_t kSync0 = 0xA5;
constexpr uint8_t kSync1 = 0x5A;
constexpr uint8_t kMaxPayload = 40;
constexpr uint8_t kFrameOverhead = 7;  // sync (2), length, type, seq, crc (2)
constexpr uint16_t kMaxFrame = kMaxPayload + kFrameOverhead;
// A frame whose bytes stop arriving for this long is dropped as truncated.
constexpr uint32_t kInterByteTimeout_us = 20000;

// The microcontroller presents one serial port per role (USB CDC, e.g. a Teensy's "Triple
// Serial"), so that each node owns its port. Every channel has its own parser, heartbeat
// watchdog and counters; a command sent on the wrong channel is refused with kWrongChannel.
enum Channel : uint8_t { kTriggerChannel = 0, kLaserChannel = 1, kJointChannel = 2 };
constexpr uint8_t kChannelCount = 3;

// ---- Message types ----------------------------------------------------------------------------
// Host -> device: 0x01..0x7F. Device -> host: 0x80..0xFF.
enum MessageType : uint8_t {
  // Any channel.
  kHeartbeat = 0x01,      // u32 host_token. Feeds the channel's watchdog; replied by kHeartbeatReply
  kGetStatus = 0x02,      // (none). Replied by kStatus
  kSetWatchdog = 0x03,    // u16 timeout_ms (50..5000). This channel's watchdog
  // Trigger channel.
  kTriggerStart = 0x10,   // u32 period_us, u32 exposure_us (exposure < period)
  kTriggerStop = 0x11,    // (none)
  // Laser channel.
  kLaserSchedule = 0x20,  // u8 steps (1..kMaxScheduleSteps), u16 mask[steps]: pulse k fires mask[k % steps]
  kLaserPower = 0x21,     // u8 laser (0..kMaxLasers-1), u8 percent (0..100)
  kLaserEnable = 0x22,    // (none). Arms the lasers: they fire in exposures from now on
  kLaserDisable = 0x23,   // (none). Lasers off until the next kLaserEnable
  // Joint channel. Angles in micro-radians of the encoder's multi-turn angle, speeds per second.
  kJointVelocity = 0x30,  // i32 speed_urad_s
  kJointPosition = 0x31,  // i32 target_urad, u32 max_speed_urad_s (0: the limit)
  kJointStop = 0x32,      // (none). Decelerate to rest
  kJointHome = 0x33,      // u32 max_speed_urad_s (0: the limit). Turn to the encoder's zero, then
                          // count turns from there
  kJointLimits = 0x34,    // u32 max_speed_urad_s, u32 max_accel_urad_s2

  // Device -> host replies.
  kAck = 0x80,            // u8 request_type
  kHeartbeatReply = 0x81, // u32 host_token, u64 device_time_us, u8 state_flags
  kStatus = 0x82,         // see StatusPayload
  kNack = 0x8F,           // u8 request_type, u8 error_code
  // Device -> host events (seq: the device's own frame counter).
  kTriggerEvent = 0x90,   // u32 sequence, u64 exposure_start_us, u32 exposure_us, u16 laser_mask
  kEncoderSample = 0xB0,  // u64 device_time_us, u16 count, i32 turns, i32 speed_urad_s, u8 joint_flags
  kError = 0xFE,          // u8 error_code, u32 errors_total (the channel's count)
};

// ---- Error codes (kNack and kError) -----------------------------------------------------------
enum ErrorCode : uint8_t {
  kOk = 0,
  kBadCrc = 1,          // the frame's CRC did not match: bytes were corrupted
  kBadLength = 2,       // length beyond kMaxPayload, or wrong for the type
  kUnknownType = 3,     // no such message type
  kWrongChannel = 4,    // a command of another channel's role
  kBadArgument = 5,     // a value out of its range
  kNotAllowed = 6,      // not in this state (e.g. kLaserEnable with no schedule)
  kTruncated = 7,       // a frame stopped arriving mid-way (kInterByteTimeout_us)
  kWatchdog = 8,        // the channel's heartbeat stopped: its outputs were made safe
};

// state_flags of kHeartbeatReply and kStatus.
enum StateFlags : uint8_t {
  kFlagTriggering = 0x01,   // trigger pulses are running
  kFlagLasersArmed = 0x02,  // lasers enabled (they fire in exposures)
  kFlagLaserFault = 0x04,   // lasers were disarmed by a fault (watchdog or protocol error) since
                            // the last kLaserEnable
  kFlagJointMoving = 0x08,
  kFlagJointHomed = 0x10,
  kFlagExposing = 0x20,     // an exposure is in progress now
};

// joint_flags of kEncoderSample.
enum JointFlags : uint8_t {
  kJointMoving = 0x01,
  kJointHomed = 0x02,
  kJointAtTarget = 0x04,  // a position move or homing has arrived
  kJointAtLimit = 0x08,   // a command was clamped to the speed limit
};

constexpr uint8_t kMaxLasers = 16;         // laser outputs (bits of a mask)
constexpr uint8_t kMaxScheduleSteps = 8;

// kStatus payload, little-endian on the wire in this order: 31 bytes of fields, then 2 reserved
// zero bytes (33 bytes).
struct StatusPayload {
  uint8_t state_flags = 0;
  uint16_t lasers_on = 0;          // the laser outputs on at this moment
  uint32_t frames_ok = 0;          // valid frames received on this channel
  uint32_t errors = 0;             // protocol errors on this channel (all codes)
  uint32_t crc_errors = 0;
  uint32_t truncated = 0;
  uint32_t watchdog_trips = 0;     // this channel's watchdog expired
  uint32_t pulses = 0;             // trigger pulses since power-up
  uint32_t laser_faults = 0;       // times the lasers were disarmed by a fault (all channels)
};
constexpr uint8_t kStatusPayloadSize = 33;

// ---- Encoding helpers ---------------------------------------------------------------------------

// CRC-16/CCITT-FALSE, continuing from `crc` (start with 0xFFFF).
uint16_t crc16(const uint8_t* data, uint16_t size, uint16_t crc = 0xFFFF);

// Writes a frame into out (at least kFrameOverhead + size bytes); returns its length, 0 when the
// payload is too long.
uint16_t encodeFrame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t size,
                     uint8_t* out);

// Little-endian field writer and reader over a payload buffer.
class PayloadWriter {
 public:
  explicit PayloadWriter(uint8_t* buffer) : buffer_(buffer), size_(0) {}
  void u8(uint8_t v) { buffer_[size_++] = v; }
  void u16(uint16_t v) { put(v, 2); }
  void u32(uint32_t v) { put(v, 4); }
  void i32(int32_t v) { put(static_cast<uint32_t>(v), 4); }
  void u64(uint64_t v) { put(v, 8); }
  uint8_t size() const { return size_; }

 private:
  void put(uint64_t v, uint8_t n) {
    for (uint8_t i = 0; i < n; ++i) buffer_[size_++] = static_cast<uint8_t>(v >> (8 * i));
  }
  uint8_t* buffer_;
  uint8_t size_;
};

class PayloadReader {
 public:
  PayloadReader(const uint8_t* data, uint8_t size) : data_(data), size_(size), pos_(0), ok_(true) {}
  uint8_t u8() { return static_cast<uint8_t>(get(1)); }
  uint16_t u16() { return static_cast<uint16_t>(get(2)); }
  uint32_t u32() { return static_cast<uint32_t>(get(4)); }
  int32_t i32() { return static_cast<int32_t>(static_cast<uint32_t>(get(4))); }
  uint64_t u64() { return get(8); }
  // True when every read so far had its bytes and, with `exact`, all bytes were read.
  bool ok(bool exact = true) const { return ok_ && (!exact || pos_ == size_); }

 private:
  uint64_t get(uint8_t n) {
    if (pos_ + n > size_) {
      ok_ = false;
      return 0;
    }
    uint64_t v = 0;
    for (uint8_t i = 0; i < n; ++i) v |= static_cast<uint64_t>(data_[pos_ + i]) << (8 * i);
    pos_ += n;
    return v;
  }
  const uint8_t* data_;
  uint8_t size_;
  uint8_t pos_;
  bool ok_;
};

// A received frame.
struct Frame {
  uint8_t type = 0;
  uint8_t seq = 0;
  uint8_t size = 0;
  uint8_t payload[kMaxPayload];
};

// Byte-at-a-time frame parser. Resynchronises on the sync bytes after any error; never yields a
// frame whose CRC does not match.
class FrameParser {
 public:
  enum Result : uint8_t { kNone, kFrame, kErrorResult };

  // Feeds one byte received at now_us. kFrame: frame() holds a complete valid frame.
  // kErrorResult: lastError() says what was wrong (kBadCrc, kBadLength or kTruncated); the
  // parser has already resynchronised.
  Result feed(uint8_t byte, uint64_t now_us);
  // Checks for a frame left incomplete for kInterByteTimeout_us; kErrorResult (kTruncated) once.
  Result poll(uint64_t now_us);

  const Frame& frame() const { return frame_; }
  ErrorCode lastError() const { return last_error_; }

 private:
  enum State : uint8_t { kWaitSync0, kWaitSync1, kLength, kType, kSeq, kPayload, kCrc0, kCrc1 };
  State state_ = kWaitSync0;
  Frame frame_;
  uint8_t received_ = 0;
  uint16_t crc_ = 0;
  uint64_t last_byte_us_ = 0;
  ErrorCode last_error_ = kOk;
};

}  // namespace scanner_fw
