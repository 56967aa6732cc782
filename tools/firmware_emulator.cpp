// firmware_emulator: the scanner's microcontroller firmware on pseudo-terminals, for running the
// host's device nodes without the board. Makes DIR/trigger, DIR/laser and DIR/joint (open them as
// the nodes' serial ports) and serves them until SIGINT or SIGTERM.
//
//   firmware_emulator --link-dir DIR [--log FILE] [--clock-offset-s X] [--drift-ppm Y]
//       [--jitter-s Z] [--seed N] [--lasers N] [--joint-angle-rad A] [--encoder-noise-counts C]
// Arguments starting with __ (roslaunch's __name:=, __log:=) are ignored.
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <string>

#include "scanner/devices/emulated_device.h"

namespace {

const char* kUsage =
    "usage: firmware_emulator --link-dir DIR [--log FILE] [--clock-offset-s X] [--drift-ppm Y]\n"
    "    [--jitter-s Z] [--seed N] [--lasers N] [--joint-angle-rad A] [--encoder-noise-counts C]\n"
    "  Emulates the scanner's microcontroller on pseudo-terminals DIR/trigger, DIR/laser and\n"
    "  DIR/joint until SIGINT/SIGTERM; SIGUSR1 mutes or unmutes its replies. Device clock:\n"
    "  offset X s (default 1000), drift Y ppm (default 40); replies delayed by uniform 0..Z s\n"
    "  (default 0.002); --log writes a CSV of every trigger edge, laser change and watchdog\n"
    "  trip (host_time_s,device_us,event,value).\n";

[[noreturn]] void fail(const std::string& message) {
  std::fprintf(stderr, "%sfirmware_emulator: %s\n", kUsage, message.c_str());
  std::exit(2);
}

double toNumber(const std::string& key, const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') fail("--" + key + " must be a number, not '" + text + "'");
  return value;
}

}  // namespace

int main(int argc, char** argv) {
  const std::map<std::string, bool> known = {{"link-dir", true},
                                             {"log", true},
                                             {"clock-offset-s", true},
                                             {"drift-ppm", true},
                                             {"jitter-s", true},
                                             {"seed", true},
                                             {"lasers", true},
                                             {"joint-angle-rad", true},
                                             {"encoder-noise-counts", true}};
  std::map<std::string, std::string> values;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("__", 0) == 0) continue;  // roslaunch's remapping arguments
    if (arg == "-h" || arg == "--help") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (arg.rfind("--", 0) != 0) fail("unexpected argument '" + arg + "'");
    const std::string key = arg.substr(2);
    if (!known.count(key)) fail("unknown option --" + key);
    if (i + 1 >= argc) fail("--" + key + " needs a value");
    values[key] = argv[++i];
  }
  if (!values.count("link-dir")) fail("--link-dir is required: the folder for the channel links");

  scanner::EmulatedDeviceOptions options;
  options.link_dir = values["link-dir"];
  if (values.count("log")) options.log_path = values["log"];
  if (values.count("clock-offset-s")) {
    options.clock_offset_s = toNumber("clock-offset-s", values["clock-offset-s"]);
    if (options.clock_offset_s < 0)
      fail("--clock-offset-s must be >= 0 (the device clock is unsigned)");
  }
  if (values.count("drift-ppm")) options.drift_ppm = toNumber("drift-ppm", values["drift-ppm"]);
  if (values.count("jitter-s")) {
    options.reply_jitter_s = toNumber("jitter-s", values["jitter-s"]);
    if (options.reply_jitter_s < 0 || options.reply_jitter_s > 1) fail("--jitter-s must be 0..1");
  }
  if (values.count("seed")) options.seed = static_cast<uint32_t>(toNumber("seed", values["seed"]));
  if (values.count("lasers")) {
    const double n = toNumber("lasers", values["lasers"]);
    if (n < 1 || n > scanner_fw::kMaxLasers || n != static_cast<int>(n)) {
      fail("--lasers must be a whole number 1.." + std::to_string(scanner_fw::kMaxLasers));
    }
    options.firmware.laser_count = static_cast<uint8_t>(n);
  }
  if (values.count("joint-angle-rad")) {
    options.initial_joint_angle_rad = toNumber("joint-angle-rad", values["joint-angle-rad"]);
  }
  if (values.count("encoder-noise-counts")) {
    options.encoder_noise_counts = toNumber("encoder-noise-counts", values["encoder-noise-counts"]);
  }

  // The signals are taken by sigwait below, not by a handler: blocked before any thread starts,
  // so that the device thread never receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  try {
    scanner::EmulatedDevice device(options);
    device.start();
    for (uint8_t ch = 0; ch < scanner_fw::kChannelCount; ++ch) {
      std::printf("firmware_emulator: %s -> %s\n", device.linkPath(ch).c_str(),
                  device.slavePath(ch).c_str());
    }
    std::printf(
        "firmware_emulator: device clock offset %.6f s, drift %+.3f ppm, reply jitter "
        "%.4f s, %d laser(s); SIGINT or SIGTERM stops\n",
        options.clock_offset_s, options.drift_ppm, options.reply_jitter_s,
        options.firmware.laser_count);
    std::fflush(stdout);
    int received = 0;
    // SIGUSR1 mutes the device, or unmutes it: a broken transmit line, for tests of a device
    // that stops answering.
    while (sigwait(&signals, &received) == 0 && received == SIGUSR1) {
      device.setMuted(!device.muted());
      std::printf("firmware_emulator: %s\n", device.muted() ? "muted (sends nothing)" : "unmuted");
      std::fflush(stdout);
    }
    device.stop();
    const scanner::EmulatedDeviceCounters c = device.deviceCounters();
    std::printf(
        "firmware_emulator: stopped (%s): %u pulses, %llu watchdog trips, %llu bytes in, "
        "%llu out, %llu dropped\n",
        received == SIGINT ? "SIGINT" : "SIGTERM", device.pulses(),
        static_cast<unsigned long long>(c.watchdog_trips),
        static_cast<unsigned long long>(c.bytes_received),
        static_cast<unsigned long long>(c.bytes_sent),
        static_cast<unsigned long long>(c.bytes_dropped));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "firmware_emulator: %s\n", e.what());
    return 1;
  }
  return 0;
}
