// The scanner's microcontroller inside the simulator: the real firmware (firmware/src, the same
// code as on the board and in the emulated device) on a simulated board whose trigger exposes the
// simulated camera, whose laser outputs light the simulated sheets, whose stepper turns the
// simulated joint and whose encoder reads it. The host reaches it through byte streams with a
// latency and jitter, and its clock runs with an offset and a drift from simulated time, so the
// host's clock mapping is exercised as on hardware. ROS-free; not thread-safe (one caller).
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <vector>

#include "firmware.h"
#include "scanner/sim/rig.h"

namespace scanner {
namespace sim {

struct SimDeviceOptions {
  // laser_count (the rig's outputs, RigConfig::wiring) and encoder_bits are taken from the rig.
  scanner_fw::FirmwareConfig firmware;
  double time_origin_s = 0.0;      // simulated time at which the device clock reads clock_offset_s
  double clock_offset_s = 1000.0;  // the device's clock at time_origin_s (it booted earlier)
  double clock_drift_ppm = 40.0;   // the device's crystal runs this much fast
  double link_latency_s = 0.0005;  // each direction, plus a uniform 0..link_jitter_s
  double link_jitter_s = 0.002;
  double start_angle_rad = 0.0;    // the joint's true angle at power-up
  bool encoder_noise = true;       // the rig's encoder noise
  uint32_t seed = 1;
};

// One finished camera exposure, as the trigger line and the laser outputs made it.
struct SimExposure {
  uint32_t sequence = 0;      // the firmware's pulse number (its kTriggerEvent's)
  double start_s = 0.0;       // simulated time of the trigger's rising edge
  double exposure_s = 0.0;    // until the falling edge
  uint16_t lasers_mask = 0;   // outputs that emitted at some moment of the exposure (bit i:
                              // every laser of the rig's wiring[i])
  uint8_t power_percent[scanner_fw::kMaxLasers] = {};  // per output
};

// What an exposure lit: every laser of each output in its mask (through rig.wiring), in id order,
// each at its output's power.
struct LitLasers {
  std::vector<int> laser_ids;
  std::vector<double> power_percent;  // per laser_ids entry
};
LitLasers litLasers(const SimExposure& exposure, const RigConfig& rig);

// Bytes on their way to the host.
struct SimBytes {
  uint8_t channel = 0;
  double deliver_s = 0.0;
  std::vector<uint8_t> data;
};

class SimDevice {
 public:
  // Throws std::invalid_argument when the rig wires more outputs than the firmware has (16) or
  // an output to a laser the rig lacks.
  SimDevice(const RigConfig& rig, const SimDeviceOptions& options);
  ~SimDevice();
  SimDevice(const SimDevice&) = delete;
  SimDevice& operator=(const SimDevice&) = delete;

  // Bytes the host sent at now_s; they reach the firmware after the link's latency.
  void fromHost(uint8_t channel, const std::vector<uint8_t>& bytes, double now_s);
  // Runs the device up to simulated time t_s (every firmware deadline and delivery in order);
  // returns the exposures that ended, oldest first.
  std::vector<SimExposure> advanceTo(double t_s);
  // Device-to-host bytes due by t_s, in order.
  std::vector<SimBytes> toHost(double t_s);

  // The joint's true angle at simulated time t_s (within the last seconds), rad.
  double jointAngleAt(double t_s) const;
  // The joint's true speed now, rad/s.
  double jointSpeed() const { return joint_speed_rad_s_; }
  // Device clock reading at a simulated time, and back.
  uint64_t deviceTime_us(double t_s) const;
  double simTime(uint64_t device_us) const;

  const scanner_fw::Firmware& firmware() const { return *firmware_; }
  // The encoder's raw count when the joint is at its zero (the rig's encoder offset).
  double encoderOffsetRad() const { return rig_.encoder.offset_rad; }

 private:
  class Board;
  friend class Board;
  struct Segment {  // the joint turns at speed from angle at time
    double t_s, angle_rad, speed_rad_s;
  };
  void setStepRate(float microsteps_per_s);
  uint16_t readEncoder();
  void write(uint8_t channel, const uint8_t* data, uint16_t size);
  void setTrigger(bool high);
  void setLasers(uint16_t mask, const uint8_t* power);
  double latency();

  RigConfig rig_;
  SimDeviceOptions options_;
  std::unique_ptr<Board> board_;
  std::unique_ptr<scanner_fw::Firmware> firmware_;
  std::mt19937_64 rng_;
  double now_s_ = 0.0;  // the simulated time of the firmware call in progress

  std::deque<SimBytes> to_device_;
  std::deque<SimBytes> to_host_;
  double last_to_device_s_[scanner_fw::kChannelCount] = {};
  double last_to_host_s_[scanner_fw::kChannelCount] = {};

  std::deque<Segment> joint_;  // the joint's history, newest last
  double joint_speed_rad_s_ = 0.0;

  bool exposing_ = false;
  SimExposure current_;
  uint16_t lasers_now_ = 0;
  uint8_t power_now_[scanner_fw::kMaxLasers] = {};
  std::vector<SimExposure> finished_;
  scanner_fw::FrameParser trigger_parser_;  // reads the firmware's own trigger events
  std::deque<uint32_t> pending_sequences_;
};

}  // namespace sim
}  // namespace scanner
