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

// The hue colour c of the code is expected to have in the image.
double expectedHueDeg(const ColorCode& code, const CodedExtractionOptions& o, size_t c) {
  return o.expected_hues_deg.empty() ? code.colors[c].hue_deg : o.expected_hues_deg[c];
}

// The colour most of a line's centres have (weighted by confidence) and its share; and the
// colour its median hue is nearly as near (ambiguous_hue_deg), if another.
void takeMajorityColor(ColoredPolyline* line, const ColorCode& code,
                       const CodedExtractionOptions& o) {
  const size_t colors = code.colors.size();
  std::vector<double> weight(colors, 0.0);
  for (const ColoredLinePoint& p : line->points) {
    if (p.color >= 0) weight[static_cast<size_t>(p.color)] += p.confidence;
  }
  const auto best = std::max_element(weight.begin(), weight.end());
  if (best != weight.end() && *best > 0) {
    line->color = static_cast<int>(best - weight.begin());
    line->confidence = static_cast<float>(*best / static_cast<double>(line->points.size()));
  }
  if (line->color < 0 || !(o.ambiguous_hue_deg > 0)) return;
  // The median hue of the coloured centres, as an offset from the line's colour's hue (hues wrap).
  const double own = expectedHueDeg(code, o, static_cast<size_t>(line->color));
  std::vector<double> offsets;
  for (const ColoredLinePoint& p : line->points) {
    if (p.color >= 0) offsets.push_back(std::remainder(p.hue_deg - own, 360.0));
  }
  std::nth_element(offsets.begin(), offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2),
                   offsets.end());
  const double hue = own + offsets[offsets.size() / 2];
  const double own_distance = hueDistanceDeg(hue, own);
  double second = o.ambiguous_hue_deg;
  for (size_t c = 0; c < colors; ++c) {
    if (static_cast<int>(c) == line->color) continue;
    const double d = hueDistanceDeg(hue, expectedHueDeg(code, o, c)) - own_distance;
    if (d < second) {
      second = d;
      line->alt_color = static_cast<int>(c);
    }
  }
}

// The centres k (at least kLineStepFit from either end) whose value exceeds the threshold and is
// the largest within kLineStepFit centres (the first of equal ones).
std::vector<size_t> peaksAbove(const std::vector<double>& value, double threshold) {
  std::vector<size_t> peaks;
  const size_t n = value.size();
  for (size_t k = kLineStepFit; k + kLineStepFit <= n; ++k) {
    if (value[k] <= threshold) continue;
    bool largest = true;
    for (size_t j = k - kLineStepFit; j <= std::min(n - 1, k + kLineStepFit); ++j) {
      if (value[j] > value[k] || (value[j] == value[k] && j < k)) largest = false;
    }
    if (largest) peaks.push_back(k);
  }
  return peaks;
}

// Where a line steps sideways by more than max_px (lineStepPx), the largest step of a
// neighbourhood only.
std::vector<size_t> stepsAcross(const std::vector<ColoredLinePoint>& points, double max_px) {
  const size_t n = points.size();
  if (!(max_px > 0) || n < 2 * kLineStepFit) return {};
  std::vector<double> step(n, 0.0);
  for (size_t k = kLineStepFit; k + kLineStepFit <= n; ++k) step[k] = lineStepPx(points, k);
  return peaksAbove(step, max_px);
}

// Where a line's brightness changes: the centres k at which the median strength of the
// kLineStepFit centres before k and of those from k on differ by more than the ratio (the
// largest change of a neighbourhood only). The albedo or the range changes there.
std::vector<size_t> brightnessChangesAcross(const std::vector<ColoredLinePoint>& points,
                                            double max_ratio) {
  const size_t n = points.size();
  if (!(max_ratio > 1) || n < 2 * kLineStepFit) return {};
  std::vector<double> ratio(n, 1.0);
  for (size_t k = kLineStepFit; k + kLineStepFit <= n; ++k) {
    const double before = medianStrength(points, k - kLineStepFit, k);
    const double after = medianStrength(points, k, k + kLineStepFit);
    ratio[k] = std::max(before, after) / std::max(1e-9, std::min(before, after));
  }
  return peaksAbove(ratio, max_ratio);
}

// A linked line cut where its centres' colour changes for good: at a depth edge the centres of
// one sheet on the near surface link on to another sheet's on the far one (the jump moves a line
// by whole sheet spacings, and some line always lies within the link distance), and their colours
// differ. A change lasting fewer than min_color_run centres is noise and cuts nothing; centres
// with no colour never cut. It is cut too where it steps sideways (stepsAcross), which catches
// the sheets of one colour. Each piece takes its own colour; pieces shorter than min_points are
// dropped.
std::vector<ColoredPolyline> cutAtColorChanges(const std::vector<ColoredLinePoint>& points,
                                               const ColorCode& code,
                                               const CodedExtractionOptions& o) {
  // Runs of one colour over the coloured centres: [first, last] centre indices.
  struct Run {
    int color;
    size_t first, last, count;
  };
  std::vector<Run> runs;
  for (size_t i = 0; i < points.size(); ++i) {
    const int c = points[i].color;
    if (c < 0) continue;
    if (!runs.empty() && runs.back().color == c) {
      runs.back().last = i;
      ++runs.back().count;
    } else {
      runs.push_back(Run{c, i, i, 1});
    }
  }
  // Short runs are noise: dropped, and the runs either side of one joined when they agree.
  std::vector<Run> lasting;
  for (const Run& r : runs) {
    if (static_cast<int>(r.count) < o.min_color_run) continue;
    if (!lasting.empty() && lasting.back().color == r.color) {
      lasting.back().last = r.last;
      lasting.back().count += r.count;
    } else {
      lasting.push_back(r);
    }
  }
  std::vector<size_t> cuts;  // a piece starts at each
  for (size_t k = 1; k < lasting.size(); ++k) {
    cuts.push_back((lasting[k - 1].last + 1 + lasting[k].first) / 2);
  }
  for (const size_t k : stepsAcross(points, o.max_step_px)) cuts.push_back(k);
  for (const size_t k : brightnessChangesAcross(points, o.max_brightness_ratio)) cuts.push_back(k);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  cuts.push_back(points.size());
  std::vector<ColoredPolyline> pieces;
  size_t begin = 0;
  for (const size_t end : cuts) {
    if (static_cast<int>(end - begin) >= std::max(1, o.steger.min_points)) {
      ColoredPolyline piece;
      piece.points.assign(points.begin() + static_cast<std::ptrdiff_t>(begin),
                          points.begin() + static_cast<std::ptrdiff_t>(end));
      takeMajorityColor(&piece, code, o);
      pieces.push_back(std::move(piece));
    }
    begin = end;
  }
  return pieces;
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
    const double d = hueDistanceDeg(hue, expectedHueDeg(code, options, c));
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

double medianStrength(const std::vector<ColoredLinePoint>& points, size_t begin, size_t end) {
  std::vector<float> s;
  for (size_t k = begin; k < std::min(end, points.size()); ++k) s.push_back(points[k].point.strength);
  if (s.empty()) return 0.0;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
  return s[s.size() / 2];
}

double lineStepPx(const std::vector<ColoredLinePoint>& points, size_t k) {
  const size_t n = points.size();
  if (k == 0 || k >= n) return 0.0;
  const size_t begin = k >= kLineStepFit ? k - kLineStepFit : 0;
  const size_t end = std::min(n, k + kLineStepFit);
  auto fitAt = [&](size_t from, size_t to, double v) {  // the least-squares line u(v) at v
    double sv = 0, su = 0, svv = 0, suv = 0;
    for (size_t i = from; i < to; ++i) {
      const double pv = points[i].point.v, pu = points[i].point.u;
      sv += pv;
      su += pu;
      svv += pv * pv;
      suv += pu * pv;
    }
    const double m = static_cast<double>(to - from), den = m * svv - sv * sv;
    if (std::abs(den) < 1e-9) return su / m;
    const double slope = (m * suv - sv * su) / den;
    return (su - slope * sv) / m + slope * v;
  };
  const double v = 0.5 * (points[k - 1].point.v + points[k].point.v);
  return std::abs(fitAt(begin, k, v) - fitAt(k, end, v));
}

void checkHues(const ColorCode& code, const CodedExtractionOptions& options) {
  if (!options.expected_hues_deg.empty() &&
      options.expected_hues_deg.size() != code.colors.size()) {
    throw std::invalid_argument("expected_hues_deg must hold one hue per colour of the code (" +
                                std::to_string(code.colors.size()) + ")");
  }
}

LineCentres findLineCentres(const cv::Mat& image, const std::string& encoding,
                            const CodedExtractionOptions& options) {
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
  LineCentres out;
  out.lines = LineExtractor(line_options).extractFromSignal(signal).lines;
  out.rgb.resize(out.lines.size());
  for (size_t i = 0; i < out.lines.size(); ++i) {
    out.rgb[i].reserve(out.lines[i].points.size());
    for (const LinePoint& p : out.lines[i].points) out.rgb[i].push_back(sample(high, p.u, p.v));
  }
  return out;
}

std::vector<ColoredPolyline> colorLines(const LineCentres& centres, const ColorCode& code,
                                        const CodedExtractionOptions& options) {
  checkHues(code, options);
  std::vector<ColoredPolyline> lines;
  for (size_t i = 0; i < centres.lines.size(); ++i) {
    const LinePolyline& poly = centres.lines[i];
    std::vector<ColoredLinePoint> points;
    points.reserve(poly.points.size());
    for (size_t k = 0; k < poly.points.size(); ++k) {
      const cv::Vec3f& v = centres.rgb[i][k];
      const ColorClass c = classifyColor(v[0], v[1], v[2], code, options);
      points.push_back(ColoredLinePoint{poly.points[k], c.color, c.confidence, c.hue_deg,
                                        c.saturation});
    }
    for (ColoredPolyline& piece : cutAtColorChanges(points, code, options)) {
      lines.push_back(std::move(piece));
    }
  }
  return lines;
}

std::vector<ColoredPolyline> extractColoredLines(const cv::Mat& image, const std::string& encoding,
                                                 const ColorCode& code,
                                                 const CodedExtractionOptions& options) {
  checkHues(code, options);
  return colorLines(findLineCentres(image, encoding, options), code, options);
}

}  // namespace scanner
