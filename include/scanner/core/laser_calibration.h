// Laser plane calibration (Ceres): laser line centres on a target of known pose become 3D points
// where their camera rays meet the target's boards; a robust plane fit over every view, then a
// Ceres refinement with a robust loss. Also the rotation-axis calibration from a fixture seen at
// many encoder angles.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/calibration_target.h"
#include "scanner/core/camera_calibration.h"
#include "scanner/core/camera_model.h"
#include "scanner/core/geometry.h"

namespace scanner {

// The laser points of one view: the line centres that fall on a board of the target (within
// margin_m beyond its pattern), each moved to where its camera ray meets that board.
struct LaserViewPoints {
  std::string source;
  Rigid3 camera_T_target = Rigid3::Identity();
  std::vector<Point3> points;  // camera_optical, metres
  std::vector<int> boards;     // the board each point lies on
  std::vector<Pixel> pixels;   // the line centre of each point
  int centres = 0;             // line centres given
  std::string rejection;       // why the view gives no points; empty when it does
};

// Where the centres fall on the target whose pose is camera_T_target (from estimateTargetPose).
LaserViewPoints laserPointsOnTarget(const CameraModel& camera, const CalibrationTarget& target,
                                    const Rigid3& camera_T_target,
                                    const std::vector<Pixel>& centres, double margin_m = 0.0);

struct LaserPlaneOptions {
  double ransac_threshold_m = 0.002;  // inlier distance of the robust start
  int ransac_iterations = 1000;
  double huber_m = 0.0005;            // robust loss scale of the refinement
  int min_points = 50;
  uint32_t seed = 1;                  // RANSAC draws: the same data give the same plane
};

struct LaserPlaneResult {
  bool usable = false;
  std::string error;            // why not, and what to do
  Plane plane;                  // camera_optical, n . X + d = 0, d >= 0 (camera on the + side)
  double rms_m = 0.0;           // of the inliers' distances to the plane
  double max_abs_m = 0.0;       // largest inlier distance
  int points = 0;
  int inliers = 0;
  int views_used = 0;           // views that contributed points
  // Standard deviations of the normal's direction (deg, largest across it) and of d (m).
  std::array<double, 2> stddev{};
  std::string solver_report;
};

// Fits one laser's sheet to its points from every view. Fails (usable = false, with the reason)
// when the points are too few or lie on a line (one view of a flat board: add views at other
// distances or tilts, or use the L target).
LaserPlaneResult fitLaserPlane(const std::vector<LaserViewPoints>& views,
                               const LaserPlaneOptions& options = {});

// How far two lasers disagree on one flat surface: each laser's centres triangulated with its own
// plane, compared with the surface plane (e.g. the board, from the target pose).
struct LaserAgreement {
  double mean_a_m = 0.0, mean_b_m = 0.0;  // mean signed distance of each laser's points
  double rms_a_m = 0.0, rms_b_m = 0.0;
  int points_a = 0, points_b = 0;
  double disagreement_m() const { return mean_a_m - mean_b_m; }
};
// Triangulates each laser's centres with its plane (rays through the camera model) and measures
// them against `surface` (camera_optical); centres that land over 20 mm off it are not on the
// laser line and are left out.
LaserAgreement laserAgreement(const CameraModel& camera, const Plane& surface,
                              const Plane& plane_a, const std::vector<Pixel>& centres_a,
                              const Plane& plane_b, const std::vector<Pixel>& centres_b);

// ---- Rotation axis --------------------------------------------------------------------------

struct AxisView {
  TargetDetection detection;  // the fixture's corners in this image
  double encoder_rad = 0.0;   // the encoder's reading at the exposure
};

struct AxisCalibrationOptions {
  // Given: the fixture's pose in scanner_base is known (surveyed), and the encoder offset is
  // estimated. Not given: the fixture's pose is estimated, and the offset is held at
  // initial_encoder_offset_rad (scanner_base x is then where the rotor points at that reading).
  std::optional<Rigid3> base_T_fixture;
  double initial_encoder_offset_rad = 0.0;
  // Without a surveyed fixture the rotor frame's origin along the axis is a choice: the camera
  // centre lies at this height in scanner_rotor.
  double camera_height_m = 0.0;
  // The encoder's uncertainty per reading (quantisation step / sqrt(12) and noise): each view may
  // turn by what its corners show, held to its reading with this sigma. 0: the readings are
  // taken as exact.
  double encoder_sigma_rad = 2.0 * 3.14159265358979 / 4096 / 3.4641016151377544;
  double corner_sigma_px = 0.2;  // the corners' noise, to weigh the readings against them
  double huber_px = 1.0;
  double outlier_sigmas = 5.0;
  double min_outlier_px = 0.5;
  int min_corners = 8;
  int min_views = 6;
};

struct AxisCalibrationResult {
  bool usable = false;
  std::string error;
  Rigid3 rotor_T_camera = Rigid3::Identity();
  double encoder_offset_rad = 0.0;
  Rigid3 base_T_fixture = Rigid3::Identity();
  double tilt_deg = 0.0, roll_deg = 0.0;  // the camera's mount (yaw 0 by the frame convention)
  // Standard deviations: tilt, roll (deg), position x, y, z (m), encoder offset (deg); 0 where held.
  std::array<double, 6> stddev{};
  double rms_px = 0.0;
  double encoder_error_rms_rad = 0.0;  // of the views' fitted encoder errors
  int corners_used = 0;
  int views_used = 0;
  std::vector<ViewReport> views;
  std::string solver_report;
};

// Finds the camera-to-rotor transform and the encoder offset that best explain the fixture's
// corners at every encoder reading, through the calibrated camera (port included).
AxisCalibrationResult calibrateAxis(const CameraModel& camera, const std::vector<AxisView>& views,
                                    const AxisCalibrationOptions& options = {});

// The mount angles of a rotor_T_camera under the yaw-0 convention: rotor_R_camera =
// Rz(yaw) * L * Rx(-tilt) * Rz(roll), L the level camera looking along rotor x.
struct MountAngles {
  double yaw_rad = 0.0, tilt_rad = 0.0, roll_rad = 0.0;
};
MountAngles mountAngles(const Eigen::Matrix3d& rotor_R_camera);
Eigen::Matrix3d mountRotation(double tilt_rad, double roll_rad);

}  // namespace scanner
