#include "scanner/core/calibration_coverage.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace scanner {
namespace {

// The span of each measure a good calibration covers (camera_calibration's goals).
constexpr std::array<double, 4> kGoodSpan = {0.7, 0.7, 0.4, 0.5};

double cornerAngleSkew(const std::vector<cv::Point2f>& quad) {
  if (quad.size() < 3) return 0.0;
  const cv::Point2f a = quad[1] - quad[0], b = quad[quad.size() - 1] - quad[0];
  const double cos_angle = a.dot(b) / (std::hypot(a.x, a.y) * std::hypot(b.x, b.y) + 1e-12);
  const double angle = std::acos(std::clamp(cos_angle, -1.0, 1.0));
  return std::min(1.0, 2.0 * std::abs(M_PI / 2 - angle));
}

}  // namespace

ViewMeasures viewMeasures(const CalibrationTarget& target, const TargetDetection& detection,
                          int width, int height) {
  ViewMeasures m;
  if (detection.size() < 4 || width <= 0 || height <= 0) return m;
  // A flat target seen on one board: its whole outline through the homography.
  bool one_board = !target.boards.empty();
  for (int b : detection.boards) one_board = one_board && b == detection.boards[0];
  if (one_board) {
    const TargetBoard& board = target.boards[detection.boards[0]];
    std::vector<cv::Point2f> plane, image;
    for (size_t i = 0; i < detection.size(); ++i) {
      const Point3 local = board.target_T_board.inverse() * detection.points[i];
      plane.emplace_back(local.x(), local.y());
      image.emplace_back(detection.pixels[i].x(), detection.pixels[i].y());
    }
    const cv::Mat h = cv::findHomography(plane, image, 0);
    if (!h.empty()) {
      double w, hgt;
      if (board.pattern == TargetBoard::Pattern::kCheckerboard) {
        w = (board.cols - 1) * board.col_spacing_m;
        hgt = (board.rows - 1) * board.row_spacing_m;
      } else {
        const double pitch = board.tag_size_m * (1 + board.tag_spacing);
        w = (board.cols - 1) * pitch + board.tag_size_m;
        hgt = (board.rows - 1) * pitch + board.tag_size_m;
      }
      const std::vector<cv::Point2f> corners = {{0, 0}, {float(w), 0}, {float(w), float(hgt)},
                                                {0, float(hgt)}};
      cv::perspectiveTransform(corners, m.outline, h);
    }
  }
  if (m.outline.empty()) {
    std::vector<cv::Point2f> pixels;
    for (const Pixel& p : detection.pixels) pixels.emplace_back(p.x(), p.y());
    cv::convexHull(pixels, m.outline);
  }
  cv::Point2f centre(0, 0);
  for (const cv::Point2f& p : m.outline) centre += p;
  centre *= 1.0f / m.outline.size();
  const double area = std::abs(cv::contourArea(m.outline));
  m.values[0] = std::clamp(centre.x / width, 0.0f, 1.0f);
  m.values[1] = std::clamp(centre.y / height, 0.0f, 1.0f);
  m.values[2] = std::min(1.0, std::sqrt(area / (double(width) * height)));
  m.values[3] = m.outline.size() == 4 ? cornerAngleSkew(m.outline) : 0.0;
  return m;
}

bool CoverageTracker::addsCoverage(const ViewMeasures& view) const {
  if (view.outline.empty()) return false;
  for (const auto& kept : kept_) {
    double distance = 0.0;
    for (int i = 0; i < 4; ++i) distance += std::abs(kept[i] - view.values[i]);
    if (distance < min_distance_) return false;
  }
  return true;
}

std::array<double, 4> CoverageTracker::progress() const {
  std::array<double, 4> out{};
  if (kept_.empty()) return out;
  for (int i = 0; i < 4; ++i) {
    double lo = 1.0, hi = 0.0;
    for (const auto& k : kept_) {
      lo = std::min(lo, k[i]);
      hi = std::max(hi, k[i]);
    }
    out[i] = std::min(1.0, (hi - lo) / kGoodSpan[i]);
  }
  return out;
}

cv::Mat calibrationOverlay(const cv::Mat& image8, const TargetDetection& detection,
                           const ViewMeasures& measures, const CoverageTracker& coverage,
                           const std::string& status) {
  cv::Mat out;
  if (image8.channels() == 1) {
    cv::cvtColor(image8, out, cv::COLOR_GRAY2BGR);
  } else {
    out = image8.clone();
  }
  const double scale = std::max(1.0, out.cols / 960.0);
  const int thick = std::max(1, static_cast<int>(std::lround(2 * scale)));
  if (measures.outline.size() >= 3) {
    std::vector<cv::Point> poly;
    for (const cv::Point2f& p : measures.outline) poly.emplace_back(std::lround(p.x), std::lround(p.y));
    cv::polylines(out, poly, true, cv::Scalar(0, 220, 255), thick, cv::LINE_AA);
  }
  for (const Pixel& p : detection.pixels) {
    cv::circle(out, cv::Point(std::lround(p.x()), std::lround(p.y())),
               static_cast<int>(4 * scale), cv::Scalar(0, 255, 0), thick, cv::LINE_AA);
  }
  // The coverage bars, as camera_calibration draws them.
  const char* names[4] = {"X", "Y", "Size", "Skew"};
  const std::array<double, 4> progress = coverage.progress();
  const int x0 = static_cast<int>(10 * scale), bar_w = static_cast<int>(160 * scale);
  const int bar_h = static_cast<int>(16 * scale);
  for (int i = 0; i < 4; ++i) {
    const int y = static_cast<int>((14 + 26 * i) * scale);
    cv::rectangle(out, cv::Rect(x0 + static_cast<int>(50 * scale), y, bar_w, bar_h),
                  cv::Scalar(60, 60, 60), cv::FILLED);
    const cv::Scalar colour = progress[i] >= 1.0 ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 140, 255);
    cv::rectangle(out,
                  cv::Rect(x0 + static_cast<int>(50 * scale), y,
                           static_cast<int>(bar_w * progress[i]), bar_h),
                  colour, cv::FILLED);
    cv::putText(out, names[i], cv::Point(x0, y + bar_h - 2), cv::FONT_HERSHEY_SIMPLEX,
                0.5 * scale, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  }
  const std::string line = std::to_string(coverage.views()) + " views kept. " + status;
  cv::putText(out, line, cv::Point(x0, static_cast<int>(out.rows - 12 * scale)),
              cv::FONT_HERSHEY_SIMPLEX, 0.55 * scale, cv::Scalar(255, 255, 255), thick,
              cv::LINE_AA);
  return out;
}

}  // namespace scanner
