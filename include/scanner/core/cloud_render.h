// Pictures of a point cloud for a person to look at: points projected orthographically onto an
// image plane, the nearest one winning each pixel. ROS-free, no GUI.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/scan_cloud.h"
#include "scanner/core/types.h"

namespace scanner {

struct OrthoViewOptions {
  Vector3 right = Vector3::UnitX();  // the image's u axis, in the cloud's frame (unit)
  Vector3 up = Vector3::UnitZ();     // the image's -v axis, unit and perpendicular to right;
                                     // the viewer looks along -(right x up)
  double px_per_m = 2000.0;          // scale: 2000 px/m is 0.5 mm a pixel
  int margin_px = 20;
  int point_radius_px = 1;           // each point is a square of 2r+1 pixels
  cv::Vec3b background{255, 255, 255};  // BGR
};

// An 8-bit BGR image of the points (metres) coloured by `colours` (BGR, one per point), just large
// enough for them with the margin around; points nearer the viewer hide the ones behind. Throws
// std::invalid_argument when the sizes differ, the axes are not unit and perpendicular, or the
// image would exceed 8000 px on a side (lower px_per_m).
cv::Mat renderOrthographic(const std::vector<ScanPoint>& points,
                           const std::vector<cv::Vec3b>& colours, const OrthoViewOptions& options);

// A BGR colour of a fully saturated hue for t in [0, 1] (0 red, 1/3 green, 2/3 blue, 1 red
// again): for colouring by view or angle. t is wrapped into [0, 1).
cv::Vec3b hueColour(double t);

// A BGR colour from dark blue (0) through green to yellow (1), for colouring by height; t is
// clamped to [0, 1].
cv::Vec3b rampColour(double t);

}  // namespace scanner
