#include "scanner/core/calibration.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "scanner/core/camera_calibration.h"
#include "scanner/core/coded_decoding.h"
#include "scanner/core/geometry.h"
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

void writeCamera(std::ostream& out, const Intrinsics& c) {
  out << "camera:\n  width: " << c.width << "\n  height: " << c.height << "\n  fx: " << c.fx
      << "\n  fy: " << c.fy << "\n  cx: " << c.cx << "\n  cy: " << c.cy
      << "\n  distortion_model: plumb_bob\n  distortion: ";
  writeVector(out, c.distortion.data(), 5);
  out << "\n";
}

void writePort(std::ostream& out, const std::optional<FlatPort>& port) {
  if (!port) {
    out << "port: ~\n";
    return;
  }
  const FlatPort& p = *port;
  out << "port:\n  type: flat\n  normal: ";
  writeVector(out, p.normal.data(), 3);
  out << "\n  distance_m: " << p.distance_m << "\n  thickness_m: " << p.thickness_m
      << "\n  refractive_index_air: " << p.n_air << "\n  refractive_index_port: " << p.n_port
      << "\n  refractive_index_water: " << p.n_water << "\n";
}

void writeRotorTCamera(std::ostream& out, const Rigid3& rotor_T_camera) {
  const Eigen::Quaterniond q(rotor_T_camera.linear());
  const double xyzw[4] = {q.x(), q.y(), q.z(), q.w()};
  out << "rotor_T_camera:\n  translation: ";
  writeVector(out, rotor_T_camera.translation().data(), 3);
  out << "\n  quaternion_xyzw: ";
  writeVector(out, xyzw, 4);
  out << "\n";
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
  if (root.defined("projector") &&
      root.choice("projector", {"cross_line", "coded"}) == "coded") {
    cal.projector = ProjectorKind::kCoded;
    try {
      codedProjectorOf(cal);
    } catch (const std::invalid_argument& e) {
      root.fail("projector", std::string("is coded, but its lasers are no coded pattern: ") +
                                 e.what());
    }
  }
  root.finish();
  return cal;
}

Calibration loadCalibration(const std::string& path) {
  return parseCalibration(readTextFile(path, "calibration file"), path);
}

std::string calibrationToYaml(const Calibration& cal) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "# scanner calibration (docs/design.md, \"The calibration file\"); metres, radians, pixels.\n";
  if (cal.projector == ProjectorKind::kCoded) out << "projector: coded\n";
  writeCamera(out, cal.camera);
  writePort(out, cal.port);
  out << "lasers:\n";
  for (const Laser& l : cal.lasers) {
    out << "  - id: " << l.id << "\n    name: " << l.name << "\n    color: " << l.color
        << "\n    wavelength_nm: " << l.wavelength_nm << "\n    plane:\n      normal: ";
    writeVector(out, l.plane.normal.data(), 3);
    out << "\n      d: " << l.plane.d << "\n";
  }
  writeRotorTCamera(out, cal.rotor_T_camera);
  out << "encoder_offset_rad: " << cal.encoder_offset_rad << "\n";
  return out.str();
}

namespace {

double defaultWavelength(const std::string& color) {
  if (color == "red") return 650.0;
  if (color == "blue") return 450.0;
  if (color == "green") return 525.0;
  return 0.0;
}

// A laser of a part file: `plane` as [nx, ny, nz, d] or as the calibration file's {normal, d}.
Laser readLaserPart(StrictMap m) {
  Laser l;
  l.id = m.integer("id");
  if (l.id < 0) m.fail("id", "must be >= 0");
  l.name = m.text("name", "laser_" + std::to_string(l.id));
  l.color = m.choice("color", laserColors(), "green");
  const double fallback = defaultWavelength(l.color);
  l.wavelength_nm = fallback > 0 ? m.inRange("wavelength_nm", 200.0, 2000.0, fallback)
                                 : m.inRange("wavelength_nm", 200.0, 2000.0);
  const YAML::Node plane = m.node("plane");
  if (plane.IsSequence()) {
    if (plane.size() != 4) m.fail("plane", "give the plane as [nx, ny, nz, d] (n . X + d = 0)");
    const Vector3 n(plane[0].as<double>(), plane[1].as<double>(), plane[2].as<double>());
    if (std::abs(n.norm() - 1.0) > 1e-6) {
      m.fail("plane", "the normal [nx, ny, nz] must have unit length; its norm is " +
                          std::to_string(n.norm()));
    }
    l.plane.normal = n;
    l.plane.d = plane[3].as<double>();
  } else {
    StrictMap pm(plane, m.source(), m.keyPath("plane"));
    l.plane.normal = pm.unitVector3("normal");
    l.plane.d = pm.number("d");
    pm.finish();
  }
  // What calibrate_lasers reports beside the plane; read so that the file stays strict.
  m.nonNegative("rms_mm", 0.0);
  m.nonNegative("points", 0.0);
  m.nonNegative("views", 0.0);
  m.finish();
  return l;
}

}  // namespace

CalibrationParts parseCalibrationParts(const std::string& yaml_text, const std::string& source) {
  CalibrationParts parts;
  const YAML::Node node = parseYaml(yaml_text, source);
  if (node.IsMap() && node["camera_matrix"]) {
    parts.camera = parseCameraInfoYaml(yaml_text, source);
    return parts;
  }
  StrictMap root(node, source, "");
  if (root.defined("projector")) {
    parts.projector = root.choice("projector", {"cross_line", "coded"}) == "coded"
                          ? ProjectorKind::kCoded
                          : ProjectorKind::kCrossLine;
  }
  if (root.defined("camera")) parts.camera = readCamera(root.map("camera"));
  if (root.defined("port")) {
    parts.has_port = true;
    parts.port = readOptionalFlatPort(root, true);
  }
  if (root.defined("lasers")) {
    std::set<int> ids;
    for (auto& laser_map : root.listOfMaps("lasers")) {
      parts.lasers.push_back(readLaserPart(laser_map));
      if (!ids.insert(parts.lasers.back().id).second) {
        root.fail("lasers", "repeats id " + std::to_string(parts.lasers.back().id));
      }
    }
  }
  if (root.defined("rotor_T_camera")) parts.rotor_T_camera = readTransform(root.map("rotor_T_camera"));
  if (root.defined("encoder_offset_rad")) {
    parts.encoder_offset_rad = root.inRange("encoder_offset_rad", -2.0 * kPi, 2.0 * kPi);
  }
  root.finish();
  return parts;
}

CalibrationParts loadCalibrationParts(const std::string& path) {
  return parseCalibrationParts(readTextFile(path, "calibration part"), path);
}

std::string calibrationPartsToYaml(const CalibrationParts& parts) {
  std::ostringstream out;
  out << std::setprecision(17);
  if (parts.projector) {
    out << "projector: " << (*parts.projector == ProjectorKind::kCoded ? "coded" : "cross_line")
        << "\n";
  }
  if (parts.camera) writeCamera(out, *parts.camera);
  if (parts.has_port) writePort(out, parts.port);
  if (!parts.lasers.empty()) {
    out << "lasers:\n";
    for (const Laser& l : parts.lasers) {
      const double plane[4] = {l.plane.normal.x(), l.plane.normal.y(), l.plane.normal.z(),
                               l.plane.d};
      out << "  - {id: " << l.id << ", name: " << l.name << ", color: " << l.color
          << ", wavelength_nm: " << l.wavelength_nm << ", plane: ";
      writeVector(out, plane, 4);
      out << "}\n";
    }
  }
  if (parts.rotor_T_camera) writeRotorTCamera(out, *parts.rotor_T_camera);
  if (parts.encoder_offset_rad) out << "encoder_offset_rad: " << *parts.encoder_offset_rad << "\n";
  return out.str();
}

Calibration mergeCalibrationParts(const std::vector<CalibrationParts>& parts,
                                  const std::vector<std::string>& sources) {
  Calibration cal;
  bool camera = false, axis = false, offset = false;
  for (const CalibrationParts& part : parts) {
    if (part.projector) cal.projector = *part.projector;
    if (part.camera) {
      cal.camera = *part.camera;
      camera = true;
    }
    if (part.has_port) cal.port = part.port;
    for (const Laser& laser : part.lasers) {
      auto same = std::find_if(cal.lasers.begin(), cal.lasers.end(),
                               [&](const Laser& l) { return l.id == laser.id; });
      if (same != cal.lasers.end()) {
        *same = laser;
      } else {
        cal.lasers.push_back(laser);
      }
    }
    if (part.rotor_T_camera) {
      cal.rotor_T_camera = *part.rotor_T_camera;
      axis = true;
    }
    if (part.encoder_offset_rad) {
      cal.encoder_offset_rad = *part.encoder_offset_rad;
      offset = true;
    }
  }
  std::string names;
  for (const std::string& s : sources) names += (names.empty() ? "" : ", ") + s;
  auto missing = [&](const std::string& what, const std::string& tool) {
    throw ConfigError("none of " + names + " gives " + what + ": run " + tool +
                      " and pass its output too");
  };
  if (!camera) missing("the camera intrinsics", "calibrate_camera");
  if (cal.lasers.empty()) missing("a laser plane", "calibrate_lasers");
  if (!axis || !offset) missing("rotor_T_camera and encoder_offset_rad", "calibrate_axis");
  std::sort(cal.lasers.begin(), cal.lasers.end(),
            [](const Laser& a, const Laser& b) { return a.id < b.id; });
  // The merged file must be one the pipeline accepts.
  return parseCalibration(calibrationToYaml(cal), "the merged calibration");
}

CalibrationErrors calibrationErrors(const Calibration& e, const Calibration& t) {
  CalibrationErrors out;
  out.fx_percent = (e.camera.fx - t.camera.fx) / t.camera.fx * 100.0;
  out.fy_percent = (e.camera.fy - t.camera.fy) / t.camera.fy * 100.0;
  out.cx_px = e.camera.cx - t.camera.cx;
  out.cy_px = e.camera.cy - t.camera.cy;
  auto angle_deg = [](const Vector3& a, const Vector3& b) {
    return radToDeg(std::atan2(a.cross(b).norm(), a.dot(b)));
  };
  if (e.port && t.port) {
    out.port_compared = true;
    out.port_normal_deg = angle_deg(e.port->normal, t.port->normal);
    out.port_distance_mm = (e.port->distance_m - t.port->distance_m) * 1e3;
  }
  for (const Laser& laser : e.lasers) {
    const Laser* truth = t.laser(laser.id);
    if (!truth) continue;
    Plane p = laser.plane;
    if (p.normal.dot(truth->plane.normal) < 0) {
      p.normal = -p.normal;
      p.d = -p.d;
    }
    out.lasers.push_back({laser.id, angle_deg(p.normal, truth->plane.normal),
                          (p.d - truth->plane.d) * 1e3});
  }
  out.rotor_translation_mm =
      (e.rotor_T_camera.translation() - t.rotor_T_camera.translation()).norm() * 1e3;
  out.rotor_rotation_deg = radToDeg(
      Eigen::AngleAxisd(t.rotor_T_camera.linear().transpose() * e.rotor_T_camera.linear())
          .angle());
  out.encoder_offset_deg =
      radToDeg(std::remainder(e.encoder_offset_rad - t.encoder_offset_rad, 2 * kPi));
  return out;
}

std::string calibrationErrorsTable(const CalibrationErrors& e) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(4);
  out << "  fx " << e.fx_percent << " %, fy " << e.fy_percent << " %\n"
      << "  cx " << e.cx_px << " px, cy " << e.cy_px << " px\n";
  if (e.port_compared) {
    out << "  port normal " << e.port_normal_deg << " deg, distance " << e.port_distance_mm
        << " mm\n";
  }
  for (const auto& l : e.lasers) {
    out << "  laser " << l.id << " normal " << l.normal_deg << " deg, offset " << l.offset_mm
        << " mm\n";
  }
  out << "  rotor_T_camera translation " << e.rotor_translation_mm << " mm, rotation "
      << e.rotor_rotation_deg << " deg\n"
      << "  encoder offset " << e.encoder_offset_deg << " deg\n";
  return out.str();
}

void saveCalibration(const Calibration& calibration, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw ConfigError(path + ": cannot write the calibration file; check the folder");
  out << calibrationToYaml(calibration);
  if (!out) throw ConfigError(path + ": writing the calibration file failed");
}

}  // namespace scanner
