// The calibration file (docs/design.md, "The calibration file"): camera intrinsics and distortion, the
// port model, every laser and its plane, the camera-to-rotor transform and the encoder offset.
// Loaded and validated here and nowhere else.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "scanner/core/camera_model.h"
#include "scanner/core/geometry.h"

namespace scanner {

class StrictMap;

// One laser sheet of the projector. In cross-line mode one of the two lasers; in coded mode one
// sheet of the pattern.
struct Laser {
  int id = 0;              // unique, >= 0; carried by LaserLine messages
  std::string name;        // e.g. "laser_a"
  std::string color;       // green | red | blue | cyan | magenta | yellow | white
  double wavelength_nm = 0.0;
  Plane plane;             // in camera_optical, metres
};

// The colours a laser may be given in the file.
const std::vector<std::string>& laserColors();

// What made the lasers: the cross of two line lasers fired in turn (one laser per frame), or the
// coded multi-line projector, whose sheets (its lasers, in id order, each with its colour) all
// fire in one shot and are told apart by their colours (coded_decoding.h). The file's optional
// `projector` key: cross_line (the default) or coded.
enum class ProjectorKind { kCrossLine, kCoded };

struct Calibration {
  ProjectorKind projector = ProjectorKind::kCrossLine;
  Intrinsics camera;
  std::optional<FlatPort> port;  // absent: a pinhole calibrated in the medium it scans in
  std::vector<Laser> lasers;
  Rigid3 rotor_T_camera = Rigid3::Identity();  // camera_optical pose in scanner_rotor
  // Encoder reading at the joint's zero: joint_angle_rad = encoder_rad - encoder_offset_rad.
  double encoder_offset_rad = 0.0;

  CameraModel cameraModel() const { return CameraModel(camera, port); }
  // The laser with this id, or nullptr.
  const Laser* laser(int id) const;
};

// Parses calibration YAML text; `source` names it in errors. Throws ConfigError naming the key
// and what is wrong: a missing or unknown key, a non-unit normal, an impossible value.
Calibration parseCalibration(const std::string& yaml_text, const std::string& source);
// Loads and validates a calibration file (see parseCalibration).
Calibration loadCalibration(const std::string& path);
// The calibration as YAML text that parseCalibration reads back to the same values (17
// significant digits).
std::string calibrationToYaml(const Calibration& calibration);
// The optional `port` key of a calibration or rig file: absent or `~` for no port. The
// simulator's rig leaves out refractive_index_water (with_water_index = false): its scene's
// medium gives it. Throws ConfigError naming the key.
std::optional<FlatPort> readOptionalFlatPort(StrictMap& parent, bool with_water_index);
// Writes calibrationToYaml to `path`; throws ConfigError when it cannot.
void saveCalibration(const Calibration& calibration, const std::string& path);

// How far an estimated calibration lies from the truth, each figure as the calibration issue
// states its target. Lasers are matched by id; a plane and its negation are the same plane.
struct CalibrationErrors {
  double fx_percent = 0.0, fy_percent = 0.0;  // (estimated - true) / true * 100
  double cx_px = 0.0, cy_px = 0.0;
  bool port_compared = false;                 // both have a port
  double port_normal_deg = 0.0, port_distance_mm = 0.0;
  struct LaserError {
    int id = 0;
    double normal_deg = 0.0;
    double offset_mm = 0.0;                   // of d, the plane's distance from the camera centre
  };
  std::vector<LaserError> lasers;             // every laser of the estimate that the truth has
  double rotor_translation_mm = 0.0;          // |t_est - t_true|
  double rotor_rotation_deg = 0.0;            // angle of R_true^T R_est
  double encoder_offset_deg = 0.0;
};
CalibrationErrors calibrationErrors(const Calibration& estimated, const Calibration& truth);
// The errors as an aligned table of text, one figure a line.
std::string calibrationErrorsTable(const CalibrationErrors& errors);

// The pieces that the calibration tools write, each optional, merged into one calibration file by
// calibration_merge. A part file is any of: a camera_info YAML (as ROS camera_calibration writes
// it); a file with some of the calibration file's top-level keys; a laser list in the short form
// `lasers: [{id, plane: [nx, ny, nz, d]}]` (name, color and wavelength_nm optional).
struct CalibrationParts {
  std::optional<ProjectorKind> projector;  // the file says `projector:`
  std::optional<Intrinsics> camera;
  bool has_port = false;             // the file says something about the port (maybe `port: ~`)
  std::optional<FlatPort> port;
  std::vector<Laser> lasers;
  std::optional<Rigid3> rotor_T_camera;
  std::optional<double> encoder_offset_rad;
};
// Throws ConfigError naming the key, as parseCalibration does.
CalibrationParts parseCalibrationParts(const std::string& yaml_text, const std::string& source);
CalibrationParts loadCalibrationParts(const std::string& path);
// The parts as YAML that parseCalibrationParts reads back (17 significant digits); lasers in the
// short form with their name, color and wavelength.
std::string calibrationPartsToYaml(const CalibrationParts& parts);
// Later parts override earlier ones, laser by laser id. Throws ConfigError naming the section
// that no part gives (`sources` names the parts in the message).
Calibration mergeCalibrationParts(const std::vector<CalibrationParts>& parts,
                                  const std::vector<std::string>& sources);

}  // namespace scanner
