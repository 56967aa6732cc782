// firmware_emulator: the scanner's microcontroller firmware on pseudo-terminals, for running the
// host's device nodes without the board. Makes DIR/trigger, DIR/laser and DIR/joint (open them as
// the nodes' serial ports) and serves them until SIGINT or SIGTERM.
//
//   firmware_emulator --link-dir DIR [--log FILE] [--clock-offset-s X] [--drift-ppm Y]
//       [--jitter-s Z] [--seed N] [--lasers N] [--joint-angle-rad A] [--encoder-noise-counts C]
// Arguments starting with __ (roslaunch's __name:=, __log:=) are passed over (tool_args.h).
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <string>

#include "scanner/devices/emulated_device.h"
#include "tool_args.h"

namespace {

const char* kUsage =
    "usage: firmware_emulator --link-dir DIR [--log FILE] [--clock-offset-s X] [--drift-ppm Y]\n"
    "    [--jitter-s Z] [--seed N] [--lasers N] [--joint-angle-rad A] [--encoder-noise-counts C]\n"
    "  Emulates the scanner's microcontroller on pseudo-terminals DIR/trigger, DIR/laser and\n"
    "  DIR/joint until SIGINT/SIGTERM; SIGUSR1 mutes or unmutes its replies. Device clock:\n"
    "  offset X s (default 1000), drift Y ppm (default 40); replies delayed by uniform 0..Z s\n"
    "  (default 0.002); --log writes a CSV of every trigger edge, laser change and watchdog\n"
    "  trip (host_time_s,device_us,event,value).\n";

}  // namespace

int main(int argc, char** argv) {
  const scanner::tools::ToolArgs args(
      argc, argv, kUsage, {},
      {"link-dir", "log", "clock-offset-s", "drift-ppm", "jitter-s", "seed", "lasers",
       "joint-angle-rad", "encoder-noise-counts"});
  if (!args.positional().empty()) args.fail("unexpected argument '" + args.positional()[0] + "'");
  scanner::EmulatedDeviceOptions options;
  options.link_dir = args.get("link-dir");
  options.log_path = args.get("log", options.log_path);
  // The device clock is unsigned: its offset cannot be negative.
  options.clock_offset_s = args.number("clock-offset-s", options.clock_offset_s, 0.0, 1e9);
  options.drift_ppm = args.number("drift-ppm", options.drift_ppm, -1e5, 1e5);
  options.reply_jitter_s = args.number("jitter-s", options.reply_jitter_s, 0.0, 1.0);
  options.seed = static_cast<uint32_t>(
      args.integer("seed", static_cast<int>(options.seed), 0, 2147483647));
  options.firmware.laser_count = static_cast<uint8_t>(
      args.integer("lasers", options.firmware.laser_count, 1, scanner_fw::kMaxLasers));
  options.initial_joint_angle_rad =
      args.number("joint-angle-rad", options.initial_joint_angle_rad, -1e6, 1e6);
  options.encoder_noise_counts =
      args.number("encoder-noise-counts", options.encoder_noise_counts, 0.0, 1e6);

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
