#include "scanner/core/cloud_render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace scanner {

cv::Mat renderOrthographic(const std::vector<ScanPoint>& points,
                           const std::vector<cv::Vec3b>& colours, const OrthoViewOptions& options) {
  if (points.size() != colours.size()) {
    throw std::invalid_argument("renderOrthographic: " + std::to_string(points.size()) +
                                " points but " + std::to_string(colours.size()) + " colours");
  }
  const Vector3& right = options.right;
  const Vector3& up = options.up;
  if (std::abs(right.norm() - 1) > 1e-6 || std::abs(up.norm() - 1) > 1e-6 ||
      std::abs(right.dot(up)) > 1e-6) {
    throw std::invalid_argument("renderOrthographic: right and up must be unit and perpendicular");
  }
  if (!(options.px_per_m > 0) || options.margin_px < 0 || options.point_radius_px < 0) {
    throw std::invalid_argument(
        "renderOrthographic: px_per_m must be > 0, margin_px and point_radius_px >= 0");
  }
  const Vector3 toward_viewer = right.cross(up);
  double u_min = std::numeric_limits<double>::infinity(), u_max = -u_min;
  double v_min = u_min, v_max = -u_min;
  for (const ScanPoint& p : points) {
    const Point3 q(p.x, p.y, p.z);
    u_min = std::min(u_min, q.dot(right));
    u_max = std::max(u_max, q.dot(right));
    v_min = std::min(v_min, q.dot(up));
    v_max = std::max(v_max, q.dot(up));
  }
  if (points.empty()) u_min = u_max = v_min = v_max = 0;
  const double s = options.px_per_m;
  const int m = options.margin_px;
  // Rounded as the points are, so that the extreme ones land inside.
  const double width = std::round((u_max - u_min) * s) + 2 * m + 1;
  const double height = std::round((v_max - v_min) * s) + 2 * m + 1;
  if (width > 8000 || height > 8000) {
    throw std::invalid_argument("renderOrthographic: the image would be " +
                                std::to_string(static_cast<int>(width)) + "x" +
                                std::to_string(static_cast<int>(height)) +
                                " px; lower px_per_m");
  }
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_8UC3,
                cv::Scalar(options.background[0], options.background[1], options.background[2]));
  cv::Mat_<float> depth(image.size(), -std::numeric_limits<float>::infinity());
  const int r = options.point_radius_px;
  for (size_t i = 0; i < points.size(); ++i) {
    const Point3 q(points[i].x, points[i].y, points[i].z);
    // Image v runs down, `up` runs up: the highest point is at row margin_px.
    const int u = static_cast<int>(std::lround((q.dot(right) - u_min) * s)) + m;
    const int v = static_cast<int>(std::lround((v_max - q.dot(up)) * s)) + m;
    const float d = static_cast<float>(q.dot(toward_viewer));
    for (int y = std::max(0, v - r); y <= std::min(image.rows - 1, v + r); ++y) {
      for (int x = std::max(0, u - r); x <= std::min(image.cols - 1, u + r); ++x) {
        if (d <= depth(y, x)) continue;
        depth(y, x) = d;
        image.at<cv::Vec3b>(y, x) = colours[i];
      }
    }
  }
  return image;
}

cv::Vec3b hueColour(double t) {
  t -= std::floor(t);
  const double h = t * 6.0;
  const double f = h - std::floor(h);
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h) % 6) {
    case 0: r = 1; g = f; break;
    case 1: r = 1 - f; g = 1; break;
    case 2: g = 1; b = f; break;
    case 3: g = 1 - f; b = 1; break;
    case 4: b = 1; r = f; break;
    default: b = 1 - f; r = 1; break;
  }
  const auto byte = [](double c) { return static_cast<uchar>(std::lround(c * 255)); };
  return cv::Vec3b(byte(b), byte(g), byte(r));
}

cv::Vec3b rampColour(double t) {
  t = std::clamp(t, 0.0, 1.0);
  // Dark blue -> teal -> green -> yellow, piecewise linear in RGB.
  const double stops[4][3] = {{0.10, 0.10, 0.55}, {0.05, 0.55, 0.60}, {0.30, 0.75, 0.20},
                              {0.98, 0.90, 0.10}};
  const double x = t * 3.0;
  const int k = std::min(2, static_cast<int>(x));
  const double f = x - k;
  double rgb[3];
  for (int c = 0; c < 3; ++c) rgb[c] = stops[k][c] * (1 - f) + stops[k + 1][c] * f;
  const auto byte = [](double c) { return static_cast<uchar>(std::lround(c * 255)); };
  return cv::Vec3b(byte(rgb[2]), byte(rgb[1]), byte(rgb[0]));
}

}  // namespace scanner
