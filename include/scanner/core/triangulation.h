// Triangulation: the camera ray of each sub-pixel line centre, through the port model when the
// calibration has one, intersected with the plane of the laser that made the line (docs/design.md,
// "Geometry"). ROS-free.
#pragma once

#include <cstdint>
#include <vector>

#include "scanner/core/calibration.h"
#include "scanner/core/scan_cloud.h"

namespace scanner {

struct TriangulationOptions {
  double min_range_m = 0.2;  // nearer points (distance from the camera centre) are rejected
  double max_range_m = 6.0;  // farther ones too
  // Rays within this angle of the laser plane are rejected: there a pixel error becomes a huge
  // range error (it grows as 1 / sin of the angle). The angle falls with range as
  // asin(|d| / range), |d| the camera's distance from the sheet (about 0.35 m for the reference
  // unit): 2 degrees keeps points out to about 10 m, 5 degrees would stop at about 4 m.
  double min_ray_plane_angle_deg = 2.0;
  // quality = (1 - exp(-strength / strength_scale)) / (1 + (excess width / width_scale)^2),
  // where excess width = max(0, width - max_sharp_width_px): 0..1, high for bright, sharp lines.
  double strength_scale = 10.0;      // 8-bit grey levels / px^2
  double max_sharp_width_px = 2.0;   // line sigma up to which a line counts as sharp
  double width_scale_px = 2.0;
};

// Why centres were not turned into points, counted per call.
struct TriangulationStats {
  uint64_t centres = 0;         // centres offered
  uint64_t points = 0;          // points made
  uint64_t behind = 0;          // the plane meets the ray behind the camera, or not at all
  uint64_t out_of_range = 0;    // nearer than min_range_m or farther than max_range_m
  uint64_t grazing = 0;         // ray within min_ray_plane_angle_deg of the plane
  uint64_t outside_image = 0;   // centre outside the calibrated image
  TriangulationStats& operator+=(const TriangulationStats& o);
};

// One line centre as the triangulator needs it.
struct LineCentre {
  float u = 0, v = 0;       // pixels, OpenCV convention
  float strength = 0;       // 8-bit grey levels / px^2
  float width = 0;          // line sigma, px
};

class Triangulator {
 public:
  // Throws std::invalid_argument for impossible options.
  Triangulator(const Calibration& calibration, const TriangulationOptions& options);

  // Points in camera_optical from the centres that laser `laser_id` made in one frame, whose
  // exposure's middle is time_s; appended to *out. Throws std::invalid_argument when the
  // calibration has no laser `laser_id` (a line of unknown laser, -1, is the caller's to drop).
  TriangulationStats triangulate(int laser_id, const std::vector<LineCentre>& centres,
                                 double time_s, std::vector<ScanPoint>* out) const;

  // The 0..1 confidence of a centre (see TriangulationOptions).
  float quality(float strength, float width) const;

  const Calibration& calibration() const { return calibration_; }
  const TriangulationOptions& options() const { return options_; }

 private:
  Calibration calibration_;
  CameraModel camera_;
  TriangulationOptions options_;
  double min_sin_angle_;
};

}  // namespace scanner
