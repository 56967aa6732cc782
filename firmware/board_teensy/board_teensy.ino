// The scanner's microcontroller: a Teensy 4.x, USB type "Triple Serial". The logic is all in
// firmware/src (class Firmware, host-tested); this sketch is only the Board it drives: pins, the
// step timer, the SSI encoder, a 64-bit microsecond clock, and the loop feeding the three ports.
// Build: see README.md (firmware/src must be in this sketch's src/ folder).
#include "src/firmware.h"

using scanner_fw::Firmware;
using scanner_fw::FirmwareConfig;

// ---- Pins (Teensy 4.x, 3.3 V: level-shift anything 5 V) ------------------------------------------
constexpr uint8_t kTriggerPin = 2;               // camera trigger input, high = expose
constexpr uint8_t kLaserPins[] = {3, 4};         // laser enable / PWM power (FlexPWM pins)
constexpr uint8_t kLaserCount = sizeof(kLaserPins);
constexpr uint8_t kStepPin = 5, kDirPin = 6, kMotorEnablePin = 7;  // stepper driver, enable low
constexpr uint8_t kSsiClockPin = 8, kSsiDataPin = 9;              // absolute encoder (RS-422 buffered)
constexpr uint8_t kEncoderBits = 12;
constexpr uint32_t kSsiQuietUs = 25;             // the encoder's monoflop time between reads

// The Board for this hardware. setLasers and setTrigger are called from loop() only; the step
// timer's ISR touches only the STEP pin.
class TeensyBoard : public scanner_fw::Board {
 public:
  void begin() {
    pinMode(kTriggerPin, OUTPUT);
    digitalWriteFast(kTriggerPin, LOW);
    analogWriteResolution(8);
    for (uint8_t i = 0; i < kLaserCount; ++i) {
      pinMode(kLaserPins[i], OUTPUT);
      analogWriteFrequency(kLaserPins[i], 20000);
      analogWrite(kLaserPins[i], 0);
    }
    pinMode(kStepPin, OUTPUT);
    pinMode(kDirPin, OUTPUT);
    pinMode(kMotorEnablePin, OUTPUT);
    digitalWriteFast(kMotorEnablePin, LOW);
    pinMode(kSsiClockPin, OUTPUT);
    digitalWriteFast(kSsiClockPin, HIGH);  // SSI idles high
    pinMode(kSsiDataPin, INPUT);
  }

  void setTrigger(bool high) override { digitalWriteFast(kTriggerPin, high ? HIGH : LOW); }

  void setLasers(uint16_t mask, const uint8_t* power_percent) override {
    for (uint8_t i = 0; i < kLaserCount; ++i) {
      const bool on = mask & (1u << i);
      analogWrite(kLaserPins[i], on ? (power_percent[i] * 255 + 50) / 100 : 0);
    }
  }

  // Two timer interrupts per microstep (STEP high, then low).
  void setStepRate(float microsteps_per_s) override {
    const float rate = fabsf(microsteps_per_s);
    if (rate < 1.0f) {  // slower than the timer's useful range: at rest
      if (stepping_) step_timer_.end();
      stepping_ = false;
      return;
    }
    digitalWriteFast(kDirPin, microsteps_per_s > 0 ? HIGH : LOW);
    const float half_period_us = 500000.0f / rate;
    if (stepping_) {
      step_timer_.update(half_period_us);
    } else {
      stepping_ = step_timer_.begin(stepIsr, half_period_us);
    }
  }

  // SSI: a falling clock edge latches the position, then MSB first on each rising edge.
  uint16_t readEncoder() override {
    const uint32_t now = micros();
    if (have_count_ && now - last_read_us_ < kSsiQuietUs) return count_;
    uint16_t value = 0;
    for (uint8_t bit = 0; bit < kEncoderBits; ++bit) {
      digitalWriteFast(kSsiClockPin, LOW);
      delayNanoseconds(500);
      digitalWriteFast(kSsiClockPin, HIGH);
      delayNanoseconds(500);
      value = static_cast<uint16_t>((value << 1) | digitalReadFast(kSsiDataPin));
    }
    last_read_us_ = micros();
    have_count_ = true;
    count_ = value;  // binary code; a Gray-coded encoder needs a conversion here
    return count_;
  }

  // Drops a frame rather than block the loop when the host is not reading the port.
  void write(uint8_t channel, const uint8_t* data, uint16_t size) override {
    Stream& port = portOf(channel);
    if (port.availableForWrite() < static_cast<int>(size)) return;
    port.write(data, size);
  }

  static Stream& portOf(uint8_t channel) {
    switch (channel) {
      case scanner_fw::kTriggerChannel: return Serial;
      case scanner_fw::kLaserChannel: return SerialUSB1;
      default: return SerialUSB2;
    }
  }

 private:
  static void stepIsr() {
    static bool level = false;
    level = !level;
    digitalWriteFast(kStepPin, level ? HIGH : LOW);
  }
  IntervalTimer step_timer_;
  bool stepping_ = false;
  uint16_t count_ = 0;
  bool have_count_ = false;
  uint32_t last_read_us_ = 0;
};

// micros() wraps every 71.6 minutes; the loop calls this far more often than that.
uint64_t micros64() {
  static uint32_t last = 0;
  static uint64_t high = 0;
  const uint32_t now = micros();
  if (now < last) high += 1ULL << 32;
  last = now;
  return high | now;
}

FirmwareConfig makeConfig() {
  FirmwareConfig config;
  config.laser_count = kLaserCount;
  config.encoder_bits = kEncoderBits;
  return config;  // the rest: the defaults of firmware.h (match the mechanics there)
}

TeensyBoard board;
Firmware firmware(board, makeConfig());

void setup() {
  board.begin();
  Serial.begin(115200);  // USB CDC: the baud rate is ignored
  SerialUSB1.begin(115200);
  SerialUSB2.begin(115200);
}

void pump(Stream& port, uint8_t channel) {
  uint8_t buffer[64];
  int available = port.available();
  while (available > 0) {
    const int n = port.readBytes(reinterpret_cast<char*>(buffer),
                                 available < 64 ? available : 64);
    if (n <= 0) break;
    firmware.receive(channel, buffer, static_cast<uint16_t>(n), micros64());
    available -= n;
  }
}

void loop() {
  pump(Serial, scanner_fw::kTriggerChannel);
  pump(SerialUSB1, scanner_fw::kLaserChannel);
  pump(SerialUSB2, scanner_fw::kJointChannel);
  firmware.tick(micros64());
}
