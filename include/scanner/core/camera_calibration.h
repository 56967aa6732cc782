// Camera calibration from target detections (Ceres): the intrinsics and distortion of a pinhole
// (in air, or the seed's pinhole in water), the refractive port in front of a camera whose in-air
// intrinsics are known, and the pose of a target for a calibrated camera.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/calibration_target.h"
#include "scanner/core/camera_model.h"

namespace scanner {

// What became of one view in a solve.
struct ViewReport {
  std::string source;
  bool used = false;
  std::string rejection;          // why it was not used; empty when used
  int corners = 0;                // detected
  int outliers = 0;               // corners rejected as outliers
  double rms_px = 0.0;            // over the corners used
  Rigid3 camera_T_target = Rigid3::Identity();
};

struct CameraCalibrationOptions {
  // Radial coefficients estimated: 2 (k1, k2; k3 held at 0, as ROS camera_calibration does by
  // default) or 3. Tangential p1, p2 are estimated unless fix_tangential.
  int radial_coefficients = 2;
  bool fix_tangential = false;
  double huber_px = 1.0;          // robust loss scale
  // A corner whose residual exceeds this many robust sigmas (and min_outlier_px) is an outlier.
  double outlier_sigmas = 5.0;
  double min_outlier_px = 0.5;
  // A view whose median corner error exceeds this many times the typical view's (and
  // min_outlier_px) is rejected as a whole.
  double outlier_view_factor = 4.0;
  int min_corners = 6;            // fewer in a view: rejected
  int min_views = 3;
};

struct CameraCalibrationResult {
  bool usable = false;
  std::string error;              // why not usable, with what to do about it
  Intrinsics intrinsics;
  // Standard deviations of fx, fy, cx, cy, k1, k2, p1, p2, k3 from the Ceres covariance (held
  // parameters have 0), scaled by the residuals' variance.
  std::array<double, 9> stddev{};
  double rms_px = 0.0;            // over every corner used
  int corners_used = 0;
  int views_used = 0;
  std::vector<ViewReport> views;  // one per input view, in input order
  std::string solver_report;      // Ceres BriefReport of the last solve
};

// Calibrates a pinhole with plumb_bob distortion from views of a target: Zhang's closed form
// from the homographies of planar views (DLT for non-planar ones), then one Ceres problem over
// intrinsics, distortion and every view's pose with a Huber loss, outliers removed and the
// problem solved again. Never throws on bad data: result.usable says whether to trust it.
CameraCalibrationResult calibrateCamera(const std::vector<TargetDetection>& views, int width,
                                        int height, const CameraCalibrationOptions& options = {});

// Zhang's closed-form intrinsics (zero skew, no distortion) from planar views; views that are
// not planar use the DLT. nullopt when the views do not determine them.
std::optional<Intrinsics> initialIntrinsics(const std::vector<TargetDetection>& views, int width,
                                            int height);

struct PortCalibrationResult {
  bool usable = false;
  std::string error;
  FlatPort port;
  double normal_tilt_deg = 0.0;   // angle between the port normal and the optical axis
  // Standard deviations: port normal (deg, two directions across it), distance (m).
  std::array<double, 3> stddev{};
  double rms_px = 0.0;            // of the ray misses, scaled to pixels
  int corners_used = 0;
  std::vector<ViewReport> views;
  std::string solver_report;
};

// Estimates the flat port's normal and distance from in-water views of a target, the in-air
// intrinsics fixed; the port's thickness and refractive indices are taken from `initial`, whose
// normal and distance start the solve.
PortCalibrationResult calibratePort(const Intrinsics& in_air, const FlatPort& initial,
                                    const std::vector<TargetDetection>& views,
                                    const CameraCalibrationOptions& options = {});

// The pose of a target for a calibrated camera (port included), from its corners' rays: a
// pinhole PnP start refined by Ceres. nullopt when too few corners or the solve fails; *rms_px,
// when given, receives the ray misses' RMS in pixels.
std::optional<Rigid3> estimateTargetPose(const CameraModel& camera,
                                         const TargetDetection& detection,
                                         double* rms_px = nullptr);

// OpenCV's calibrateCamera on the corners of the views our solve used (all of them: OpenCV
// removes no outliers), with the same distortion terms, to compare against.
struct OpenCvCalibration {
  double rms_px = 0.0;
  Intrinsics intrinsics;
};
OpenCvCalibration openCvCalibration(const std::vector<TargetDetection>& views,
                                    const CameraCalibrationResult& ours, int width, int height,
                                    const CameraCalibrationOptions& options = {});

// One line per view: used with its RMS and outliers, or why it was rejected; then the count.
std::string viewReportTable(const std::vector<ViewReport>& views);
// The result for a person: views, RMS, every parameter with its standard deviation, the solver.
std::string cameraCalibrationReport(const CameraCalibrationResult& result);

// The YAML that ROS camera_calibration writes and camera_info_manager reads (image_width,
// camera_name, camera_matrix, distortion_model plumb_bob, distortion_coefficients,
// rectification_matrix, projection_matrix).
std::string cameraInfoYaml(const Intrinsics& intrinsics, const std::string& camera_name);
// Reads that YAML back; throws ConfigError naming the key.
Intrinsics parseCameraInfoYaml(const std::string& yaml_text, const std::string& source);
Intrinsics loadCameraInfoYaml(const std::string& path);

}  // namespace scanner
