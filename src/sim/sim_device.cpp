#include "scanner/sim/sim_device.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace scanner {
namespace sim {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kJointHistory_s = 5.0;  // exposures are rendered well within this

}  // namespace

LitLasers litLasers(const SimExposure& exposure, const RigConfig& rig) {
  LitLasers lit;
  lit.laser_ids = laserIdsOfMask(exposure.lasers_mask, rig.wiring);
  for (int id : lit.laser_ids) {
    lit.power_percent.push_back(exposure.power_percent[outputOfLaser(rig.wiring, id)]);
  }
  return lit;
}

class SimDevice::Board : public scanner_fw::Board {
 public:
  explicit Board(SimDevice& device) : device_(device) {}
  void setTrigger(bool high) override { device_.setTrigger(high); }
  void setLasers(uint16_t mask, const uint8_t* power) override { device_.setLasers(mask, power); }
  void setStepRate(float microsteps_per_s) override { device_.setStepRate(microsteps_per_s); }
  uint16_t readEncoder() override { return device_.readEncoder(); }
  void write(uint8_t channel, const uint8_t* data, uint16_t size) override {
    device_.write(channel, data, size);
  }

 private:
  SimDevice& device_;
};

SimDevice::SimDevice(const RigConfig& rig, const SimDeviceOptions& options)
    : rig_(rig), options_(options), rng_(options.seed) {
  if (rig_.wiring.size() > scanner_fw::kMaxLasers) {
    throw std::invalid_argument("the rig wires its lasers to " +
                                std::to_string(rig_.wiring.size()) + " outputs (a cross-line "
                                "projector one per laser, a coded one one per colour); the "
                                "firmware drives at most " +
                                std::to_string(scanner_fw::kMaxLasers) + ": use fewer lasers, "
                                "or run the simulator with trigger_mode internal or external");
  }
  for (size_t i = 0; i < rig_.wiring.size(); ++i) {
    for (int id : rig_.wiring[i]) {
      if (std::none_of(rig_.lasers.begin(), rig_.lasers.end(),
                       [id](const SimLaser& l) { return l.laser.id == id; })) {
        throw std::invalid_argument("the rig's laser output " + std::to_string(i) +
                                    " drives laser " + std::to_string(id) + ", which the rig "
                                    "lacks; fix RigConfig::wiring");
      }
    }
  }
  if (!(options_.link_latency_s >= 0) || !(options_.link_jitter_s >= 0)) {
    throw std::invalid_argument("the simulated link's latency and jitter must be >= 0");
  }
  options_.firmware.laser_count = static_cast<uint8_t>(std::max<size_t>(1, rig_.wiring.size()));
  options_.firmware.encoder_bits = static_cast<uint8_t>(rig_.encoder.bits);
  now_s_ = options_.time_origin_s;
  joint_.push_back({now_s_, options_.start_angle_rad, 0.0});
  board_ = std::make_unique<Board>(*this);
  firmware_ = std::make_unique<scanner_fw::Firmware>(*board_, options_.firmware);
}

SimDevice::~SimDevice() = default;

uint64_t SimDevice::deviceTime_us(double t_s) const {
  const double device_s = (t_s - options_.time_origin_s) * (1.0 + options_.clock_drift_ppm * 1e-6) +
                          options_.clock_offset_s;
  return static_cast<uint64_t>(std::llround(std::max(0.0, device_s) * 1e6));
}

double SimDevice::simTime(uint64_t device_us) const {
  return options_.time_origin_s + (static_cast<double>(device_us) * 1e-6 - options_.clock_offset_s) /
                                      (1.0 + options_.clock_drift_ppm * 1e-6);
}

double SimDevice::latency() {
  std::uniform_real_distribution<double> jitter(0.0, options_.link_jitter_s);
  return options_.link_latency_s + (options_.link_jitter_s > 0 ? jitter(rng_) : 0.0);
}

void SimDevice::fromHost(uint8_t channel, const std::vector<uint8_t>& bytes, double now_s) {
  if (channel >= scanner_fw::kChannelCount || bytes.empty()) return;
  // A serial link keeps the order of bytes: a chunk never overtakes the one before.
  const double deliver = std::max(now_s + latency(), last_to_device_s_[channel]);
  last_to_device_s_[channel] = deliver;
  SimBytes chunk{channel, deliver, bytes};
  const auto at = std::upper_bound(
      to_device_.begin(), to_device_.end(), deliver,
      [](double t, const SimBytes& b) { return t < b.deliver_s; });
  to_device_.insert(at, std::move(chunk));
}

std::vector<SimExposure> SimDevice::advanceTo(double t_s) {
  // Deliveries and firmware deadlines in time order, each at its own moment, so a trigger edge
  // happens when the firmware scheduled it and not at the caller's step.
  for (int guard = 0; guard < 1000000; ++guard) {
    const double deadline = simTime(firmware_->nextDeadline_us());
    const double delivery =
        to_device_.empty() ? std::numeric_limits<double>::infinity() : to_device_.front().deliver_s;
    const double next = std::min(deadline, delivery);
    if (next > t_s) break;
    now_s_ = std::max(now_s_, next);
    if (delivery <= deadline) {
      const SimBytes chunk = std::move(to_device_.front());
      to_device_.pop_front();
      firmware_->receive(chunk.channel, chunk.data.data(), static_cast<uint16_t>(chunk.data.size()),
                         deviceTime_us(now_s_));
    } else {
      firmware_->tick(std::max(firmware_->nextDeadline_us(), deviceTime_us(now_s_)));
    }
  }
  now_s_ = std::max(now_s_, t_s);
  firmware_->tick(deviceTime_us(now_s_));
  while (!joint_.empty() && joint_.front().t_s < now_s_ - kJointHistory_s && joint_.size() > 1 &&
         joint_[1].t_s < now_s_ - kJointHistory_s) {
    joint_.pop_front();
  }
  std::vector<SimExposure> out;
  out.swap(finished_);
  return out;
}

std::vector<SimBytes> SimDevice::toHost(double t_s) {
  std::vector<SimBytes> out;
  // Per channel in order; across channels by delivery time.
  std::stable_sort(to_host_.begin(), to_host_.end(),
                   [](const SimBytes& a, const SimBytes& b) { return a.deliver_s < b.deliver_s; });
  while (!to_host_.empty() && to_host_.front().deliver_s <= t_s) {
    out.push_back(std::move(to_host_.front()));
    to_host_.pop_front();
  }
  return out;
}

double SimDevice::jointAngleAt(double t_s) const {
  // The newest segment that starts at or before t_s.
  auto it = std::upper_bound(joint_.begin(), joint_.end(), t_s,
                             [](double t, const Segment& s) { return t < s.t_s; });
  const Segment& s = it == joint_.begin() ? joint_.front() : *std::prev(it);
  return s.angle_rad + s.speed_rad_s * (t_s - s.t_s);
}

void SimDevice::setStepRate(float microsteps_per_s) {
  const double speed = static_cast<double>(microsteps_per_s) / options_.firmware.microsteps_per_rev *
                       kTwoPi;
  if (speed == joint_speed_rad_s_) return;
  joint_.push_back({now_s_, jointAngleAt(now_s_), speed});
  joint_speed_rad_s_ = speed;
}

uint16_t SimDevice::readEncoder() {
  const EncoderConfig& e = rig_.encoder;
  std::normal_distribution<double> gaussian;
  const double noise = options_.encoder_noise ? gaussian(rng_) : 0.0;
  // encoderReading wraps to [0, 2 pi); the count is the same quantisation.
  const double reading = encoderReading(e, jointAngleAt(now_s_ - e.latency_s), noise);
  const double counts_per_rev = std::ldexp(1.0, e.bits);
  const long count = std::lround(reading / kTwoPi * counts_per_rev);
  return static_cast<uint16_t>(count % static_cast<long>(counts_per_rev));
}

void SimDevice::write(uint8_t channel, const uint8_t* data, uint16_t size) {
  if (channel >= scanner_fw::kChannelCount || size == 0) return;
  if (channel == scanner_fw::kTriggerChannel) {
    for (uint16_t i = 0; i < size; ++i) {
      if (trigger_parser_.feed(data[i], deviceTime_us(now_s_)) == scanner_fw::FrameParser::kFrame &&
          trigger_parser_.frame().type == scanner_fw::kTriggerEvent) {
        scanner_fw::PayloadReader r(trigger_parser_.frame().payload, trigger_parser_.frame().size);
        pending_sequences_.push_back(r.u32());
      }
    }
  }
  const double deliver = std::max(now_s_ + latency(), last_to_host_s_[channel]);
  last_to_host_s_[channel] = deliver;
  to_host_.push_back(SimBytes{channel, deliver, std::vector<uint8_t>(data, data + size)});
}

void SimDevice::setTrigger(bool high) {
  if (high && !exposing_) {
    exposing_ = true;
    current_ = SimExposure();
    current_.start_s = now_s_;
    current_.lasers_mask = lasers_now_;
    std::copy(power_now_, power_now_ + scanner_fw::kMaxLasers, current_.power_percent);
  } else if (!high && exposing_) {
    exposing_ = false;
    current_.exposure_s = now_s_ - current_.start_s;
    if (!pending_sequences_.empty()) {
      current_.sequence = pending_sequences_.front();
      pending_sequences_.pop_front();
    }
    finished_.push_back(current_);
  }
}

void SimDevice::setLasers(uint16_t mask, const uint8_t* power) {
  lasers_now_ = mask;
  std::copy(power, power + scanner_fw::kMaxLasers, power_now_);
  if (exposing_) {
    current_.lasers_mask |= mask;
    for (int i = 0; i < scanner_fw::kMaxLasers; ++i) {
      if (mask & (1u << i)) current_.power_percent[i] = power[i];
    }
  }
}

}  // namespace sim
}  // namespace scanner
