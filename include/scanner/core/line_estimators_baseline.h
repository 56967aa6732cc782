// The per-row laser-line estimators that most open-source laser scanners use: the centre of mass
// and the three-point parabola around each row's (or column's) brightest pixel. Kept beside
// Steger's detector (line_extraction.h) as a user's simpler choice and as the benchmark's
// comparison (issue 3). ROS-free.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/line_extraction.h"

namespace scanner {

// kRows: one centre per image row, searched along u (for lines nearer vertical than 45 degrees);
// kColumns: one per column, searched along v.
enum class ScanAxis { kRows, kColumns };

struct PeakEstimatorOptions {
  ScanAxis axis = ScanAxis::kRows;
  // A row gives a centre only when its brightest pixel reaches this, signal units (8-bit grey
  // levels for laserSignal()).
  double min_peak = 25.0;
  // Centre of mass only: the weights are (signal - threshold), clipped at 0, so that background
  // and the window's edges do not pull the centre; signal units.
  double threshold = 0.0;
  // Centre of mass only: pixels either side of the brightest one that are weighed, >= 1.
  int half_window = 5;
};

// Centre of mass of (signal - threshold)+ over +-half_window pixels around each row's (column's)
// brightest pixel. signal: CV_32FC1. Points carry strength = the peak value, width = the weights'
// standard deviation (px), normal = the scan direction. Throws std::invalid_argument for another
// type or half_window < 1.
std::vector<LinePoint> centreOfMassPeaks(const cv::Mat& signal,
                                         const PeakEstimatorOptions& options);

// Vertex of the parabola through each row's (column's) brightest pixel and its two neighbours;
// rows whose brightest pixel lies on the border give none. strength = the peak value, width = 0,
// normal = the scan direction. Throws std::invalid_argument for a signal not CV_32FC1.
std::vector<LinePoint> parabolaPeaks(const cv::Mat& signal, const PeakEstimatorOptions& options);

// The grey centroid as most open-source scanners compute it, straight from the camera's image:
// the image to 8-bit grey (cv::cvtColor for bgr8; mono8 as it is), then per row (column) the
// centre of mass of (grey - threshold)+ over +-half_window pixels around the brightest pixel,
// when that reaches min_peak. In integers over the 8-bit image, the cheapest such estimator: the
// speed baseline of bench_extraction (issue 20). strength = the peak grey level, width = 0,
// normal = the scan direction. Throws std::invalid_argument for an image neither CV_8UC3 nor
// CV_8UC1, or half_window < 1.
std::vector<LinePoint> greyCentroidPeaks(const cv::Mat& image, const PeakEstimatorOptions& options);

}  // namespace scanner
