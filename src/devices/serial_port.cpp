#include "scanner/devices/serial_port.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <string>

namespace scanner {
namespace {

struct BaudEntry {
  int baud;
  speed_t speed;
};
constexpr BaudEntry kBauds[] = {{9600, B9600},     {19200, B19200},   {38400, B38400},
                                {57600, B57600},   {115200, B115200}, {230400, B230400},
                                {460800, B460800}, {921600, B921600}};

// A write that cannot get its bytes out for this long means the device stopped reading.
constexpr double kWriteTimeout_s = 1.0;

std::string supportedBauds() {
  std::string list;
  for (const BaudEntry& e : kBauds) list += (list.empty() ? "" : ", ") + std::to_string(e.baud);
  return list;
}

std::string errnoText(int error) { return std::string(std::strerror(error)); }

timespec toTimespec(double seconds) {
  if (!(seconds > 0.0)) return timespec{0, 0};
  timespec ts;
  ts.tv_sec = static_cast<time_t>(seconds);
  ts.tv_nsec = static_cast<long>((seconds - static_cast<double>(ts.tv_sec)) * 1e9);
  if (ts.tv_nsec >= 1000000000L) ts.tv_nsec = 999999999L;
  return ts;
}

}  // namespace

SerialPort::SerialPort(const SerialPortOptions& options) : options_(options) {
  const std::string& path = options_.path;
  speed_t speed = 0;
  bool known_baud = false;
  for (const BaudEntry& e : kBauds) {
    if (e.baud == options_.baud) {
      speed = e.speed;
      known_baud = true;
    }
  }
  if (!known_baud) {
    throw DeviceError("serial port " + path + ": unsupported baud rate " +
                      std::to_string(options_.baud) + "; use one of " + supportedBauds());
  }

  // O_NONBLOCK: the open must not wait for a modem's carrier (DCD). The port stays non-blocking;
  // read() and write() wait in poll() with their own timeouts instead.
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int error = errno;
    switch (error) {
      case ENOENT:
        throw DeviceError("serial port " + path +
                          " does not exist: check the cable and the `port` parameter; "
                          "ls /dev/serial/by-id lists the connected devices");
      case EACCES:
      case EPERM:
        throw DeviceError("serial port " + path +
                          ": permission denied; add the user to the dialout group "
                          "(sudo usermod -aG dialout $USER, then log in again)");
      case EBUSY:
        throw DeviceError("serial port " + path +
                          " is in use by another program (it holds the port exclusively); "
                          "stop it (fuser -v " +
                          path + " names it)");
      case EISDIR:
        throw DeviceError(path +
                          " is not a serial port (a directory); set `port` to the device, "
                          "e.g. /dev/ttyACM0 or /dev/serial/by-id/...");
      case ENXIO:
      case ENODEV:
        throw DeviceError("serial port " + path + ": no device behind it (" + errnoText(error) +
                          "); the device was unplugged or reset, check the cable");
      default:
        throw DeviceError("serial port " + path + ": cannot open (" + errnoText(error) + ")");
    }
  }

  auto fail = [&](const std::string& message) {
    ::close(fd_);
    fd_ = -1;
    throw DeviceError(message);
  };

  struct stat st;
  if (::fstat(fd_, &st) != 0 || !S_ISCHR(st.st_mode)) {
    fail(path +
         " is not a serial port (not a character device); set `port` to the device, "
         "e.g. /dev/ttyACM0 or /dev/serial/by-id/...");
  }
  termios tio;
  if (::tcgetattr(fd_, &tio) != 0) {
    const int error = errno;
    fail(path + " is not a serial port (" + errnoText(error) +
         "); set `port` to the device, e.g. /dev/ttyACM0 or /dev/serial/by-id/...");
  }

  // TIOCEXCL refuses further opens (except by root); the advisory lock also catches root's and
  // other well-behaved programs' opens (the same lock minicom, screen and pyserial take).
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    fail("serial port " + path + " is in use by another program; stop it (fuser -v " + path +
         " names it)");
  }
  if (::ioctl(fd_, TIOCEXCL) != 0) {
    const int error = errno;
    fail("serial port " + path + ": cannot take it exclusively (" + errnoText(error) + ")");
  }

  // Raw 8N1: no parity, one stop bit, no flow control (neither RTS/CTS nor XON/XOFF), no echo,
  // no line editing, no signals, no CR/NL translation.
  tio.c_iflag &= ~static_cast<tcflag_t>(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL |
                                        IXON | IXOFF | IXANY | INPCK);
  tio.c_oflag &= ~static_cast<tcflag_t>(OPOST);
  tio.c_lflag &= ~static_cast<tcflag_t>(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  tio.c_cflag |= CS8 | CREAD | CLOCAL;
  // read() returns at once with what is there; poll() does the waiting.
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0) {
    fail("serial port " + path + ": cannot set " + std::to_string(options_.baud) +
         " baud; use one of " + supportedBauds());
  }
  if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
    const int error = errno;
    fail("serial port " + path + ": cannot configure it (" + errnoText(error) + ")");
  }
  // Bytes queued before we opened belong to nobody.
  ::tcflush(fd_, TCIOFLUSH);
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) {
    ::ioctl(fd_, TIOCNXCL);
    ::close(fd_);
  }
}

void SerialPort::write(const uint8_t* data, size_t size) {
  size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd_, data + written, size - written);
    if (n > 0) {
      written += static_cast<size_t>(n);
      continue;
    }
    const int error = n < 0 ? errno : EAGAIN;
    if (error == EINTR) continue;
    if (error != EAGAIN && error != EWOULDBLOCK) {
      throw DeviceError(describe() + ": the link is gone (write: " + errnoText(error) +
                        "); the device was unplugged or reset, check the cable");
    }
    pollfd p{fd_, POLLOUT, 0};
    const timespec timeout = toTimespec(kWriteTimeout_s);
    const int r = ::ppoll(&p, 1, &timeout, nullptr);
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) {
      throw DeviceError(describe() + ": the device has not taken bytes for " +
                        std::to_string(kWriteTimeout_s) +
                        " s (its input is full); is it running? Reset it");
    }
    if (r < 0 || (p.revents & (POLLERR | POLLHUP | POLLNVAL))) {
      throw DeviceError(describe() +
                        ": the link is gone (hang-up while writing); the device was "
                        "unplugged or reset, check the cable");
    }
  }
}

size_t SerialPort::read(uint8_t* buffer, size_t capacity, double timeout_s) {
  pollfd p{fd_, POLLIN, 0};
  const timespec timeout = toTimespec(timeout_s);
  const int r = ::ppoll(&p, 1, &timeout, nullptr);
  if (r < 0) {
    if (errno == EINTR) return 0;
    throw DeviceError(describe() + ": poll failed (" + errnoText(errno) + ")");
  }
  if (r == 0) return 0;
  if (p.revents & POLLNVAL) throw DeviceError(describe() + ": the port was closed");
  // POLLHUP may come with the last bytes: read them first; 0 bytes after a hang-up is the end.
  const ssize_t n = ::read(fd_, buffer, capacity);
  if (n > 0) return static_cast<size_t>(n);
  const int error = n < 0 ? errno : 0;
  if (n < 0 && (error == EAGAIN || error == EWOULDBLOCK || error == EINTR)) {
    if (!(p.revents & (POLLHUP | POLLERR))) return 0;
  }
  if (n == 0 && !(p.revents & (POLLHUP | POLLERR))) return 0;  // VMIN = 0: nothing there
  throw DeviceError(describe() + ": the link is gone (" +
                    (n < 0 ? errnoText(error) : std::string("hang-up")) +
                    "); the device was unplugged or reset, check the cable");
}

std::string SerialPort::describe() const {
  return "serial " + options_.path + " at " + std::to_string(options_.baud) + " baud";
}

}  // namespace scanner
