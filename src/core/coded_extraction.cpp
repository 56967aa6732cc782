#include "scanner/core/coded_extraction.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace scanner {
namespace {

// Bilinear sample of a CV_32FC3 image at (u, v), OpenCV pixel convention.
cv::Vec3f sample(const cv::Mat& image, float u, float v) {
  const int x0 = std::clamp(static_cast<int>(std::floor(u)), 0, image.cols - 2);
  const int y0 = std::clamp(static_cast<int>(std::floor(v)), 0, image.rows - 2);
  const float fx = std::clamp(u - x0, 0.0f, 1.0f), fy = std::clamp(v - y0, 0.0f, 1.0f);
  const cv::Vec3f a = image.at<cv::Vec3f>(y0, x0), b = image.at<cv::Vec3f>(y0, x0 + 1);
  const cv::Vec3f c = image.at<cv::Vec3f>(y0 + 1, x0), d = image.at<cv::Vec3f>(y0 + 1, x0 + 1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

}  // namespace

ColorClass classifyColor(double r, double g, double b, const ColorCode& code,
                         const CodedExtractionOptions& options) {
  ColorClass out;
  r = std::max(0.0, r);
  g = std::max(0.0, g);
  b = std::max(0.0, b);
  const double max = std::max({r, g, b}), min = std::min({r, g, b});
  if (max <= 0) return out;
  const double chroma = max - min;
  out.saturation = static_cast<float>(chroma / max);
  double hue = 0;
  if (chroma > 0) {
    if (max == r) {
      hue = 60.0 * std::fmod((g - b) / chroma + 6.0, 6.0);
    } else if (max == g) {
      hue = 60.0 * ((b - r) / chroma + 2.0);
    } else {
      hue = 60.0 * ((r - g) / chroma + 4.0);
    }
  }
  out.hue_deg = static_cast<float>(hue);
  if (out.saturation < options.min_saturation) return out;
  double best = 1e9;
  for (size_t c = 0; c < code.colors.size(); ++c) {
    const double expected = options.expected_hues_deg.empty() ? code.colors[c].hue_deg
                                                              : options.expected_hues_deg[c];
    const double d = hueDistanceDeg(hue, expected);
    if (d < best) {
      best = d;
      out.color = static_cast<int>(c);
    }
  }
  if (best > options.max_hue_distance_deg) {
    out.color = -1;
    return out;
  }
  out.confidence = static_cast<float>(1.0 - best / options.max_hue_distance_deg);
  return out;
}

double sensorHueDeg(const Rgb& channel_response) {
  ColorCode none;
  CodedExtractionOptions o;
  o.min_saturation = 0.0;
  return classifyColor(channel_response.x(), channel_response.y(), channel_response.z(), none, o)
      .hue_deg;
}

std::vector<ColoredPolyline> extractColoredLines(const cv::Mat& image, const std::string& encoding,
                                                 const ColorCode& code,
                                                 const CodedExtractionOptions& options) {
  if (!options.expected_hues_deg.empty() &&
      options.expected_hues_deg.size() != code.colors.size()) {
    throw std::invalid_argument("expected_hues_deg must hold one hue per colour of the code (" +
                                std::to_string(code.colors.size()) + ")");
  }
  // The paper's high-pass: each channel minus its Gaussian blur, negative parts dropped.
  const cv::Mat rgb = colorImageRgb(image, encoding);
  cv::Mat blur;
  cv::GaussianBlur(rgb, blur, cv::Size(), options.high_pass_sigma_px);
  cv::Mat high = cv::max(rgb - blur, 0.0);
  // Every colour's lines in one signal: the brightest channel.
  std::vector<cv::Mat> channels;
  cv::split(high, channels);
  cv::Mat signal = cv::max(cv::max(channels[0], channels[1]), channels[2]);

  LineExtractorOptions line_options;
  line_options.segmentation.color = LaserColor::kWhite;
  line_options.segmentation.min_signal = options.min_signal;
  line_options.segmentation.high_pass_sigma_px = 0.0;
  line_options.steger = options.steger;
  const LineDetections found = LineExtractor(line_options).extractFromSignal(signal);

  std::vector<ColoredPolyline> lines;
  for (const LinePolyline& poly : found.lines) {
    ColoredPolyline out;
    std::vector<double> weight(code.colors.size(), 0.0);
    double total = 0;
    for (const LinePoint& p : poly.points) {
      const cv::Vec3f v = sample(high, p.u, p.v);
      const ColorClass c = classifyColor(v[0], v[1], v[2], code, options);
      out.points.push_back(ColoredLinePoint{p, c.color, c.confidence});
      if (c.color >= 0) weight[c.color] += c.confidence;
      total += 1.0;
    }
    const auto best = std::max_element(weight.begin(), weight.end());
    if (*best > 0) {
      out.color = static_cast<int>(best - weight.begin());
      out.confidence = static_cast<float>(*best / total);
    }
    lines.push_back(std::move(out));
  }
  return lines;
}

}  // namespace scanner
