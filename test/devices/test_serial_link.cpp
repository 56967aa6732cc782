// The host's device code against the emulated microcontroller over real pseudo-terminals:
// SerialPort + FirmwareLink + the typed commands, checked against the emulator's truth (its clock
// and its CSV of outputs). About 15 s in all.
#include <gtest/gtest.h>

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "scanner/devices/device_commands.h"
#include "scanner/devices/emulated_device.h"
#include "scanner/devices/firmware_link.h"
#include "scanner/devices/serial_port.h"

namespace scanner {
namespace {

namespace fw = scanner_fw;

void sleepFor(double seconds) {
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

// Polls pred every 5 ms for up to timeout_s.
bool waitFor(const std::function<bool()>& pred, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    sleepFor(0.005);
  }
  return pred();
}

// Passes bytes through and notes when the host last wrote (CLOCK_REALTIME): the watchdog's start.
class RecordingLink : public ByteLink {
 public:
  RecordingLink(std::unique_ptr<ByteLink> inner, std::atomic<double>* last_write_s)
      : inner_(std::move(inner)), last_write_s_(last_write_s) {}
  void write(const uint8_t* data, size_t size) override {
    inner_->write(data, size);
    last_write_s_->store(EmulatedDevice::realtimeNow());
  }
  size_t read(uint8_t* buffer, size_t capacity, double timeout_s) override {
    return inner_->read(buffer, capacity, timeout_s);
  }
  std::string describe() const override { return inner_->describe(); }

 private:
  std::unique_ptr<ByteLink> inner_;
  std::atomic<double>* last_write_s_;
};

struct LogLine {
  double host_s;
  uint64_t device_us;
  std::string event;
  long long value;
};

std::vector<LogLine> readLog(const std::string& path) {
  std::vector<LogLine> lines;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string host, device, event, value;
    std::getline(s, host, ',');
    std::getline(s, device, ',');
    std::getline(s, event, ',');
    std::getline(s, value, ',');
    lines.push_back({std::stod(host), std::stoull(device), event, std::stoll(value)});
  }
  return lines;
}

class SerialLinkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string dir =
        (std::filesystem::temp_directory_path() / "scanner_test_devices_XXXXXX").string();
    ASSERT_NE(::mkdtemp(&dir[0]), nullptr);
    dir_ = dir;
    EmulatedDeviceOptions options;
    options.link_dir = dir_ + "/links";
    options.log_path = dir_ + "/device.csv";
    options.clock_offset_s = 1000.0;
    options.drift_ppm = 40.0;
    options.reply_jitter_s = 0.002;
    options.seed = 7;
    device_ = std::make_unique<EmulatedDevice>(options);
    device_->start();
  }
  void TearDown() override {
    device_.reset();
    std::system(("rm -rf " + dir_).c_str());
  }

  // A link on a channel of the emulator, started; its log lines are kept in logs_.
  std::unique_ptr<FirmwareLink> makeLink(uint8_t channel,
                                         std::atomic<double>* last_write_s = nullptr,
                                         double retry_period_s = 0.1) {
    FirmwareLinkOptions options;
    options.channel = channel;
    options.retry_period_s = retry_period_s;
    const std::string path = device_->linkPath(channel);
    auto link = std::make_unique<FirmwareLink>(
        [path, last_write_s]() -> std::unique_ptr<ByteLink> {
          auto port = std::make_unique<SerialPort>(SerialPortOptions{path, 115200});
          if (!last_write_s) return port;
          return std::make_unique<RecordingLink>(std::move(port), last_write_s);
        },
        &EmulatedDevice::realtimeNow, options);
    link->onLog([this](bool error, const std::string& message) {
      std::lock_guard<std::mutex> lock(log_mutex_);
      logs_.push_back((error ? "E " : "I ") + message);
    });
    return link;
  }
  bool waitForReplies(const FirmwareLink& link, uint64_t replies, double timeout_s = 2.0) {
    return waitFor([&] { return link.status().heartbeat_replies >= replies; }, timeout_s);
  }

  std::string dir_;
  std::unique_ptr<EmulatedDevice> device_;
  std::mutex log_mutex_;
  std::vector<std::string> logs_;
};

TEST_F(SerialLinkTest, HeartbeatsGetRepliesAndTheClockEstimateMatchesTheEmulatorsTruth) {
  auto link = makeLink(fw::kTriggerChannel);
  link->start();
  sleepFor(6.0);  // 120 heartbeats
  const LinkStatus s = link->status();
  EXPECT_TRUE(s.connected);
  EXPECT_TRUE(s.answering);
  EXPECT_GE(s.heartbeats_sent, 110u);
  EXPECT_GE(s.heartbeat_replies + 1, s.heartbeats_sent);  // the last may be in flight
  EXPECT_EQ(s.missed_replies, 0u);
  EXPECT_EQ(s.parse_errors, 0u);
  EXPECT_EQ(s.clock_resets, 0u);
  EXPECT_LT(s.last_reply_age_s, 0.1);
  EXPECT_EQ(device_->counters(fw::kTriggerChannel).errors, 0u);
  ASSERT_TRUE(s.clock.valid);

  // The map over the last 6 s of device time against the emulator's true clock.
  const uint64_t now_us = device_->deviceNowUs();
  double worst_s = 0.0;
  for (uint64_t d = now_us - 6'000'000; d <= now_us; d += 10'000) {
    const auto mapped = link->toHost(d);
    ASSERT_TRUE(mapped.has_value());
    worst_s = std::max(worst_s, std::abs(*mapped - device_->deviceToHost(d)));
  }
  const double h = device_->deviceToHost(now_us);
  EXPECT_NEAR(static_cast<double>(device_->hostToDevice(h)), static_cast<double>(now_us), 1.0);
  EXPECT_NEAR(h, EmulatedDevice::realtimeNow(), 0.05);
  // The host's drift is host rate / device rate - 1: the device runs 40 ppm fast.
  const double true_drift_ppm = (1.0 / (1.0 + 40e-6) - 1.0) * 1e6;
  std::printf(
      "clock estimate over 6 s with 2 ms reply jitter: max |error| %.1f us, drift %.1f ppm "
      "(truth %.1f), %zu of %zu exchanges fitted, round trip median %.2f ms, uncertainty "
      "%.1f us\n",
      worst_s * 1e6, s.clock.drift_ppm, true_drift_ppm, s.clock.used, s.clock.exchanges,
      s.clock.round_trip_median_s * 1e3, s.clock.uncertainty_s * 1e6);
  // The replies wait 0..2 ms and the requests almost nothing, so the fastest quarter's midpoints
  // sit ~1/4 of their 0..0.5 ms reply delay early (~0.1 ms); their slope over 6 s is good to
  // ~10 ppm, 0.03 ms at the ends. Measured 0.18-0.22 ms; 0.5 ms leaves a loaded machine's
  // scheduling delays room and is still 1/50 of a 41 Hz frame.
  EXPECT_LT(worst_s, 0.5e-3);
  EXPECT_NEAR(s.clock.drift_ppm, true_drift_ppm, 40.0);
}

TEST_F(SerialLinkTest, TriggerPulsesAt41HzArriveInSequenceStampedAsTheEmulatorLogged) {
  auto link = makeLink(fw::kTriggerChannel);
  std::mutex mutex;
  std::vector<std::pair<TriggerPulse, double>> pulses;  // and the host receive time
  link->onEvent([&](const fw::Frame& frame, double host_receive_s) {
    if (auto p = decodeTriggerEvent(frame)) {
      std::lock_guard<std::mutex> lock(mutex);
      pulses.emplace_back(*p, host_receive_s);
    }
  });
  link->start();
  ASSERT_TRUE(waitForReplies(*link, 20));  // 1 s of clock sync first

  std::string error;
  ASSERT_TRUE(triggerStart(*link, 1.0 / 41.0, 0.005, &error)) << error;
  EXPECT_TRUE(device_->triggering());
  sleepFor(3.0);
  ASSERT_TRUE(triggerStop(*link, &error)) << error;
  EXPECT_FALSE(device_->triggering());
  sleepFor(0.05);  // the last event's bytes

  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_GE(pulses.size(), 3u * 41u - 2u);
  EXPECT_LE(pulses.size(), 3u * 41u + 2u);
  for (size_t i = 1; i < pulses.size(); ++i) {
    EXPECT_EQ(pulses[i].first.sequence, pulses[i - 1].first.sequence + 1) << "pulse " << i;
    EXPECT_NEAR(static_cast<double>(pulses[i].first.start_us - pulses[i - 1].first.start_us),
                1e6 / 41.0 * (1.0 + 40e-6), 300.0)
        << "pulse " << i;  // device microseconds: the device clock runs 40 ppm fast
    EXPECT_EQ(pulses[i].first.exposure_us, 5000u);
  }

  // Each pulse's stamp against the rising edge the emulator logged at its true host time.
  std::map<uint64_t, double> rising;  // device_us -> host_s
  for (const LogLine& l : readLog(dir_ + "/device.csv")) {
    if (l.event == "trigger" && l.value == 1) rising[l.device_us] = l.host_s;
  }
  ASSERT_GE(rising.size(), pulses.size());
  double worst_stamp_s = 0.0, worst_edge_us = 0.0, worst_latency_s = 0.0, least_latency_s = 1.0;
  for (const auto& [pulse, receive_s] : pulses) {
    auto it = rising.lower_bound(pulse.start_us > 2000 ? pulse.start_us - 2000 : 0);
    ASSERT_NE(it, rising.end());
    worst_edge_us = std::max(worst_edge_us, std::abs(static_cast<double>(it->first) -
                                                     static_cast<double>(pulse.start_us)));
    const auto stamp = link->toHost(pulse.start_us);
    ASSERT_TRUE(stamp.has_value());
    worst_stamp_s = std::max(worst_stamp_s, std::abs(*stamp - it->second));
    worst_latency_s = std::max(worst_latency_s, receive_s - *stamp);
    least_latency_s = std::min(least_latency_s, receive_s - *stamp);
  }
  std::printf(
      "%zu pulses at 41 Hz: max |stamp - logged edge| %.1f us, edge vs start_us %.0f us, "
      "receive latency %.2f .. %.2f ms\n",
      pulses.size(), worst_stamp_s * 1e6, worst_edge_us, least_latency_s * 1e3,
      worst_latency_s * 1e3);
  // The emulator runs a late tick at its deadline: the edge is on the period's grid, where the
  // firmware says the exposure started.
  EXPECT_LE(worst_edge_us, 1.0);
  // The clock map's error alone (~0.2 ms, the test above, here from 1..4 s of heartbeats).
  EXPECT_LT(worst_stamp_s, 0.5e-3);
  // An event arrives after its exposure started, up to the map's error; and soon.
  EXPECT_GT(least_latency_s, -0.5e-3);
  EXPECT_LT(worst_latency_s, 0.1);
}

TEST_F(SerialLinkTest, LaserScheduleAlternatesAndTheWatchdogSwitchesOffWithoutHeartbeats) {
  auto trigger = makeLink(fw::kTriggerChannel);
  std::atomic<double> last_laser_write_s{0.0};
  auto laser = makeLink(fw::kLaserChannel, &last_laser_write_s);
  trigger->start();
  laser->start();
  ASSERT_TRUE(waitForReplies(*trigger, 2));
  ASSERT_TRUE(waitForReplies(*laser, 2));

  std::string error;
  ASSERT_TRUE(laserSchedule(*laser, {0x1, 0x2}, &error)) << error;
  ASSERT_TRUE(laserPower(*laser, 0, 80.0, &error)) << error;
  ASSERT_TRUE(laserPower(*laser, 1, 60.0, &error)) << error;
  ASSERT_TRUE(laserEnable(*laser, &error)) << error;
  EXPECT_TRUE(device_->lasersArmed());
  ASSERT_TRUE(triggerStart(*trigger, 1.0 / 41.0, 0.005, &error)) << error;
  sleepFor(1.0);
  EXPECT_TRUE(
      waitFor([&] { return (laser->status().state_flags & fw::kFlagLasersArmed) != 0; }, 0.5));

  // Without the laser channel's heartbeats, the lasers must be off within its 200 ms watchdog.
  laser.reset();
  const double destroyed_s = EmulatedDevice::realtimeNow();
  ASSERT_TRUE(waitFor([&] { return !device_->lasersArmed(); }, 1.0));
  sleepFor(0.3);  // the trigger goes on: the lasers must stay off through its next exposures
  EXPECT_TRUE(device_->triggering());
  EXPECT_EQ(device_->lasersOn(), 0);
  ASSERT_TRUE(triggerStop(*trigger, &error)) << error;

  const std::vector<LogLine> log = readLog(dir_ + "/device.csv");
  std::vector<long long> masks_on;
  double trip_s = -1.0;
  for (const LogLine& l : log) {
    if (l.event == "watchdog" && l.value == fw::kLaserChannel && trip_s < 0) trip_s = l.host_s;
    if (l.event == "lasers" && l.value != 0) {
      if (trip_s < 0) {
        masks_on.push_back(l.value);
      } else {
        ADD_FAILURE() << "laser mask " << l.value << " on at " << l.host_s
                      << " after the watchdog trip at " << trip_s;
      }
    }
  }
  ASSERT_GE(masks_on.size(), 35u);  // ~41 pulses in the second
  for (size_t i = 0; i < masks_on.size(); ++i) {
    EXPECT_EQ(masks_on[i], masks_on[0] == 1 ? (i % 2 ? 2 : 1) : (i % 2 ? 1 : 2)) << "pulse " << i;
  }
  ASSERT_GT(trip_s, 0.0) << "no laser watchdog trip in the emulator's log";
  const double reaction_s = trip_s - last_laser_write_s.load();
  std::printf(
      "laser watchdog: tripped %.1f ms after the last heartbeat (%.1f ms after the link "
      "was destroyed); %zu alternating pulses before\n",
      reaction_s * 1e3, (trip_s - destroyed_s) * 1e3, masks_on.size());
  // 200 ms of the firmware's watchdog on the device clock, plus the tick's lateness and the pty's
  // delivery; never before its time.
  EXPECT_GE(reaction_s, 0.199);
  EXPECT_LE(reaction_s, 0.200 + 0.030);
  EXPECT_GE(device_->laserFaults(), 1u);
  EXPECT_GE(device_->counters(fw::kLaserChannel).watchdog_trips, 1u);
}

TEST_F(SerialLinkTest, TheJointTurnsAndItsEncoderSamplesReadTheTrueAngle) {
  auto joint = makeLink(fw::kJointChannel);
  std::mutex mutex;
  std::vector<EncoderSampleRaw> samples;
  joint->onEvent([&](const fw::Frame& frame, double) {
    if (auto s = decodeEncoderSample(frame)) {
      std::lock_guard<std::mutex> lock(mutex);
      samples.push_back(*s);
    }
  });
  joint->start();
  ASSERT_TRUE(waitForReplies(*joint, 2));
  std::string error;
  ASSERT_TRUE(jointVelocity(*joint, 0.5, &error)) << error;
  sleepFor(1.0);
  ASSERT_TRUE(jointStop(*joint, &error)) << error;
  ASSERT_TRUE(waitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return !samples.empty() && !(samples.back().flags & fw::kJointMoving);
      },
      1.0));
  sleepFor(0.05);
  const double true_rad = device_->jointAngleRad();
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_GE(samples.size(), 200u);  // 200 Hz for over a second
  const EncoderSampleRaw& last = samples.back();
  const double kCountRad = 2 * M_PI / 4096;
  const double read_rad = (last.turns * 4096.0 + last.count) * kCountRad;
  // 0.5 rad/s for ~1 s, less the ramps (100 deg/s^2 takes 0.29 s to reach 0.5 rad/s).
  EXPECT_GT(true_rad, 0.35);
  EXPECT_LT(true_rad, 0.55);
  EXPECT_NEAR(read_rad, true_rad, kCountRad);  // at rest: the encoder's quantisation only
  bool reached_speed = false;
  for (const EncoderSampleRaw& s : samples) reached_speed |= s.speed_urad_s == 500000;
  EXPECT_TRUE(reached_speed);
  for (size_t i = 1; i < samples.size(); ++i) {
    EXPECT_GT(samples[i].time_us, samples[i - 1].time_us);
  }
}

TEST_F(SerialLinkTest, PortErrorsSayWhatIsWrongAndHowToFixIt) {
  const std::string missing = dir_ + "/no_such_port";
  try {
    SerialPort port(SerialPortOptions{missing, 115200});
    FAIL() << "opened a missing port";
  } catch (const DeviceError& e) {
    EXPECT_EQ(std::string(e.what()),
              "serial port " + missing +
                  " does not exist: check the cable and the `port` parameter; ls /dev/serial/by-id "
                  "lists the connected devices");
  }
  const std::string file = dir_ + "/device.csv";  // a regular file
  try {
    SerialPort port(SerialPortOptions{file, 115200});
    FAIL() << "opened a regular file as a serial port";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find(file + " is not a serial port"), std::string::npos)
        << e.what();
  }
  try {
    SerialPort port(SerialPortOptions{device_->linkPath(fw::kJointChannel), 12345});
    FAIL() << "opened at 12345 baud";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported baud rate 12345; use one of 9600, 19200, "
                                         "38400, 57600, 115200, 230400, 460800, 921600"),
              std::string::npos)
        << e.what();
  }
  // A second opener of a port in use is refused (even as root: the advisory lock).
  SerialPort first(SerialPortOptions{device_->linkPath(fw::kJointChannel), 115200});
  EXPECT_EQ(first.describe(), "serial " + device_->linkPath(fw::kJointChannel) + " at 115200 baud");
  try {
    SerialPort second(SerialPortOptions{device_->linkPath(fw::kJointChannel), 115200});
    FAIL() << "a second opener got the port";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("is in use by another program"), std::string::npos)
        << e.what();
  }
}

TEST_F(SerialLinkTest, ALinkRetriesAMissingPortLoggingItOnceAndConnectsWhenItAppears) {
  FirmwareLinkOptions options;
  options.channel = fw::kTriggerChannel;
  options.retry_period_s = 0.1;
  const std::string path = dir_ + "/later";
  FirmwareLink link(
      [path] {
        return std::make_unique<SerialPort>(SerialPortOptions{path, 115200});
      },
      &EmulatedDevice::realtimeNow, options);
  std::vector<std::string> logs;
  std::mutex mutex;
  int connects = 0;
  std::string connect_error = "not run";
  link.onLog([&](bool error, const std::string& message) {
    std::lock_guard<std::mutex> lock(mutex);
    logs.push_back((error ? "E " : "I ") + message);
  });
  // A handler may send commands: they are served on the link thread itself.
  link.onConnect([&] {
    ++connects;
    if (setWatchdog(link, 0.5, &connect_error)) connect_error.clear();
  });
  link.start();
  sleepFor(0.55);  // ~5 attempts
  std::string error;
  EXPECT_FALSE(link.command(fw::kTriggerStop, nullptr, 0, &error));
  EXPECT_EQ(error, "not connected: serial port " + path +
                       " does not exist: check the cable and the `port` parameter; ls "
                       "/dev/serial/by-id lists the connected devices");
  {
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_EQ(logs.size(), 1u);  // one line, not one per retry
    EXPECT_EQ(logs[0], "E cannot open the trigger channel: serial port " + path +
                           " does not exist: check the cable and the `port` parameter; ls "
                           "/dev/serial/by-id lists the connected devices (retrying every 0.1 s)");
  }
  EXPECT_FALSE(link.status().connected);

  ASSERT_EQ(::symlink(device_->slavePath(fw::kTriggerChannel).c_str(), path.c_str()), 0);
  ASSERT_TRUE(waitFor([&] { return link.status().heartbeat_replies >= 3; }, 1.0));
  EXPECT_EQ(connects, 1);
  EXPECT_EQ(connect_error, "");
  EXPECT_TRUE(link.status().connected);
  EXPECT_EQ(link.status().error, "");
  EXPECT_EQ(link.status().reconnects, 0u);  // the first open is not a reconnect
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(logs.size(), 2u);
  EXPECT_EQ(logs[1], "I connected the trigger channel (serial " + path + " at 115200 baud)");
}

TEST_F(SerialLinkTest, ReconnectsAfterTheLinkIsDestroyedAndRecreated) {
  auto link = makeLink(fw::kLaserChannel);
  link->start();
  ASSERT_TRUE(waitForReplies(*link, 3));
  const double offset_s = link->status().clock.offset_s;
  link.reset();  // closes the port: the device's laser watchdog trips
  ASSERT_TRUE(
      waitFor([&] { return device_->counters(fw::kLaserChannel).watchdog_trips >= 1; }, 1.0));

  link = makeLink(fw::kLaserChannel);
  link->start();
  ASSERT_TRUE(waitForReplies(*link, 3));
  const LinkStatus s = link->status();
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.missed_replies, 0u);
  EXPECT_EQ(s.parse_errors, 0u);                  // nothing stale from the closed session
  EXPECT_NEAR(s.clock.offset_s, offset_s, 5e-3);  // the same device clock
  std::string error;
  const auto status = getStatus(*link, &error);
  ASSERT_TRUE(status.has_value()) << error;
  EXPECT_EQ(status->watchdog_trips, 1u);
  EXPECT_EQ(status->errors, device_->counters(fw::kLaserChannel).errors);
}

TEST_F(SerialLinkTest, ADeviceRestartIsAReconnectAndRestartsTheClockSync) {
  auto link = makeLink(fw::kLaserChannel);
  link->start();
  ASSERT_TRUE(waitForReplies(*link, 5));
  // The device resets: its ports vanish, and it comes back with its clock at 10 s.
  device_.reset();
  ASSERT_TRUE(waitFor([&] { return !link->status().connected; }, 1.0));
  EmulatedDeviceOptions options;
  options.link_dir = dir_ + "/links";
  options.clock_offset_s = 10.0;
  options.seed = 8;
  device_ = std::make_unique<EmulatedDevice>(options);
  device_->start();
  ASSERT_TRUE(waitFor([&] { return link->status().clock_resets == 1; }, 2.0));
  ASSERT_TRUE(waitFor([&] { return link->status().clock.exchanges >= 10; }, 2.0));
  const LinkStatus s = link->status();
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.reconnects, 1u);
  const uint64_t now_us = device_->deviceNowUs();
  ASSERT_LT(now_us, 20'000'000u);
  // Only the new device's exchanges: its clock mapped within the jitter's bracket.
  EXPECT_NEAR(*link->toHost(now_us), device_->deviceToHost(now_us), 2e-3);
  std::lock_guard<std::mutex> lock(log_mutex_);
  ASSERT_GE(logs_.size(), 4u);
  EXPECT_EQ(logs_[0].rfind("I connected the laser channel", 0), 0u) << logs_[0];
  EXPECT_EQ(logs_[1].rfind("E lost the laser channel (serial " +
                               device_->linkPath(fw::kLaserChannel) + " at 115200 baud): serial",
                           0),
            0u)
      << logs_[1];
  bool restarted = false;
  for (const std::string& l : logs_)
    restarted |= l.find("restarted (its clock went back") != std::string::npos;
  EXPECT_TRUE(restarted);
}

TEST_F(SerialLinkTest, CommandFailuresSayWhy) {
  auto link = makeLink(fw::kTriggerChannel);
  link->start();
  ASSERT_TRUE(waitForReplies(*link, 2));
  std::string error;
  // A watchdog of 10 ms is below the firmware's 50 ms: the device refuses it.
  uint8_t payload[fw::kMaxPayload];
  EXPECT_FALSE(link->command(fw::kSetWatchdog, payload, buildSetWatchdog(10, payload), &error));
  EXPECT_EQ(error, "NACK bad argument for kSetWatchdog");
  // A laser command on the trigger channel.
  EXPECT_FALSE(laserEnable(*link, &error));
  EXPECT_EQ(error, "NACK wrong channel for kLaserEnable");
  EXPECT_EQ(link->status().nacks, 2u);
  // Checked here before sending.
  EXPECT_FALSE(triggerStart(*link, 0.02, 0.03, &error));
  EXPECT_EQ(error, "triggerStart: exposure_s 0.03 must be > 0 and shorter than the period 0.02 s");
  EXPECT_FALSE(setWatchdog(*link, 10.0, &error));
  EXPECT_EQ(error, "setWatchdog: timeout_s 10 is out of range; give 0.05..5 s");
  EXPECT_TRUE(setWatchdog(*link, 0.5, &error)) << error;

  // A device that stops answering.
  device_->stop();
  EXPECT_FALSE(link->command(fw::kTriggerStop, nullptr, 0, &error));
  EXPECT_EQ(error, "no reply to kTriggerStop within 0.25 s on the trigger channel (serial " +
                       device_->linkPath(fw::kTriggerChannel) +
                       " at 115200 baud); is the firmware running?");
  ASSERT_TRUE(waitFor([&] { return !link->status().answering; }, 1.0));
  EXPECT_NE(link->status().error.find("device not answering on the trigger channel"),
            std::string::npos)
      << link->status().error;
  EXPECT_GE(link->status().missed_replies, 3u);
}

// ---- The typed helpers on fixed bytes -----------------------------------------------------------

fw::Frame frameOf(uint8_t type, const uint8_t* payload, uint8_t size) {
  fw::Frame f;
  f.type = type;
  f.size = size;
  std::memcpy(f.payload, payload, size);
  return f;
}

TEST(DeviceCommands, BuildsPayloadsLittleEndianInTheWiresUnits) {
  uint8_t p[fw::kMaxPayload];
  ASSERT_EQ(buildTriggerStart(24390, 5000, p), 8);
  EXPECT_EQ(std::vector<uint8_t>(p, p + 8),
            (std::vector<uint8_t>{0x46, 0x5f, 0x00, 0x00, 0x88, 0x13, 0x00, 0x00}));
  ASSERT_EQ(buildLaserSchedule({0x0001, 0x0302}, p), 5);
  EXPECT_EQ(std::vector<uint8_t>(p, p + 5), (std::vector<uint8_t>{2, 0x01, 0x00, 0x02, 0x03}));
  ASSERT_EQ(buildJointVelocity(-1000000, p), 4);
  EXPECT_EQ(std::vector<uint8_t>(p, p + 4), (std::vector<uint8_t>{0xc0, 0xbd, 0xf0, 0xff}));
  ASSERT_EQ(buildJointPosition(3141593, 0, p), 8);
  EXPECT_EQ(std::vector<uint8_t>(p, p + 4), (std::vector<uint8_t>{0xd9, 0xef, 0x2f, 0x00}));
}

TEST(DeviceCommands, DecodesEventsAndRefusesWrongSizes) {
  uint8_t p[fw::kMaxPayload];
  fw::PayloadWriter w(p);
  w.u32(77);
  w.u64(1234567890123ull);
  w.u32(5000);
  w.u16(0x0003);
  const auto pulse = decodeTriggerEvent(frameOf(fw::kTriggerEvent, p, w.size()));
  ASSERT_TRUE(pulse.has_value());
  EXPECT_EQ(pulse->sequence, 77u);
  EXPECT_EQ(pulse->start_us, 1234567890123ull);
  EXPECT_EQ(pulse->exposure_us, 5000u);
  EXPECT_EQ(pulse->laser_mask, 3);
  EXPECT_FALSE(decodeTriggerEvent(frameOf(fw::kTriggerEvent, p, w.size() - 1)).has_value());
  EXPECT_FALSE(decodeTriggerEvent(frameOf(fw::kEncoderSample, p, w.size())).has_value());

  fw::PayloadWriter e(p);
  e.u64(42);
  e.u16(4095);
  e.i32(-3);
  e.i32(-523599);
  e.u8(fw::kJointMoving | fw::kJointHomed);
  const auto sample = decodeEncoderSample(frameOf(fw::kEncoderSample, p, e.size()));
  ASSERT_TRUE(sample.has_value());
  EXPECT_EQ(sample->time_us, 42u);
  EXPECT_EQ(sample->count, 4095);
  EXPECT_EQ(sample->turns, -3);
  EXPECT_EQ(sample->speed_urad_s, -523599);
  EXPECT_EQ(sample->flags, 0x03);

  fw::PayloadWriter r(p);
  r.u8(fw::kWatchdog);
  r.u32(9);
  const auto err = decodeError(frameOf(fw::kError, p, r.size()));
  ASSERT_TRUE(err.has_value());
  EXPECT_EQ(errorCodeName(err->code), "watchdog");
  EXPECT_EQ(err->errors_total, 9u);
  EXPECT_EQ(errorCodeName(fw::kBadCrc), "bad CRC");
  EXPECT_EQ(errorCodeName(200), "error 200");
  EXPECT_FALSE(decodeStatus(frameOf(fw::kStatus, p, 5)).has_value());
}

}  // namespace
}  // namespace scanner
