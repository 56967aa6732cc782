#include "scanner/core/line_estimators_baseline.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace scanner {
namespace {

void checkSignal(const cv::Mat& signal) {
  if (signal.type() != CV_32FC1) {
    throw std::invalid_argument("peak estimators need a CV_32FC1 signal (see laserSignal())");
  }
}

// Rows are scanned as they are; columns by scanning the transpose, so one loop serves both.
cv::Mat scanned(const cv::Mat& signal, ScanAxis axis) {
  if (axis == ScanAxis::kRows) return signal;
  cv::Mat t;
  cv::transpose(signal, t);
  return t;
}

// A centre found at position x of scan line y, back in image coordinates.
LinePoint makePoint(double x, int y, float peak, float width, ScanAxis axis) {
  LinePoint p;
  const bool rows = axis == ScanAxis::kRows;
  p.u = static_cast<float>(rows ? x : y);
  p.v = static_cast<float>(rows ? y : x);
  p.strength = peak;
  p.width = width;
  p.normal_u = rows ? 1.0f : 0.0f;
  p.normal_v = rows ? 0.0f : 1.0f;
  return p;
}

// Index of the first brightest pixel of a scan line.
int brightest(const float* line, int n) {
  int best = 0;
  for (int x = 1; x < n; ++x) {
    if (line[x] > line[best]) best = x;
  }
  return best;
}

}  // namespace

std::vector<LinePoint> centreOfMassPeaks(const cv::Mat& signal,
                                         const PeakEstimatorOptions& options) {
  checkSignal(signal);
  if (options.half_window < 1) {
    throw std::invalid_argument("centre of mass half_window must be >= 1");
  }
  const cv::Mat s = scanned(signal, options.axis);
  std::vector<LinePoint> points;
  for (int y = 0; y < s.rows; ++y) {
    const float* line = s.ptr<float>(y);
    const int peak = brightest(line, s.cols);
    if (line[peak] < options.min_peak) continue;
    double sum = 0, moment = 0, moment2 = 0;
    for (int x = std::max(0, peak - options.half_window);
         x <= std::min(s.cols - 1, peak + options.half_window); ++x) {
      const double w = line[x] - options.threshold;
      if (w <= 0) continue;
      sum += w;
      moment += w * x;
      moment2 += w * x * x;
    }
    if (!(sum > 0)) continue;
    const double centre = moment / sum;
    const double spread = std::sqrt(std::max(0.0, moment2 / sum - centre * centre));
    points.push_back(makePoint(centre, y, line[peak], static_cast<float>(spread), options.axis));
  }
  return points;
}

std::vector<LinePoint> parabolaPeaks(const cv::Mat& signal, const PeakEstimatorOptions& options) {
  checkSignal(signal);
  const cv::Mat s = scanned(signal, options.axis);
  std::vector<LinePoint> points;
  for (int y = 0; y < s.rows; ++y) {
    const float* line = s.ptr<float>(y);
    const int peak = brightest(line, s.cols);
    if (line[peak] < options.min_peak || peak == 0 || peak == s.cols - 1) continue;
    const double a = line[peak - 1], b = line[peak], c = line[peak + 1];
    const double curvature = a - 2 * b + c;
    // A flat top (equal neighbours): the brightest pixel is the best the three points say.
    const double offset = curvature < 0 ? 0.5 * (a - c) / curvature : 0.0;
    points.push_back(makePoint(peak + offset, y, line[peak], 0.0f, options.axis));
  }
  return points;
}

std::vector<LinePoint> greyCentroidPeaks(const cv::Mat& image,
                                         const PeakEstimatorOptions& options) {
  if (image.type() != CV_8UC3 && image.type() != CV_8UC1) {
    throw std::invalid_argument("the grey centroid needs a bgr8 or mono8 image (CV_8UC3, CV_8UC1)");
  }
  if (options.half_window < 1) throw std::invalid_argument("grey centroid half_window must be >= 1");
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  grey = scanned(grey, options.axis);
  const int min_peak = static_cast<int>(std::ceil(options.min_peak));
  const int threshold = static_cast<int>(options.threshold);
  std::vector<LinePoint> points;
  for (int y = 0; y < grey.rows; ++y) {
    const uint8_t* line = grey.ptr<uint8_t>(y);
    // The brightest level by a reduction the compiler vectorises, then its first pixel.
    uint8_t top = 0;
    for (int x = 0; x < grey.cols; ++x) top = std::max(top, line[x]);
    if (top < min_peak) continue;
    const int peak = static_cast<int>(std::find(line, line + grey.cols, top) - line);
    int sum = 0, moment = 0;
    for (int x = std::max(0, peak - options.half_window);
         x <= std::min(grey.cols - 1, peak + options.half_window); ++x) {
      const int w = line[x] - threshold;
      if (w <= 0) continue;
      sum += w;
      moment += w * x;
    }
    if (sum <= 0) continue;
    points.push_back(makePoint(static_cast<double>(moment) / sum, y, line[peak], 0.0f,
                               options.axis));
  }
  return points;
}

}  // namespace scanner
