#include "scanner/sim/rig.h"

#include <cmath>
#include <map>
#include <set>

#include "scanner/core/color_code.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace sim {
namespace {

Intrinsics readCamera(StrictMap m, double* f_number, double* pixel_pitch_m) {
  Intrinsics c;
  c.width = m.integer("width");
  c.height = m.integer("height");
  if (c.width <= 0 || c.height <= 0) m.fail("width", "width and height must be positive");
  *pixel_pitch_m = m.positive("pixel_pitch_um") * 1e-6;
  const double focal_m = m.positive("focal_length_mm") * 1e-3;
  c.fx = c.fy = focal_m / *pixel_pitch_m;
  Vector3 pp(0.5 * (c.width - 1), 0.5 * (c.height - 1), 0.0);
  if (m.defined("principal_point")) {
    const auto p = m.numbers("principal_point", 2);
    pp = Vector3(p[0], p[1], 0.0);
  }
  c.cx = pp.x();
  c.cy = pp.y();
  const auto d = m.defined("distortion") ? m.numbers("distortion", 5) : std::vector<double>(5, 0.0);
  for (size_t i = 0; i < 5; ++i) c.distortion[i] = d[i];
  *f_number = m.inRange("f_number", 0.5, 64.0);
  m.finish();
  return c;
}

Rigid3 readMount(StrictMap m) {
  const Vector3 position = m.vector3("camera_position_m");
  const double tilt = degToRad(m.inRange("camera_tilt_deg", -90.0, 90.0));
  const double yaw = degToRad(m.inRange("camera_yaw_deg", -180.0, 180.0, 0.0));
  const double roll = degToRad(m.inRange("camera_roll_deg", -180.0, 180.0, 0.0));
  m.finish();
  // A level camera looks along the rotor's x: optical z = x, optical x = -y, optical y = -z.
  Eigen::Matrix3d level;
  level.col(0) = -Vector3::UnitY();
  level.col(1) = -Vector3::UnitZ();
  level.col(2) = Vector3::UnitX();
  // Tilting down turns optical z towards -z of the rotor: a negative turn about optical x.
  Rigid3 t = Rigid3::Identity();
  t.linear() = Eigen::AngleAxisd(yaw, Vector3::UnitZ()).toRotationMatrix() * level *
               Eigen::AngleAxisd(-tilt, Vector3::UnitX()).toRotationMatrix() *
               Eigen::AngleAxisd(roll, Vector3::UnitZ()).toRotationMatrix();
  t.translation() = position;
  return t;
}

SimLaser readLaser(StrictMap m, const Point3& origin, const Point3& aim) {
  SimLaser s;
  s.laser.id = m.integer("id");
  if (s.laser.id < 0) m.fail("id", "must be >= 0");
  s.laser.name = m.text("name");
  s.laser.color = m.choice("color", laserColors());
  s.laser.wavelength_nm = m.inRange("wavelength_nm", 200.0, 2000.0);
  const double line_angle = degToRad(m.inRange("line_angle_deg", -90.0, 90.0));
  s.fan_angle_rad = degToRad(m.inRange("fan_angle_deg", 0.1, 170.0));
  s.sheet_sigma_m = m.positive("sheet_sigma_mm") * 1e-3;
  s.power_w = m.positive("power_mw") * 1e-3;
  s.channel_response = m.vector3("channel_response");
  if (s.channel_response.minCoeff() < 0.0 || s.channel_response.maxCoeff() > 1.0 ||
      s.channel_response.sum() <= 0.0) {
    m.fail("channel_response", "must be three quantum efficiencies in 0..1, not all zero");
  }
  m.finish();
  s.origin_camera = origin;
  s.central_direction = (aim - origin).normalized();
  // The line runs at line_angle from the camera's vertical axis (y, down) as seen along the fan.
  const Vector3 in_image(std::sin(line_angle), std::cos(line_angle), 0.0);
  const Vector3& c = s.central_direction;
  const Vector3 along = (in_image - in_image.dot(c) * c).normalized();
  s.laser.plane = Plane::throughPoint(c.cross(along), origin);
  return s;
}

// The coded projector: the sheets of a colour code (core/color_code.h), fanned about the
// projector's vertical axis (the camera's y, made perpendicular to the aim) from first_angle_deg
// to last_angle_deg about the aim, each in its colour.
std::vector<SimLaser> readCodedProjector(StrictMap m, const Point3& origin, const Point3& aim) {
  ColorCodeOptions code_options;
  const std::string pattern = m.choice("pattern", {"paper"});
  (void)pattern;  // the one preset: 54 sheets, 6 colours, windows of 3
  code_options.length = m.integer("sheets", code_options.length);
  const ColorCode code = generateColorCode(code_options);
  const double first = m.inRange("first_angle_deg", -45.0, 45.0);
  const double last = m.inRange("last_angle_deg", -45.0, 45.0);
  if (!(last > first)) m.fail("last_angle_deg", "must be greater than first_angle_deg");
  const double fan = degToRad(m.inRange("fan_angle_deg", 0.1, 170.0));
  const double sigma = m.positive("sheet_sigma_mm") * 1e-3;
  const double power = m.positive("power_mw") * 1e-3;
  StrictMap colors = m.map("colors");
  struct ColorLight {
    double wavelength_nm;
    Rgb response;
    bool mixed;
  };
  std::map<std::string, ColorLight> light;
  for (const CodeColor& c : code.colors) {
    StrictMap one = colors.map(c.name);
    ColorLight l{one.inRange("wavelength_nm", 200.0, 2000.0), one.vector3("channel_response"),
                 one.boolean("mixed", false)};
    if (l.response.minCoeff() < 0.0 || l.response.maxCoeff() > 1.0 || l.response.sum() <= 0.0) {
      one.fail("channel_response", "must be three quantum efficiencies in 0..1, not all zero");
    }
    one.finish();
    light[c.name] = l;
  }
  colors.finish();
  m.finish();

  const Vector3 c = (aim - origin).normalized();
  const Vector3 up = (Vector3::UnitY() - Vector3::UnitY().dot(c) * c).normalized();
  const std::vector<double> angles = sheetAnglesDeg(code.size(), first, last);
  std::vector<SimLaser> sheets;
  for (int i = 0; i < code.size(); ++i) {
    const Eigen::AngleAxisd turn(degToRad(angles[i]), up);
    SimLaser s;
    s.laser.id = i;
    s.laser.name = "sheet_" + std::to_string(i);
    s.laser.color = code.colors[code.code[i]].name;
    s.laser.wavelength_nm = light[s.laser.color].wavelength_nm;
    s.channel_response = light[s.laser.color].response;
    s.mixed = light[s.laser.color].mixed;
    s.origin_camera = origin;
    s.central_direction = turn * c;
    s.fan_angle_rad = fan;
    s.sheet_sigma_m = sigma;
    s.power_w = power;
    // The sheet holds its centre direction and the vertical: its line runs down the image.
    s.laser.plane = Plane::throughPoint(s.central_direction.cross(up).normalized(), origin);
    sheets.push_back(s);
  }
  return sheets;
}

}  // namespace

RigConfig parseRig(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  RigConfig rig;
  rig.camera = readCamera(root.map("camera"), &rig.sensor.f_number, &rig.sensor.pixel_pitch_m);
  rig.port = readOptionalFlatPort(root, false);  // the water's index is the scene's
  rig.rotor_T_camera = readMount(root.map("mount"));

  StrictMap projector = root.map("projector");
  const Point3 origin = projector.vector3("position_m");
  const Point3 aim = projector.vector3("aim_point_m");
  if ((aim - origin).norm() < 1e-3) projector.fail("aim_point_m", "must differ from position_m");
  std::set<int> ids;
  if (projector.defined("coded")) {
    if (projector.defined("lasers")) {
      projector.fail("coded", "a projector has either lasers (cross-line) or coded sheets");
    }
    rig.lasers = readCodedProjector(projector.map("coded"), origin, aim);
    rig.projector = ProjectorKind::kCoded;
  }
  for (auto& laser : projector.defined("coded") ? std::vector<StrictMap>{}
                                                 : projector.listOfMaps("lasers")) {
    rig.lasers.push_back(readLaser(laser, origin, aim));
    if (!ids.insert(rig.lasers.back().laser.id).second) {
      projector.fail("lasers", "laser ids must be unique; " +
                                   std::to_string(rig.lasers.back().laser.id) + " repeats");
    }
  }
  if (rig.lasers.empty()) projector.fail("lasers", "must list at least one laser");
  // The microcontroller has 16 outputs: the coded projector's 54 sheets share one per colour.
  if (projector.defined("coded")) {
    for (const CodeColor& color : sixColors()) {
      std::vector<int> sheets;
      for (const SimLaser& s : rig.lasers) {
        if (s.laser.color == color.name) sheets.push_back(s.laser.id);
      }
      if (!sheets.empty()) rig.wiring.push_back(sheets);
    }
  } else {
    for (const SimLaser& s : rig.lasers) rig.wiring.push_back({s.laser.id});
  }
  projector.finish();

  StrictMap sensor = root.map("sensor");
  rig.sensor.exposure_us = sensor.positive("exposure_us");
  rig.sensor.gain_db = sensor.inRange("gain_db", 0.0, 48.0);
  rig.sensor.full_well_e = sensor.positive("full_well_e");
  rig.sensor.read_noise_e = sensor.nonNegative("read_noise_e", 0.0);
  rig.sensor.bit_depth = sensor.integer("bit_depth");
  if (rig.sensor.bit_depth != 8 && rig.sensor.bit_depth != 12) {
    sensor.fail("bit_depth", "must be 8 or 12");
  }
  rig.sensor.speckle_contrast = sensor.inRange("speckle_contrast", 0.0, 1.0, 0.0);
  sensor.finish();

  StrictMap encoder = root.map("encoder");
  rig.encoder.bits = encoder.integer("bits");
  if (rig.encoder.bits < 4 || rig.encoder.bits > 24) encoder.fail("bits", "must lie in 4..24");
  rig.encoder.noise_rad = encoder.nonNegative("noise_rad", 0.0);
  rig.encoder.latency_s = encoder.inRange("latency_s", 0.0, 1.0, 0.0);
  rig.encoder.rate_hz = encoder.inRange("rate_hz", 1.0, 10000.0);
  rig.encoder.offset_rad = encoder.inRange("offset_rad", -2.0 * kPi, 2.0 * kPi, 0.0);
  encoder.finish();

  if (root.defined("render")) {
    StrictMap render = root.map("render");
    rig.supersampling = render.integer("supersampling", rig.supersampling);
    if (rig.supersampling < 1 || rig.supersampling > 16) {
      render.fail("supersampling", "must lie in 1..16");
    }
    rig.texture_supersampling =
        render.integer("texture_supersampling", rig.texture_supersampling);
    if (rig.texture_supersampling < 1 || rig.texture_supersampling > 16) {
      render.fail("texture_supersampling", "must lie in 1..16");
    }
    render.finish();
  }
  root.finish();
  return rig;
}

RigConfig loadRig(const std::string& path) {
  return parseRig(readTextFile(path, "rig file"), path);
}

Calibration trueCalibration(const RigConfig& rig, const Medium& medium) {
  Calibration cal;
  cal.projector = rig.projector;
  cal.camera = rig.camera;
  cal.port = rig.port;
  if (cal.port) cal.port->n_water = medium.refractive_index;
  for (const SimLaser& s : rig.lasers) cal.lasers.push_back(s.laser);
  cal.rotor_T_camera = rig.rotor_T_camera;
  cal.encoder_offset_rad = rig.encoder.offset_rad;
  return cal;
}

Rgb laserChannelAttenuation(const SimLaser& laser, const Medium& medium) {
  if (laser.mixed) return medium.attenuation_per_m;
  const double beta = medium.attenuation_per_m.dot(laser.channel_response) /
                      laser.channel_response.sum();
  return Rgb::Constant(beta);
}

Rgb laserSignalAfter(const SimLaser& laser, const Medium& medium, double path_m) {
  return laser.channel_response.cwiseProduct(
      (-path_m * laserChannelAttenuation(laser, medium)).array().exp().matrix());
}

double encoderReading(const EncoderConfig& encoder, double true_angle_rad, double gaussian) {
  const double counts_per_rev = std::ldexp(1.0, encoder.bits);
  const double step = 2.0 * kPi / counts_per_rev;
  const double raw = true_angle_rad + encoder.noise_rad * gaussian + encoder.offset_rad;
  double counts = std::fmod(std::round(raw / step), counts_per_rev);
  if (counts < 0) counts += counts_per_rev;
  return counts * step;
}

}  // namespace sim
}  // namespace scanner
