#include "scanner/core/calibration.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "scanner/core/yaml_strict.h"

namespace scanner {

const std::vector<std::string>& laserColors() {
  static const std::vector<std::string> colors = {"green", "red",     "blue",  "cyan",
                                                  "magenta", "yellow", "white"};
  return colors;
}

const Laser* Calibration::laser(int id) const {
  for (const auto& l : lasers) {
    if (l.id == id) return &l;
  }
  return nullptr;
}

namespace {

Intrinsics readCamera(StrictMap m) {
  Intrinsics c;
  c.width = m.integer("width");
  if (c.width <= 0) m.fail("width", "must be a positive number of pixels");
  c.height = m.integer("height");
  if (c.height <= 0) m.fail("height", "must be a positive number of pixels");
  c.fx = m.positive("fx");
  c.fy = m.positive("fy");
  c.cx = m.number("cx");
  c.cy = m.number("cy");
  if (c.cx < 0 || c.cx > c.width) m.fail("cx", "must lie inside the image (0 .. width)");
  if (c.cy < 0 || c.cy > c.height) m.fail("cy", "must lie inside the image (0 .. height)");
  m.choice("distortion_model", {"plumb_bob"});
  const auto d = m.numbers("distortion", 5);
  for (size_t i = 0; i < 5; ++i) c.distortion[i] = d[i];
  m.finish();
  return c;
}

Laser readLaser(StrictMap m) {
  Laser l;
  l.id = m.integer("id");
  if (l.id < 0) m.fail("id", "must be >= 0");
  l.name = m.text("name");
  if (l.name.empty()) m.fail("name", "must not be empty");
  l.color = m.choice("color", laserColors());
  l.wavelength_nm = m.inRange("wavelength_nm", 200.0, 2000.0);
  StrictMap plane = m.map("plane");
  l.plane.normal = plane.unitVector3("normal");
  l.plane.d = plane.number("d");
  plane.finish();
  m.finish();
  return l;
}

Rigid3 readTransform(StrictMap m) {
  Rigid3 t = Rigid3::Identity();
  t.translation() = m.vector3("translation");
  const auto q = m.numbers("quaternion_xyzw", 4);
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (std::abs(quat.norm() - 1.0) > 1e-6) {
    m.fail("quaternion_xyzw", "must be a unit quaternion, but its norm is " +
                                  std::to_string(quat.norm()) + "; normalise it");
  }
  t.linear() = quat.normalized().toRotationMatrix();
  m.finish();
  return t;
}

void writeVector(std::ostream& out, const double* v, int n) {
  out << "[";
  for (int i = 0; i < n; ++i) out << (i ? ", " : "") << v[i];
  out << "]";
}

}  // namespace

std::optional<FlatPort> readOptionalFlatPort(StrictMap& parent, bool with_water_index) {
  if (!parent.has("port")) {
    if (parent.defined("port")) parent.node("port");  // `port: ~` says "no port" explicitly
    return std::nullopt;
  }
  StrictMap m = parent.map("port");
  FlatPort p;
  m.choice("type", {"flat"});
  p.normal = m.unitVector3("normal");
  if (p.normal.z() <= 0.0) m.fail("normal", "must point forward (positive z in camera_optical)");
  p.distance_m = m.inRange("distance_m", 0.0, 1.0);
  p.thickness_m = m.inRange("thickness_m", 0.0, 0.2);
  p.n_air = m.inRange("refractive_index_air", 1.0, 3.0);
  p.n_port = m.inRange("refractive_index_port", 1.0, 3.0);
  if (with_water_index) p.n_water = m.inRange("refractive_index_water", 1.0, 3.0);
  m.finish();
  return p;
}

Calibration parseCalibration(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  Calibration cal;
  cal.camera = readCamera(root.map("camera"));
  cal.port = readOptionalFlatPort(root, true);
  std::set<int> ids;
  for (auto& laser_map : root.listOfMaps("lasers")) {
    const int index = static_cast<int>(cal.lasers.size());
    cal.lasers.push_back(readLaser(laser_map));
    if (!ids.insert(cal.lasers.back().id).second) {
      root.fail("lasers", "laser " + std::to_string(index) + " repeats id " +
                              std::to_string(cal.lasers.back().id) + "; ids must be unique");
    }
  }
  if (cal.lasers.empty()) root.fail("lasers", "must list at least one laser");
  cal.rotor_T_camera = readTransform(root.map("rotor_T_camera"));
  cal.encoder_offset_rad = root.inRange("encoder_offset_rad", -2.0 * kPi, 2.0 * kPi);
  root.finish();
  return cal;
}

Calibration loadCalibration(const std::string& path) {
  return parseCalibration(readTextFile(path, "calibration file"), path);
}

std::string calibrationToYaml(const Calibration& cal) {
  std::ostringstream out;
  out << std::setprecision(17);
  const Intrinsics& c = cal.camera;
  out << "# scanner calibration (DESIGN.md, \"The calibration file\"); metres, radians, pixels.\n";
  out << "camera:\n  width: " << c.width << "\n  height: " << c.height << "\n  fx: " << c.fx
      << "\n  fy: " << c.fy << "\n  cx: " << c.cx << "\n  cy: " << c.cy
      << "\n  distortion_model: plumb_bob\n  distortion: ";
  writeVector(out, c.distortion.data(), 5);
  out << "\n";
  if (cal.port) {
    const FlatPort& p = *cal.port;
    out << "port:\n  type: flat\n  normal: ";
    writeVector(out, p.normal.data(), 3);
    out << "\n  distance_m: " << p.distance_m << "\n  thickness_m: " << p.thickness_m
        << "\n  refractive_index_air: " << p.n_air << "\n  refractive_index_port: " << p.n_port
        << "\n  refractive_index_water: " << p.n_water << "\n";
  } else {
    out << "port: ~\n";
  }
  out << "lasers:\n";
  for (const Laser& l : cal.lasers) {
    out << "  - id: " << l.id << "\n    name: " << l.name << "\n    color: " << l.color
        << "\n    wavelength_nm: " << l.wavelength_nm << "\n    plane:\n      normal: ";
    writeVector(out, l.plane.normal.data(), 3);
    out << "\n      d: " << l.plane.d << "\n";
  }
  const Eigen::Quaterniond q(cal.rotor_T_camera.linear());
  const double xyzw[4] = {q.x(), q.y(), q.z(), q.w()};
  out << "rotor_T_camera:\n  translation: ";
  writeVector(out, cal.rotor_T_camera.translation().data(), 3);
  out << "\n  quaternion_xyzw: ";
  writeVector(out, xyzw, 4);
  out << "\nencoder_offset_rad: " << cal.encoder_offset_rad << "\n";
  return out.str();
}

void saveCalibration(const Calibration& calibration, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw ConfigError(path + ": cannot write the calibration file; check the folder");
  out << calibrationToYaml(calibration);
  if (!out) throw ConfigError(path + ": writing the calibration file failed");
}

}  // namespace scanner
