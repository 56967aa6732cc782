#include "scanner/core/detection_drawing.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace scanner {
namespace {

// True when every pixel's colour channels are equal: a grey picture saved as colour, which has
// no laser colour to segment by.
bool isGrey(const cv::Mat& image) {
  std::vector<cv::Mat> ch;
  cv::split(image, ch);
  return cv::countNonZero(ch[0] != ch[1]) == 0 && cv::countNonZero(ch[1] != ch[2]) == 0;
}

// A code colour at full brightness, in BGR.
cv::Scalar hueColour(double hue_deg) {
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue_deg / 2, 255, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

}  // namespace

std::string fileImageEncoding(cv::Mat* image, std::string* note) {
  const int depth = image->depth(), channels = image->channels();
  if (depth != CV_8U && depth != CV_16U) {
    throw std::runtime_error("has " + std::to_string(image->elemSize1() * 8) +
                             "-bit samples of a kind the extractor does not read; save it as "
                             "8- or 16-bit PNG");
  }
  const bool wide = depth == CV_16U;
  if (channels == 4) {
    cv::cvtColor(*image, *image, cv::COLOR_BGRA2BGR);
  } else if (channels != 1 && channels != 3) {
    throw std::runtime_error("has " + std::to_string(channels) + " channels; use 1, 3 or 4");
  }
  if (image->channels() == 3 && isGrey(*image)) {
    if (note) *note = "grey image stored as colour: brightness used";
    cv::cvtColor(*image, *image, cv::COLOR_BGR2GRAY);
  }
  if (image->channels() == 1) return wide ? "mono16" : "mono8";
  return wide ? "bgr16" : "bgr8";
}

cv::Scalar inkFor(LaserColor color) {
  switch (color) {
    case LaserColor::kGreen: return cv::Scalar(255, 0, 255);  // magenta
    case LaserColor::kRed: return cv::Scalar(255, 255, 0);    // cyan
    default: return cv::Scalar(0, 255, 255);                  // yellow
  }
}

void drawDetections(cv::Mat* bgr, const LineDetections& d, const cv::Scalar& ink,
                    const CodedProjector* coded, const std::string& label) {
  cv::Mat regions = bgr->clone();
  for (const cv::Rect& r : d.regions) cv::rectangle(regions, r, cv::Scalar(255, 160, 0), 1);
  cv::addWeighted(*bgr, 0.65, regions, 0.35, 0.0, *bgr);
  constexpr int kShift = 4;  // sub-pixel drawing: coordinates in 1/16 px
  std::vector<cv::Point> points;
  for (size_t i = 0; i < d.lines.size(); ++i) {
    const LinePolyline& line = d.lines[i];
    if (line.points.empty()) continue;
    points.clear();
    // Shifted integer coordinates address pixel centres, as the detector's u, v do.
    for (const LinePoint& p : line.points) {
      points.emplace_back(cvRound(p.u * (1 << kShift)), cvRound(p.v * (1 << kShift)));
    }
    cv::Scalar colour = ink;
    if (coded && i < d.line_laser_ids.size()) {
      colour = cv::Scalar(255, 255, 255);
      const auto at = std::find(coded->laser_ids.begin(), coded->laser_ids.end(),
                                d.line_laser_ids[i]);
      if (at != coded->laser_ids.end()) {
        const size_t sheet = static_cast<size_t>(at - coded->laser_ids.begin());
        colour = hueColour(coded->code.colors[coded->code.code[sheet]].hue_deg);
        const LinePoint& top = *std::min_element(
            line.points.begin(), line.points.end(),
            [](const LinePoint& a, const LinePoint& b) { return a.v < b.v; });
        cv::putText(*bgr, std::to_string(sheet),
                    cv::Point(cvRound(top.u) - 8, cvRound(top.v) - 6), cv::FONT_HERSHEY_SIMPLEX,
                    0.45, colour, 1);
      }
    }
    cv::polylines(*bgr, points, false, colour, 1, cv::LINE_AA, kShift);
  }
  if (!label.empty()) {
    cv::putText(*bgr, label, cv::Point(20, 40), cv::FONT_HERSHEY_SIMPLEX, 1.0,
                cv::Scalar(255, 255, 255), 2);
  }
}

}  // namespace scanner
