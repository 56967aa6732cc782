// The scanner's microcontroller without the board: the same scanner_fw::Firmware (firmware/src)
// driving an emulated board (trigger pin, laser outputs, a stepper joint with an absolute
// encoder), served on pseudo-terminals, one per channel, so that the host's serial code runs
// unchanged against it. ROS-free; Linux.
//
// <link_dir>/trigger, <link_dir>/laser and <link_dir>/joint are symlinks to the pseudo-terminals'
// slave devices; open them like /dev/ttyACM0. The device clock is
//   device_us = (CLOCK_REALTIME - start) * (1 + drift_ppm 1e-6) * 1e6 + clock_offset_s * 1e6,
// so a test can check the host's clock estimate against deviceToHost(). Bytes to the host are
// held back by a random delay (reply_jitter_s) as a USB link's queueing would.
//
// Threading: one device thread (start()) runs the firmware; the accessors may be called from any
// thread (they lock the firmware briefly).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "firmware.h"
#include "protocol.h"

namespace scanner {

struct EmulatedDeviceOptions {
  std::string link_dir;  // required: where the channel links are made (created if missing)
  scanner_fw::FirmwareConfig firmware;
  double clock_offset_s = 1000.0;  // the device clock at start, seconds
  double drift_ppm = 40.0;         // the device clock's rate error: + runs fast
  double reply_jitter_s = 0.002;   // device -> host bytes wait uniform 0..this (order kept)
  uint32_t seed = 1;               // of the jitter and the encoder noise
  double initial_joint_angle_rad = 0.0;
  double encoder_noise_counts = 0.0;  // standard deviation of the encoder's reading, counts
  // CSV of every laser output change, trigger edge and watchdog trip: host_time_s (CLOCK_REALTIME,
  // the truth), device_us, event (trigger|lasers|watchdog), value (edge 1/0, the mask on, the
  // channel). "" for none. Flushed each line.
  std::string log_path;
};

// Counts of the emulation itself (the firmware's own are in Firmware::counters).
struct EmulatedDeviceCounters {
  uint64_t bytes_received = 0;  // host -> device, all channels
  uint64_t bytes_sent = 0;      // device -> host, all channels
  uint64_t bytes_dropped = 0;   // device -> host bytes nobody read (the pty's buffer was full)
  uint64_t trigger_edges = 0;
  uint64_t laser_changes = 0;
  uint64_t watchdog_trips = 0;  // all channels
};

class EmulatedDevice {
 public:
  // Creates the pseudo-terminals and the links (replacing stale links). Throws DeviceError when
  // link_dir is unusable or a link path is taken by something that is not a symlink, and
  // std::invalid_argument for a bad option.
  explicit EmulatedDevice(const EmulatedDeviceOptions& options);
  // Stops the device thread and removes the links.
  ~EmulatedDevice();
  EmulatedDevice(const EmulatedDevice&) = delete;
  EmulatedDevice& operator=(const EmulatedDevice&) = delete;

  // Starts the device thread (the firmware powers up: its clock starts now). Once only.
  void start();
  // Stops the device thread; the links stay until destruction, so a host sees a silent device.
  void stop();

  // <link_dir>/<channel name>: the path a host opens for the channel.
  std::string linkPath(uint8_t channel) const;
  // The pseudo-terminal slave behind it, e.g. /dev/pts/3.
  std::string slavePath(uint8_t channel) const;

  // Firmware and board state now.
  uint16_t lasersOn() const;
  bool lasersArmed() const;
  bool triggering() const;
  uint32_t pulses() const;
  uint32_t laserFaults() const;
  scanner_fw::ChannelCounters counters(uint8_t channel) const;
  EmulatedDeviceCounters deviceCounters() const;
  double jointAngleRad() const;  // the true joint angle (the encoder reads it quantised)

  // The truth of the device clock: the CLOCK_REALTIME seconds of a device instant, and back.
  double deviceToHost(uint64_t device_us) const;
  uint64_t hostToDevice(double host_s) const;
  uint64_t deviceNowUs() const;  // the device clock now
  // Muted, the device keeps running (its watchdogs too) but sends nothing to the host, as with a
  // broken transmit line: the host must notice that it stopped answering.
  void setMuted(bool muted);
  bool muted() const;
  // CLOCK_REALTIME in seconds (the clock of deviceToHost).
  static double realtimeNow();

 private:
  class Board;
  struct Outgoing {
    int64_t release_ns;  // CLOCK_REALTIME
    uint8_t byte;
  };
  struct Channel {
    int master_fd = -1;
    int slave_fd = -1;  // held open, so the master does not hang up while no host is attached
    std::string slave_path;
    std::string link_path;
    std::deque<Outgoing> outgoing;
    int64_t last_release_ns = 0;
  };

  void run();
  void advanceJoint(uint64_t device_us);
  void flushOutgoing(int64_t now_ns);
  void logEvent(uint64_t device_us, const char* event, long long value);
  uint64_t deviceUsAtNs(int64_t realtime_ns) const;
  // Runs the firmware call f at the device time of now; logs the watchdog trips it caused.
  template <typename F>
  void atDeviceTime(uint64_t device_us, F f);

  EmulatedDeviceOptions options_;
  Channel channels_[scanner_fw::kChannelCount];
  int64_t start_ns_ = 0;  // CLOCK_REALTIME at start()
  std::FILE* log_ = nullptr;

  mutable std::mutex mutex_;  // the firmware, the board and the counters
  std::unique_ptr<Board> board_;
  std::unique_ptr<scanner_fw::Firmware> firmware_;
  EmulatedDeviceCounters counters_;
  std::mt19937 rng_;
  uint64_t now_us_ = 0;  // the device time of the firmware call in progress
  double joint_angle_rad_ = 0.0;
  float step_rate_ = 0.0f;  // microsteps/s
  uint64_t joint_time_us_ = 0;

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> muted_{false};
  bool started_ = false;
};

}  // namespace scanner
