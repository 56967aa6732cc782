#include "scanner/devices/emulated_device.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <vector>

#include "scanner/devices/byte_link.h"

namespace scanner {
namespace {

constexpr double kTwoPi = 6.283185307179586;
// The loop wakes at least this often: the firmware's tick() wants calls every ~100 us on a board,
// and the emulated outputs (laser edges) are only as punctual as these wake-ups.
constexpr int64_t kMaxSleep_ns = 200000;

const char* kChannelNames[scanner_fw::kChannelCount] = {"trigger", "laser", "joint"};

int64_t realtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::string errnoText() { return std::strerror(errno); }

}  // namespace

// The board the firmware drives: outputs logged, the joint integrated, bytes queued to the host.
// Called only from firmware calls, under EmulatedDevice::mutex_.
class EmulatedDevice::Board : public scanner_fw::Board {
 public:
  explicit Board(EmulatedDevice& device) : device_(device) {}

  void setTrigger(bool high) override {
    if (high == trigger_) return;
    trigger_ = high;
    ++device_.counters_.trigger_edges;
    device_.logEvent(device_.now_us_, "trigger", high ? 1 : 0);
  }
  void setLasers(uint16_t mask, const uint8_t* /*power_percent*/) override {
    if (mask == lasers_) return;
    lasers_ = mask;
    ++device_.counters_.laser_changes;
    device_.logEvent(device_.now_us_, "lasers", mask);
  }
  void setStepRate(float microsteps_per_s) override { device_.step_rate_ = microsteps_per_s; }
  uint16_t readEncoder() override {
    const int bits = device_.options_.firmware.encoder_bits;
    const double revolution = static_cast<double>(1u << bits);
    double counts = device_.joint_angle_rad_ / kTwoPi * revolution;
    if (device_.options_.encoder_noise_counts > 0.0)
      counts += noise_(device_.rng_) * device_.options_.encoder_noise_counts;
    const long long raw = std::llround(counts);
    const long long m = 1LL << bits;
    return static_cast<uint16_t>(((raw % m) + m) % m);
  }
  void write(uint8_t channel, const uint8_t* data, uint16_t size) override {
    if (channel >= scanner_fw::kChannelCount) return;
    Channel& c = device_.channels_[channel];
    const int64_t now_ns = realtimeNs();
    const double delay_s = jitter_(device_.rng_) * device_.options_.reply_jitter_s;
    // Later bytes never overtake earlier ones: a serial link keeps order.
    const int64_t release_ns =
        std::max(now_ns + static_cast<int64_t>(delay_s * 1e9), c.last_release_ns);
    c.last_release_ns = release_ns;
    for (uint16_t i = 0; i < size; ++i) c.outgoing.push_back({release_ns, data[i]});
  }

  uint16_t lasers() const { return lasers_; }

 private:
  EmulatedDevice& device_;
  bool trigger_ = false;
  uint16_t lasers_ = 0;
  std::uniform_real_distribution<double> jitter_{0.0, 1.0};
  std::normal_distribution<double> noise_{0.0, 1.0};
};

EmulatedDevice::EmulatedDevice(const EmulatedDeviceOptions& options)
    : options_(options), rng_(options.seed) {
  if (options_.link_dir.empty()) {
    throw std::invalid_argument("EmulatedDevice: link_dir is empty; give the folder for the links");
  }
  if (!(options_.reply_jitter_s >= 0.0) || !(options_.drift_ppm > -1e6)) {
    throw std::invalid_argument("EmulatedDevice: reply_jitter_s must be >= 0, drift_ppm > -1e6");
  }
  if (options_.firmware.laser_count < 1 || options_.firmware.laser_count > scanner_fw::kMaxLasers) {
    throw std::invalid_argument("EmulatedDevice: laser_count must be 1.." +
                                std::to_string(scanner_fw::kMaxLasers));
  }
  if (options_.firmware.encoder_bits < 1 || options_.firmware.encoder_bits > 16) {
    throw std::invalid_argument("EmulatedDevice: encoder_bits must be 1..16");
  }
  joint_angle_rad_ = options_.initial_joint_angle_rad;
  if (::mkdir(options_.link_dir.c_str(), 0755) != 0 && errno != EEXIST) {
    throw DeviceError("emulated device: cannot create the link folder " + options_.link_dir + " (" +
                      errnoText() + ")");
  }

  auto cleanup = [this] {
    for (Channel& c : channels_) {
      if (c.master_fd >= 0) ::close(c.master_fd);
      if (c.slave_fd >= 0) ::close(c.slave_fd);
      c.master_fd = c.slave_fd = -1;
    }
  };
  for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
    Channel& c = channels_[ch];
    c.master_fd = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    char name[128];
    if (c.master_fd < 0 || ::grantpt(c.master_fd) != 0 || ::unlockpt(c.master_fd) != 0 ||
        ::ptsname_r(c.master_fd, name, sizeof(name)) != 0) {
      const std::string why = errnoText();
      cleanup();
      throw DeviceError("emulated device: cannot create a pseudo-terminal (" + why +
                        "); is /dev/pts mounted?");
    }
    c.slave_path = name;
    // Raw from the start (the master's termios are the slave's): the default echo would send
    // the device's own bytes back to it before a host has configured the port.
    termios tio;
    if (::tcgetattr(c.master_fd, &tio) == 0) {
      ::cfmakeraw(&tio);
      ::tcsetattr(c.master_fd, TCSANOW, &tio);
    }
    ::fcntl(c.master_fd, F_SETFL, ::fcntl(c.master_fd, F_GETFL) | O_NONBLOCK);
    c.slave_fd = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (c.slave_fd < 0) {
      const std::string why = errnoText();
      cleanup();
      throw DeviceError("emulated device: cannot open the pseudo-terminal " + c.slave_path + " (" +
                        why + ")");
    }

    c.link_path = options_.link_dir + "/" + kChannelNames[ch];
    struct stat st;
    if (::lstat(c.link_path.c_str(), &st) == 0) {
      if (!S_ISLNK(st.st_mode)) {
        cleanup();
        throw DeviceError("emulated device: " + c.link_path +
                          " exists and is not a symlink; remove it or choose another --link-dir");
      }
      ::unlink(c.link_path.c_str());  // a stale link of an earlier run
    }
    if (::symlink(name, c.link_path.c_str()) != 0) {
      const std::string why = errnoText();
      cleanup();
      throw DeviceError("emulated device: cannot create the link " + c.link_path + " (" + why +
                        ")");
    }
  }

  if (!options_.log_path.empty()) {
    log_ = std::fopen(options_.log_path.c_str(), "w");
    if (!log_) {
      const std::string why = errnoText();
      cleanup();
      throw DeviceError("emulated device: cannot write the log " + options_.log_path + " (" + why +
                        ")");
    }
    std::fprintf(log_, "host_time_s,device_us,event,value\n");
    std::fflush(log_);
  }

  board_ = std::make_unique<Board>(*this);
  firmware_ = std::make_unique<scanner_fw::Firmware>(*board_, options_.firmware);
  start_ns_ = realtimeNs();
}

EmulatedDevice::~EmulatedDevice() {
  stop();
  for (Channel& c : channels_) {
    // Only our own link: another emulator may have replaced it since.
    char target[256];
    const ssize_t n = ::readlink(c.link_path.c_str(), target, sizeof(target) - 1);
    if (n > 0) {
      target[n] = '\0';
      if (c.slave_path == target) ::unlink(c.link_path.c_str());
    }
    if (c.master_fd >= 0) ::close(c.master_fd);
    if (c.slave_fd >= 0) ::close(c.slave_fd);
  }
  if (log_) std::fclose(log_);
}

void EmulatedDevice::start() {
  if (started_) throw std::logic_error("EmulatedDevice::start() called twice");
  started_ = true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    start_ns_ = realtimeNs();
    joint_time_us_ = deviceUsAtNs(start_ns_);
  }
  thread_ = std::thread([this] { run(); });
}

void EmulatedDevice::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

std::string EmulatedDevice::linkPath(uint8_t channel) const {
  return channel < scanner_fw::kChannelCount ? channels_[channel].link_path : std::string();
}

std::string EmulatedDevice::slavePath(uint8_t channel) const {
  return channel < scanner_fw::kChannelCount ? channels_[channel].slave_path : std::string();
}

uint16_t EmulatedDevice::lasersOn() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return board_->lasers();
}
bool EmulatedDevice::lasersArmed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return firmware_->lasersArmed();
}
bool EmulatedDevice::triggering() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return firmware_->triggering();
}
uint32_t EmulatedDevice::pulses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return firmware_->pulses();
}
uint32_t EmulatedDevice::laserFaults() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return firmware_->laserFaults();
}
scanner_fw::ChannelCounters EmulatedDevice::counters(uint8_t channel) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (channel >= scanner_fw::kChannelCount) return scanner_fw::ChannelCounters();
  return firmware_->counters(channel);
}
EmulatedDeviceCounters EmulatedDevice::deviceCounters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}
double EmulatedDevice::jointAngleRad() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return joint_angle_rad_;
}

double EmulatedDevice::realtimeNow() { return static_cast<double>(realtimeNs()) * 1e-9; }

uint64_t EmulatedDevice::deviceUsAtNs(int64_t realtime_ns) const {
  const double elapsed_us = static_cast<double>(realtime_ns - start_ns_) * 1e-3;
  return static_cast<uint64_t>(
      std::llround(options_.clock_offset_s * 1e6 + elapsed_us * (1.0 + options_.drift_ppm * 1e-6)));
}

uint64_t EmulatedDevice::deviceNowUs() const { return deviceUsAtNs(realtimeNs()); }

double EmulatedDevice::deviceToHost(uint64_t device_us) const {
  const double elapsed_s = (static_cast<double>(device_us) - options_.clock_offset_s * 1e6) * 1e-6 /
                           (1.0 + options_.drift_ppm * 1e-6);
  return static_cast<double>(start_ns_ / 1000000000LL) +
         (static_cast<double>(start_ns_ % 1000000000LL) * 1e-9 + elapsed_s);
}

uint64_t EmulatedDevice::hostToDevice(double host_s) const {
  const double start_s = static_cast<double>(start_ns_ / 1000000000LL);
  const double rest_ns = (host_s - start_s) * 1e9;  // small: keeps the nanoseconds
  return deviceUsAtNs((start_ns_ / 1000000000LL) * 1000000000LL + std::llround(rest_ns));
}

void EmulatedDevice::logEvent(uint64_t device_us, const char* event, long long value) {
  if (!log_) return;
  std::fprintf(log_, "%.6f,%llu,%s,%lld\n", deviceToHost(device_us),
               static_cast<unsigned long long>(device_us), event, value);
  std::fflush(log_);
}

void EmulatedDevice::advanceJoint(uint64_t device_us) {
  if (device_us <= joint_time_us_) return;
  const double dt_s = static_cast<double>(device_us - joint_time_us_) * 1e-6;
  joint_time_us_ = device_us;
  joint_angle_rad_ += static_cast<double>(step_rate_) /
                      static_cast<double>(options_.firmware.microsteps_per_rev) * kTwoPi * dt_s;
}

template <typename F>
void EmulatedDevice::atDeviceTime(uint64_t device_us, F f) {
  advanceJoint(device_us);
  now_us_ = device_us;
  uint32_t trips_before[scanner_fw::kChannelCount];
  for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
    trips_before[ch] = firmware_->counters(ch).watchdog_trips;
  }
  f();
  for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
    const uint32_t trips = firmware_->counters(ch).watchdog_trips - trips_before[ch];
    for (uint32_t i = 0; i < trips; ++i) {
      ++counters_.watchdog_trips;
      logEvent(device_us, "watchdog", ch);
    }
  }
}

void EmulatedDevice::flushOutgoing(int64_t now_ns) {
  uint8_t buffer[4096];
  for (Channel& c : channels_) {
    size_t n = 0;
    while (!c.outgoing.empty() && c.outgoing.front().release_ns <= now_ns && n < sizeof(buffer)) {
      buffer[n++] = c.outgoing.front().byte;
      c.outgoing.pop_front();
    }
    if (n == 0) continue;
    if (muted_) {  // the device's transmit line is broken: it runs, but nothing reaches the host
      counters_.bytes_dropped += n;
      continue;
    }
    const ssize_t written = ::write(c.master_fd, buffer, n);
    const size_t sent = written > 0 ? static_cast<size_t>(written) : 0;
    counters_.bytes_sent += sent;
    // Nobody reads the slave (no host attached) and its buffer is full: the bytes are lost, as a
    // USB serial device's are when the host does not read.
    counters_.bytes_dropped += n - sent;
  }
}

void EmulatedDevice::run() {
  pollfd fds[scanner_fw::kChannelCount];
  uint8_t buffer[512];
  while (!stop_) {
    int64_t now_ns = realtimeNs();
    int64_t wait_ns = kMaxSleep_ns;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const uint64_t now_us = deviceUsAtNs(now_ns);
      const uint64_t deadline_us = firmware_->nextDeadline_us();
      if (deadline_us <= now_us) {
        wait_ns = 0;
      } else {
        // Device microseconds to host nanoseconds; the drift does not matter over 0.2 ms.
        wait_ns = std::min<int64_t>(wait_ns, static_cast<int64_t>(deadline_us - now_us) * 1000);
      }
      for (const Channel& c : channels_) {
        if (!c.outgoing.empty()) {
          wait_ns = std::min<int64_t>(wait_ns,
                                      std::max<int64_t>(0, c.outgoing.front().release_ns - now_ns));
        }
      }
    }
    for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
      fds[ch] = pollfd{channels_[ch].master_fd, POLLIN, 0};
    }
    const timespec timeout{0, static_cast<long>(wait_ns)};
    const int ready = ::ppoll(fds, scanner_fw::kChannelCount, &timeout, nullptr);

    std::lock_guard<std::mutex> lock(mutex_);
    now_ns = realtimeNs();
    const uint64_t now_us = deviceUsAtNs(now_ns);
    // A late wake-up (a busy host) runs the timers at their own deadlines first, as the board's
    // timer interrupts would: the edges stay on the period's grid, and only the bytes are late.
    uint64_t last_deadline_us = 0;
    for (int i = 0; i < 1000; ++i) {
      const uint64_t deadline_us = firmware_->nextDeadline_us();
      if (deadline_us >= now_us || deadline_us <= last_deadline_us) break;
      atDeviceTime(deadline_us, [&] { firmware_->tick(deadline_us); });
      last_deadline_us = deadline_us;
    }
    if (ready > 0) {
      for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
        if (!(fds[ch].revents & POLLIN)) continue;
        const ssize_t n = ::read(channels_[ch].master_fd, buffer, sizeof(buffer));
        // EIO: every slave descriptor was closed (the host hung up). Keep serving: the host can
        // open the port again. We hold a slave open ourselves, so this is rare.
        if (n <= 0) continue;
        counters_.bytes_received += static_cast<uint64_t>(n);
        atDeviceTime(now_us,
                     [&] { firmware_->receive(ch, buffer, static_cast<uint16_t>(n), now_us); });
      }
    }
    atDeviceTime(now_us, [&] { firmware_->tick(now_us); });
    flushOutgoing(now_ns);
  }
}

}  // namespace scanner

namespace scanner {

void EmulatedDevice::setMuted(bool muted) { muted_ = muted; }

bool EmulatedDevice::muted() const { return muted_; }

}  // namespace scanner
