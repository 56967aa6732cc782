// A byte stream to a device: a serial port, or the simulator's stand-in for one. ROS-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace scanner {

// A device that cannot be reached or used; the message says what is wrong and how to fix it.
class DeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ByteLink {
 public:
  virtual ~ByteLink() = default;
  // Writes all bytes; throws DeviceError when the link is gone (cable pulled, device reset).
  virtual void write(const uint8_t* data, size_t size) = 0;
  // Waits up to timeout_s for bytes; returns how many were read (0 on timeout). Throws
  // DeviceError when the link is gone.
  virtual size_t read(uint8_t* buffer, size_t capacity, double timeout_s) = 0;
  // For messages: "serial /dev/ttyACM0 at 115200 baud", "simulator link 'laser'".
  virtual std::string describe() const = 0;
};

}  // namespace scanner
