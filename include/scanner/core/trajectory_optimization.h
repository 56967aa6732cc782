// Correcting a mobile scan's path from the overlap of its own lines (docs/design.md, "Mobile
// mapping"). Each laser's profiles cross the other laser's earlier ones, so the two see the same
// surface at different times; where the navigation erred, the two disagree. The path is solved
// for with Ceres:
//
//   - the navigation's error model, as the simulator's and a DVL-aided INS's: a heading bias b
//     (turning both the attitude and the dead-reckoned displacement about the start), a
//     velocity scale error s and, when asked, a time offset dt between camera and navigation,
//     one each for the scan; and, continuous in time, knots every
//     knot_spacing_s of a small attitude correction rho (in the vehicle's frame) and a position
//     correction w (in the world's), interpolated linearly between knots. The corrected vehicle:
//       R(t) = Rz(-b) R_nav(t) Exp(rho(t)),
//       x(t) = x_nav(t0) + Rz(-b) (x_nav(t) - x_nav(t0)) / (1 + s) + w(t);
//   - the mount's rotation (vehicle_T_base = nominal * Exp(theta)), as three parameters;
//   - point-to-plane residuals: a point meets the surface its neighbours measured at least
//     min_separation_s earlier or later (the other laser, or the same one at another time), the
//     plane fitted to those neighbours (gated by their spread and flatness), under a Cauchy loss;
//     correspondences are found in a grid of the points as currently placed, and found again at
//     each radius of radius_schedule_m;
//   - the navigation as a prior with its stated uncertainty: b, s, dt, rho and w at the start,
//     and the random walks between knots of rho (roll and pitch, and heading, each its own) and
//     of w; the mount's nominal angles within mount_sigma.
//
// Where the overlap does not observe a direction (a wall seen alone says nothing about motion
// along it; a straight path at a constant attitude nothing about the mount's roll about it), the
// prior holds it: the report says so per stretch, from the problem's curvature (the posterior
// against the prior's uncertainty). ROS-free.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "scanner/core/scan_accumulator.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/types.h"

namespace scanner {

// What a mobile scan saved: its cloud (world frame, each point's time and laser id), its frames
// file and its trajectory (the base's pose of each frame as placed), and the mount it was
// placed with.
struct MobileScan {
  std::vector<ScanPoint> points;
  std::vector<PlacedFrame> frames;
  std::vector<PathPose> path;
  Rigid3 vehicle_T_base = Rigid3::Identity();
};

struct TrajectoryOptimizationOptions {
  double knot_spacing_s = 0.2;
  // The navigation's stated uncertainty.
  double heading_bias_sigma_deg = 1.0;
  double scale_error_sigma = 0.05;
  // The time offset between camera and navigation (the navigation's pose stamped t + dt is the
  // one of the camera's t), estimated when asked: at a constant speed and heading it is a shift
  // along the path that the overlap cannot see; turns observe it.
  bool estimate_time_offset = false;
  double time_offset_sigma_s = 0.05;
  double attitude_sigma_deg = 0.02;            // rho at the start
  double attitude_walk_deg_per_sqrt_s = 0.02;  // rho's random walk about x and y (roll, pitch)
  double heading_walk_deg_per_sqrt_s = 0.02;   // and about z (yaw)
  double position_sigma_m = 0.001;             // w at the start
  double position_walk_m_per_sqrt_s = 0.001;   // w's random walk
  double mount_sigma_deg = 3.0;                // the mount's angles about the nominal ones
  bool estimate_mount = true;
  // The overlap.
  double point_sigma_m = 0.001;     // a point's noise along the surface's normal
  double robust_sigmas = 3.0;       // the Cauchy loss's scale, in point_sigma_m
  double min_separation_s = 0.5;    // a point meets surfaces measured this much earlier or later
  // Each re-association moves the estimates on: on the 8 m reference tow the shape's error went
  // from 9.1 mm after five rounds to 3.6 mm after twelve (README, "Mobile mapping").
  std::vector<double> radius_schedule_m = {0.05,  0.03,  0.02,  0.015, 0.015, 0.015,
                                           0.015, 0.015, 0.015, 0.015, 0.012, 0.012};
  int query_stride = 25;            // every n-th point of a frame is matched
  int target_stride = 3;            // every n-th point makes the surfaces
  int min_neighbours = 8;
  double max_flatness = 0.05;       // smallest / middle eigenvalue of the neighbours' scatter
  double min_spread = 0.05;         // middle / largest: not one line
  int max_iterations = 25;          // Ceres iterations per radius
  double stretch_m = 1.0;           // the report's stretches of path
  int threads = 2;
};

// Throws std::invalid_argument naming the option.
void validate(const TrajectoryOptimizationOptions& options);

// Observed: the overlap made the posterior uncertainty less than half the prior's.
struct Observability {
  double prior_sigma = 0.0;
  double posterior_sigma = 0.0;
  bool observed() const { return posterior_sigma < 0.5 * prior_sigma; }
};

struct StretchReport {
  double from_s = 0.0, to_s = 0.0;  // scan time
  double from_m = 0.0, to_m = 0.0;  // path length from the start
  size_t pairs = 0;                 // residuals of points in it (final association)
  Observability position[3];        // w in the world's x, y, z, metres (the worst knot)
  Observability attitude[3];        // rho about the vehicle's x, y, z, degrees (the worst knot)
};

struct TrajectoryOptimizationResult {
  std::vector<PathPose> path;       // the corrected base pose of each frame
  std::vector<ScanPoint> points;    // the corrected cloud
  std::vector<PlacedFrame> frames;  // its frames file
  Rigid3 vehicle_T_base = Rigid3::Identity();  // the estimated mount
  Vector3 mount_correction_rpy_deg = Vector3::Zero();  // estimated = nominal * R(this)
  Observability mount[3];                              // degrees
  double heading_bias_deg = 0.0;
  double scale_error = 0.0;
  bool time_offset_estimated = false;
  double time_offset_s = 0.0;       // estimate_time_offset: the estimate; else 0
  Observability heading_bias, scale, time_offset;
  size_t knots = 0;
  size_t pairs = 0;                 // residuals of the final association
  double initial_rms_mm = 0.0;      // of those residuals' distances, before and after
  double final_rms_mm = 0.0;
  std::vector<StretchReport> stretches;
  std::vector<std::string> log;     // one line per association and solve
};

// Throws std::invalid_argument when the scan is empty, its path does not hold one pose per frame
// time, or a point's time matches no frame.
TrajectoryOptimizationResult optimizeTrajectory(const MobileScan& scan,
                                                const TrajectoryOptimizationOptions& options);

std::string toJson(const TrajectoryOptimizationResult& result);
std::string toText(const TrajectoryOptimizationResult& result);

// Position and attitude errors of a path against the truth, matched by time (within 0.1 ms).
struct PathError {
  size_t poses = 0;
  double position_rms_m = 0.0, position_max_m = 0.0;
  double attitude_rms_deg = 0.0, attitude_max_deg = 0.0;
};
// Throws std::invalid_argument when a pose has no true pose at its time. aligned: after the
// rigid transform that fits the path's positions best onto the truth's (alignPath).
PathError pathError(const std::vector<PathPose>& path, const std::vector<PathPose>& truth,
                    bool aligned = false);

// The rigid transform truth_T_path fitting the path's poses onto the true ones of the same times
// (least squares over each pose's origin and the points 1 m along its axes, Umeyama): what the
// overlap cannot see (where the scan stands and how it is turned as a whole) taken out, so that
// what is left is the path's shape. Throws as pathError.
Rigid3 alignPath(const std::vector<PathPose>& path, const std::vector<PathPose>& truth);

}  // namespace scanner
