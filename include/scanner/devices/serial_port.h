// A serial port in raw mode (termios): 8 data bits, no parity, 1 stop bit, no flow control, no
// echo, no line discipline. ROS-free.
#pragma once

#include <string>

#include "scanner/devices/byte_link.h"

namespace scanner {

struct SerialPortOptions {
  std::string path;       // e.g. /dev/ttyACM0, /dev/serial/by-id/usb-...
  int baud = 115200;      // one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600
};

class SerialPort : public ByteLink {
 public:
  // Opens and configures the port. Throws DeviceError with a message that says what to do: the
  // path does not exist (check the cable, list /dev/serial/by-id), permission denied (add the user
  // to the dialout group), not a serial port, an unsupported baud rate, or the port is in use.
  explicit SerialPort(const SerialPortOptions& options);
  ~SerialPort() override;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  void write(const uint8_t* data, size_t size) override;
  size_t read(uint8_t* buffer, size_t capacity, double timeout_s) override;
  std::string describe() const override;

  int fd() const { return fd_; }

 private:
  SerialPortOptions options_;
  int fd_ = -1;
};

}  // namespace scanner
