// What a set of calibration views covers, as the ROS camera_calibration tool shows it: where the
// target lies in the image (x, y), how big it is (size) and how tilted (skew); whether a new view
// adds to that; and the debug image that shows it live. ROS-free.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/calibration_target.h"

namespace scanner {

// One view's place in the four measures, each 0..1: x and y the centre of the target's outline
// over the image's width and height; size the square root of the outline's area over the image's;
// skew 0 for a face-on target, rising to 1 as the outline's corner angle departs 45 degrees from
// a right angle.
struct ViewMeasures {
  std::array<double, 4> values{};  // x, y, size, skew
  std::vector<cv::Point2f> outline;  // the target's outline in the image, pixels
};

// The measures of a detection (planar boards: the outline of the whole board mapped through the
// board's homography; other targets: the convex hull of the corners). Empty outline when the
// detection has fewer than 4 corners.
ViewMeasures viewMeasures(const CalibrationTarget& target, const TargetDetection& detection,
                          int width, int height);

class CoverageTracker {
 public:
  // A view adds coverage when its measures lie at least min_distance (in the 4D space of the
  // measures, L1 as camera_calibration does) from every view kept so far.
  explicit CoverageTracker(double min_distance = 0.2) : min_distance_(min_distance) {}

  bool addsCoverage(const ViewMeasures& view) const;
  void add(const ViewMeasures& view) { kept_.push_back(view.values); }
  size_t views() const { return kept_.size(); }
  // Per measure, the covered span over the span a good calibration needs (x 0.7, y 0.7, size 0.4,
  // skew 0.5), capped at 1.
  std::array<double, 4> progress() const;

 private:
  double min_distance_;
  std::vector<std::array<double, 4>> kept_;
};

// Draws the detection (corners, outline), the coverage bars and a status line (the last
// rejection or capture) onto a BGR copy of the image, which it returns.
cv::Mat calibrationOverlay(const cv::Mat& image8, const TargetDetection& detection,
                           const ViewMeasures& measures, const CoverageTracker& coverage,
                           const std::string& status);

}  // namespace scanner
