// Line extraction for the coded multi-line projector, after the coded-projector paper: the image
// minus its Gaussian blur (high-pass, per colour channel) removes the smooth background; Steger's
// detector finds the centres of every line in the brightest channel of that; each centre is
// classified by its hue (HSV) among the pattern's colours; a linked line is cut where its centres'
// colour changes for good, and each piece takes the colour most of its centres have, with a
// confidence. ROS-free.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/color_code.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/types.h"

namespace scanner {

// Steger's detector as the coded extraction runs it: ridges half as strong as the cross-line
// extractor's least. Far off, on a dark board, a sheet's line is 12 grey levels over its
// background, its ridge 1.7 (/px^2) after the high-pass; a block's line beside a board 8 times
// as bright keeps less than that once the board's light is blurred into its background.
inline StegerOptions codedStegerOptions() {
  StegerOptions o;
  o.min_strength = 1.0;
  return o;
}

struct CodedExtractionOptions {
  double high_pass_sigma_px = 5.0;   // the blur subtracted from each channel
  StegerOptions steger = codedStegerOptions();  // on the brightest high-passed channel
  double min_signal = 6.0;           // 8-bit grey levels of that channel for a line pixel
  double min_saturation = 0.25;      // HSV saturation below which a centre has no colour
  double max_hue_distance_deg = 30.0;  // from the nearest expected hue; farther: no colour
  // The hue each code colour is expected to have in the image (degrees), in the code's colour
  // order; empty: their nominal hues. The camera's colour filters move them (sensorHueDeg).
  std::vector<double> expected_hues_deg;
  // A linked line is cut where its centres change colour for at least this many centres in a
  // row (at a depth edge one sheet's line links on to another's, of another colour).
  int min_color_run = 3;
  // ... and where it steps sideways by more than this, px (0: never): the straight lines fitted
  // to the centres either side miss each other by it. On a smooth surface a line bends slowly.
  double max_step_px = 1.0;
  // ... and where its brightness changes by more than this ratio (the median strength of the
  // kLineStepFit centres either side; 0: never): the albedo or the range changes there.
  double max_brightness_ratio = 1.4;
  // A line whose median hue is nearly as near a second expected hue as its own (within this,
  // degrees) may be either colour (ColoredPolyline::alt_color): the two-diode magenta turns
  // towards blue with range, to within 10 degrees of it at 1.5 m.
  double ambiguous_hue_deg = 8.0;
};

// A centre with its colour.
struct ColoredLinePoint {
  LinePoint point;
  int color = -1;          // index into the code's colours; -1: none
  float confidence = 0.0f; // 0..1
  float hue_deg = 0.0f;    // its high-passed colour's HSV hue and saturation
  float saturation = 0.0f;
};

struct ColoredPolyline {
  std::vector<ColoredLinePoint> points;
  int color = -1;          // the colour most of its centres have (weighted by confidence)
  float confidence = 0.0f; // that colour's share of the weight, 0..1
  // The other colour it may be (ambiguous_hue_deg), -1: none. The decoders take either, and
  // decode it only where the pattern allows one of them alone.
  int alt_color = -1;
};

struct ColorClass {
  int color = -1;
  float confidence = 0.0f;
  float hue_deg = 0.0f;
  float saturation = 0.0f;
};

// The HSV class of one high-passed R, G, B value (any units).
ColorClass classifyColor(double r, double g, double b, const ColorCode& code,
                         const CodedExtractionOptions& options);

// The hue (degrees) a laser has in the image when its light reaches the R, G, B pixels as
// `channel_response`. Light of one wavelength keeps its hue through water (all its channels fade
// alike); a colour made of two diodes (magenta: red and blue) would not.
double sensorHueDeg(const Rgb& channel_response);

// How far a line steps sideways between its centres k - 1 and k, px: the straight lines (u
// against v) fitted to the kLineStepFit centres before k and to those from k on miss each other
// by it halfway between the two centres (0 at the line's ends). On a smooth surface a line bends
// slowly; one sheet's line on a near surface that links on to another's on a far one steps by up
// to the link distance.
constexpr size_t kLineStepFit = 4;
double lineStepPx(const std::vector<ColoredLinePoint>& points, size_t k);
// The median strength of centres [begin, end) (0 when none).
double medianStrength(const std::vector<ColoredLinePoint>& points, size_t begin, size_t end);

// The two halves of extractColoredLines: the linked centres of every line with the high-passed
// R, G, B at each (which no hue changes), and their colours, classified with the expected hues
// and cut into pieces. A decoder that corrects the hues runs only the second again.
struct LineCentres {
  std::vector<LinePolyline> lines;
  std::vector<std::vector<cv::Vec3f>> rgb;  // per line, per centre
};
LineCentres findLineCentres(const cv::Mat& image, const std::string& encoding,
                            const CodedExtractionOptions& options);
std::vector<ColoredPolyline> colorLines(const LineCentres& centres, const ColorCode& code,
                                        const CodedExtractionOptions& options);

// Extracts the coloured lines of a colour image (bgr8, rgb8, their 16-bit and alpha forms, or raw
// Bayer: colorImageRgb). Throws std::invalid_argument for a mono or unknown encoding, a size
// that does not match, or expected_hues_deg of the wrong length.
std::vector<ColoredPolyline> extractColoredLines(const cv::Mat& image, const std::string& encoding,
                                                 const ColorCode& code,
                                                 const CodedExtractionOptions& options);

}  // namespace scanner
