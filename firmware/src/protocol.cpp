#include "protocol.h"

namespace scanner_fw {

uint16_t crc16(const uint8_t* data, uint16_t size, uint16_t crc) {
  for (uint16_t i = 0; i < size; ++i) {
    crc ^= static_cast<uint16_t>(data[i]) << 8;
    for (uint8_t bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

uint16_t encodeFrame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t size,
                     uint8_t* out) {
  if (size > kMaxPayload) return 0;
  out[0] = kSync0;
  out[1] = kSync1;
  out[2] = size;
  out[3] = type;
  out[4] = seq;
  if (size > 0) memcpy(out + 5, payload, size);
  const uint16_t crc = crc16(out + 2, static_cast<uint16_t>(3 + size));
  out[5 + size] = static_cast<uint8_t>(crc & 0xFF);
  out[6 + size] = static_cast<uint8_t>(crc >> 8);
  return static_cast<uint16_t>(kFrameOverhead + size);
}

FrameParser::Result FrameParser::feed(uint8_t byte, uint64_t now_us) {
  Result result = kNone;
  // A late byte ends the frame in progress; the byte itself starts a new scan. It cannot complete
  // a frame on its own, so the truncation is the only result this call can have.
  if (state_ != kWaitSync0 && now_us >= last_byte_us_ + kInterByteTimeout_us) {
    if (state_ != kWaitSync1) {  // a lone first sync byte is no frame yet: dropped silently
      last_error_ = kTruncated;
      result = kErrorResult;
    }
    state_ = kWaitSync0;
  }
  last_byte_us_ = now_us;

  switch (state_) {
    case kWaitSync0:
      if (byte == kSync0) state_ = kWaitSync1;
      break;
    case kWaitSync1:
      if (byte == kSync1) {
        state_ = kLength;
      } else if (byte != kSync0) {  // A5 A5 5A: the second A5 may start the frame
        state_ = kWaitSync0;
      }
      break;
    case kLength:
      if (byte > kMaxPayload) {
        // Of the bytes taken (A5 5A length), only the length can start a sync again.
        state_ = byte == kSync0 ? kWaitSync1 : kWaitSync0;
        last_error_ = kBadLength;
        return kErrorResult;
      }
      frame_.size = byte;
      received_ = 0;
      crc_ = crc16(&byte, 1);
      state_ = kType;
      break;
    case kType:
      frame_.type = byte;
      crc_ = crc16(&byte, 1, crc_);
      state_ = kSeq;
      break;
    case kSeq:
      frame_.seq = byte;
      crc_ = crc16(&byte, 1, crc_);
      state_ = frame_.size > 0 ? kPayload : kCrc0;
      break;
    case kPayload:
      frame_.payload[received_++] = byte;
      crc_ = crc16(&byte, 1, crc_);
      if (received_ == frame_.size) state_ = kCrc0;
      break;
    case kCrc0:
      received_ = byte;  // the payload is complete: received_ holds the CRC's low byte
      state_ = kCrc1;
      break;
    case kCrc1: {
      const uint16_t crc = static_cast<uint16_t>(received_ | (static_cast<uint16_t>(byte) << 8));
      if (crc == crc_) {
        state_ = kWaitSync0;
        return kFrame;
      }
      // Scanning restarts at this byte, not inside the bad frame: a sync hidden in its payload is
      // lost, which costs at most the one frame the corruption already cost.
      state_ = byte == kSync0 ? kWaitSync1 : kWaitSync0;
      last_error_ = kBadCrc;
      return kErrorResult;
    }
  }
  return result;
}

FrameParser::Result FrameParser::poll(uint64_t now_us) {
  if (state_ == kWaitSync0 || now_us < last_byte_us_ + kInterByteTimeout_us) return kNone;
  const bool in_frame = state_ != kWaitSync1;
  state_ = kWaitSync0;
  if (!in_frame) return kNone;
  last_error_ = kTruncated;
  return kErrorResult;
}

}  // namespace scanner_fw
