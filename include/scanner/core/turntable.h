// A turntable scan with a fixed camera and laser: the turntable's axis in the camera frame, each
// photo's turntable angle, every photo's laser points placed in the turntable's frame, and how well
// the photos agree where they see the same surface. ROS-free.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/camera_model.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/triangulation.h"
#include "scanner/core/types.h"

namespace scanner {

// The turntable's frame, given in camera_optical: origin on the axis at the centre of the
// turntable's top, z along the axis pointing out of the top (the side the object stands on), x and
// y across it. It is fixed to the turntable, and coincides with where the turntable was at angle 0.
struct TurntableAxis {
  Point3 point_m = Point3::Zero();                                  // camera_optical, metres
  Vector3 direction = Vector3::UnitZ();                             // unit, camera_optical
  Eigen::Matrix3d camera_R_turntable = Eigen::Matrix3d::Identity();  // columns x, y, z=direction
};

// Parses a turntable axis YAML: `axis_point_mm: [x, y, z]` (camera_optical, mm) and
// `axis_direction: [x, y, z]` (within 1 % of unit length; normalised), optionally
// `board_rotation_image001_to_camera` (3 rows of 3: a board lying on the top; its first column
// fixes the frame's x, its third must be axis_direction within 1 degree; orthonormalised).
// Without it x is a direction across the axis chosen from the camera's x. `source` names the file
// in errors. Throws ConfigError naming the key and the fix (missing, unknown, malformed key).
TurntableAxis parseTurntableAxis(const std::string& yaml_text, const std::string& source);
// Loads and parses a turntable axis file; a missing file is a ConfigError naming it.
TurntableAxis loadTurntableAxis(const std::string& path);

// The axis moved for a sensitivity check: its point shifted by shift_m (camera_optical, metres)
// and the whole frame turned about that point by the rotation vector tilt_rad (camera_optical).
TurntableAxis perturbedAxis(const TurntableAxis& axis, const Vector3& shift_m,
                            const Vector3& tilt_rad);

// One row of a turntable angles CSV.
struct TurntableAngle {
  std::string image;  // the photo's file name, without folders
  double angle_rad = 0.0;
};
// Parses CSV text whose header names the columns `image` and `angle_rad` (others are ignored).
// Throws ConfigError naming `source`, the line and the column for a missing column, a bad number
// or an image named twice.
std::vector<TurntableAngle> parseTurntableAngles(const std::string& csv_text,
                                                 const std::string& source);
std::vector<TurntableAngle> loadTurntableAngles(const std::string& path);
// The angle of the photo whose file name (folders dropped) is `image`. Throws ConfigError when the
// table has no row for it.
double turntableAngleOf(const std::vector<TurntableAngle>& angles, const std::string& image);

// turntable_T_camera for a photo taken after the turntable turned by angle_rad about
// axis.direction (right-handed) from angle 0: it maps that photo's camera_optical points
// (metres) into the turntable frame (metres).
Rigid3 turntableTCamera(const TurntableAxis& axis, double angle_rad);

// Where points are kept, in the turntable frame: a cylinder about the axis standing on the top.
struct TurntableVolume {
  double max_radius_m = 0.0;  // from the axis
  double min_height_m = 0.0;  // along the axis, above the frame's origin
  double max_height_m = 0.0;
  bool contains(const Point3& p_turntable) const;
};

// The laser points of one photo, before placing.
struct TurntableView {
  std::string source;              // the photo, for reports
  double angle_rad = 0.0;          // the turntable angle as the angles file gives it
  std::vector<Pixel> centres;      // every laser line centre the extractor found
  std::vector<ScanPoint> points;   // camera_optical, metres
  std::vector<Pixel> pixels;       // the line centre of each point
  TriangulationStats stats;        // of the triangulation that made them
};

// Extracts the laser line centres of one photo (`encoding` as LineExtractor::extract takes it) and
// triangulates them with laser `laser_id`'s plane; point time is `time`. Throws as
// LineExtractor::extract and Triangulator::triangulate do.
TurntableView turntableViewFromImage(const cv::Mat& image, const std::string& encoding,
                                     const LineExtractor& extractor,
                                     const Triangulator& triangulator, int laser_id, double time);

// The height of the turntable's top as the laser sees it, metres along the axis above
// axis.point_m: the densest 1 mm layer of the views' points (camera_optical) within search_m of
// the axis point's height and max_radius_m of the axis, refined to the median height of the
// points within 2 mm of that layer. nullopt when that layer holds fewer than min_points (the laser
// does not reach the top there). An object whose flat base lies within search_m could be taken
// for the top: the callers report the value.
std::optional<double> laserTopHeight(const TurntableAxis& axis,
                                     const std::vector<TurntableView>& views, double max_radius_m,
                                     double search_m = 0.02, size_t min_points = 100);

// The axis with its point moved along its camera ray (the ray from the camera centre through it)
// onto the plane across the axis at top_height_m above it: where the axis file's board pose
// would lie had it been measured at the scale of the calibration that triangulated the top (a
// pose estimated with other intrinsics or a board printed at another size differs from ours by
// such a scale). The direction and the frame's orientation are kept. Throws
// std::invalid_argument when the camera ray runs across the axis (no scale fixes the height).
TurntableAxis axisOntoTop(const TurntableAxis& axis, double top_height_m);

// How well two photos of the turntable's textured top agree when mapped onto each other through
// the top (the plane across the axis at top_height_m) turned by the photos' angles times
// angle_sign: the normalised cross-correlation of grey levels over the pixels of photo a (every
// step_px-th row and column) whose top point lies between min_radius_m and max_radius_m from the
// axis and that land inside photo b. About 1 when the axis, angles and sign are right, about 0
// for a wrong turn. Independent of the laser, and of the scale (scaling the axis point about the
// camera centre maps the same pixels).
struct TextureAgreement {
  double ncc = 0.0;
  size_t pixels = 0;
};
// grey_a, grey_b: 8-bit grey photos of the camera's size. Throws std::invalid_argument otherwise.
TextureAgreement topTextureAgreement(const CameraModel& camera, const TurntableAxis& axis,
                                     double top_height_m, const cv::Mat& grey_a, double angle_a_rad,
                                     const cv::Mat& grey_b, double angle_b_rad, double angle_sign,
                                     double min_radius_m, double max_radius_m, int step_px = 2);

// Every view's points inside `volume`, moved into the turntable frame by the view's angle times
// angle_sign (+1: the angles file's angle turns the turntable about axis.direction, -1: the other
// way). *view_of_point (when given) receives the index of each point's view.
std::vector<ScanPoint> placeTurntableViews(const TurntableAxis& axis,
                                           const std::vector<TurntableView>& views,
                                           double angle_sign, const TurntableVolume& volume,
                                           std::vector<int>* view_of_point = nullptr);

struct ViewAgreementOptions {
  double radius_m = 0.005;  // neighbours of other views are searched within this distance
  int min_neighbours = 8;   // fewer: the point is not evaluated
  // The neighbours must come from this many other views and spread across at least this
  // fraction of radius_m in their plane (the standard deviation along their second axis), so that
  // one other view's line alone, a curve, does not stand for a surface.
  int min_other_views = 2;
  double min_spread_fraction = 0.1;
  // Measure in the turntable's unrolled cylindrical coordinates (the points in the turntable
  // frame, z the axis): a neighbour q of a point p at radius r_p becomes (r_p * (phi_q - phi_p),
  // z_q, r_q). A surface of revolution is flat across the views there, so the plane through the
  // views on either side of p has no bias from their spacing s (in Cartesian coordinates it
  // passes s^2 / 2R inside a surface of curvature radius R). Points within 2 radius_m of the axis
  // are not evaluated.
  bool unroll_about_axis = false;
  // Fit a parabola along the plane's in-plane direction farthest from the turntable's rotation
  // (along the views' lines: the profile's curvature) instead of a plane; needs unroll_about_axis.
  bool fit_profile_curvature = false;
};

// How far each view's points lie from the surface that the other views' points form: for every
// point, the distance to the plane fitted (PCA) to the other views' points within radius_m.
struct ViewAgreement {
  size_t points = 0;     // points offered
  size_t evaluated = 0;  // points with enough neighbours of other views
  double median_m = 0.0, rms_m = 0.0, p95_m = 0.0;  // of the evaluated points' distances
};
// *distances_m (when given) receives each point's distance, NaN where not evaluated. Throws
// std::invalid_argument when points and views differ in size or an option is impossible.
ViewAgreement viewAgreement(const std::vector<ScanPoint>& points, const std::vector<int>& views,
                            const ViewAgreementOptions& options = {},
                            std::vector<float>* distances_m = nullptr);

// The size of the object in a turntable-frame cloud.
struct TurntableObjectSize {
  double height_m = 0.0;      // highest point above the frame's origin (99.9th percentile of z)
  double max_width_m = 0.0;   // widest extent across the axis of any 5 mm high slice (handles in)
  double max_width_at_m = 0.0;  // the height of that slice's middle
  // The largest of the slices' narrowest extents: the body's diameter, handles and spouts out.
  double body_width_m = 0.0;
  double body_width_at_m = 0.0;
};
// Widths are each slice's extent (0.5th to 99.5th percentile) along 90 directions, 2 degrees
// apart, over slices with at least 50 points; zero sizes for an empty cloud.
TurntableObjectSize turntableObjectSize(const std::vector<ScanPoint>& points_turntable);

}  // namespace scanner
