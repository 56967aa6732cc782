// The simulated scanner rig: camera and port, projector, joint and encoder, sensor. Read from a
// rig YAML file (config/sim_rig.yaml is the reference unit of docs/design.md).
#pragma once

#include <string>
#include <vector>

#include "scanner/core/calibration.h"
#include "scanner/core/laser_schedule.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {

// One laser of the projector: the sheet and how much light it carries.
struct SimLaser {
  Laser laser;               // id, name, colour, wavelength and the sheet plane in camera_optical
  Point3 origin_camera;      // the fan's apex in water, camera_optical, metres
  Vector3 central_direction; // unit, the middle of the fan, camera_optical
  double fan_angle_rad = 0.0;  // full fan angle in water
  double sheet_sigma_m = 0.0;  // Gaussian sigma of the sheet's thickness profile
  double power_w = 0.0;        // optical power at full (100 %) PWM
  Rgb channel_response = Rgb::Zero();  // quantum efficiency of the R, G, B pixels at its wavelength
  // Light of several diodes (a magenta of a red and a blue one): each camera channel sees mostly
  // its own diode, so each fades with the water's attenuation of that channel and the hue shifts
  // with range. false: one wavelength, whose channels all fade alike and whose hue holds.
  bool mixed = false;
};

struct SensorConfig {
  double exposure_us = 0.0;
  double gain_db = 0.0;
  double f_number = 0.0;
  double pixel_pitch_m = 0.0;
  double full_well_e = 0.0;   // electrons at saturation (gain 0 dB maps it to full scale)
  double read_noise_e = 0.0;  // RMS, electrons
  int bit_depth = 8;          // 8 or 12
  double speckle_contrast = 0.0;  // 0: none; else the std/mean of multiplicative laser speckle
};

struct EncoderConfig {
  int bits = 12;              // counts per revolution = 2^bits
  double noise_rad = 0.0;     // RMS, before quantisation
  double latency_s = 0.0;     // a reading published at t measured the angle at t - latency_s
  double rate_hz = 200.0;     // JointState rate
  double offset_rad = 0.0;    // reading at the joint's zero
};

struct RigConfig {
  Intrinsics camera;
  std::optional<FlatPort> port;   // n_water is taken from the scene's medium
  Rigid3 rotor_T_camera = Rigid3::Identity();
  ProjectorKind projector = ProjectorKind::kCrossLine;  // kCoded: `projector: coded:`
  std::vector<SimLaser> lasers;
  // The microcontroller's laser outputs: wiring[i] the laser ids output i (bit i of a mask)
  // drives. The cross-line projector: one laser per output in the file's order; the coded one: one
  // output per colour its pattern uses, in sixColors() order (core/color_code.h).
  LaserWiring wiring;
  SensorConfig sensor;
  EncoderConfig encoder;
  int supersampling = 3;  // samples per pixel side where a laser sheet is seen
  // Samples per pixel side where a printed pattern (a target) changes within the pixel's
  // neighbourhood: area sampling keeps edges and corners sub-pixel exact.
  int texture_supersampling = 4;
};

// Parses rig YAML; throws ConfigError naming the key of anything missing, unknown or impossible.
RigConfig parseRig(const std::string& yaml_text, const std::string& source);
RigConfig loadRig(const std::string& path);

// The calibration that is exactly true for this rig in this medium, in the project's calibration
// format: what the pipeline uses when it runs on truth.
Calibration trueCalibration(const RigConfig& rig, const Medium& medium);

// The Lambert-Beer attenuation (1/m) of a laser's light as each camera channel sees it: one
// wavelength's (the medium's channels weighted by the laser's response) in all three, or for a
// mixed laser each channel's own. The renderer fades the sheets with it.
Rgb laserChannelAttenuation(const SimLaser& laser, const Medium& medium);
// The R, G, B signal a laser gives the camera after path_m of the medium (projector to surface to
// camera), relative to its channel_response at no path.
Rgb laserSignalAfter(const SimLaser& laser, const Medium& medium, double path_m);

// The encoder's reading for a true joint angle: noise, then quantisation to 2^bits counts, then
// the offset, wrapped to [0, 2 pi). `gaussian` is one standard normal draw.
double encoderReading(const EncoderConfig& encoder, double true_angle_rad, double gaussian);

}  // namespace sim
}  // namespace scanner
