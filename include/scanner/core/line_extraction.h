// Laser line extraction: colour segmentation into regions of interest, then Steger's ridge
// detector inside them, then linking of the sub-pixel centres into polylines. ROS-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace scanner {

// The colour of the laser light a detector looks for. `white` uses brightness alone (mono
// cameras, or white light).
enum class LaserColor { kGreen, kRed, kBlue, kWhite };
LaserColor laserColorFromName(const std::string& name);  // throws std::invalid_argument
std::string laserColorName(LaserColor color);

// One sub-pixel centre of a laser line.
struct LinePoint {
  float u = 0, v = 0;        // pixels, OpenCV convention: (0, 0) is the top-left pixel's centre
  float strength = 0;        // -(second derivative across the line) of the laser signal at the
                             // centre, signal units per px^2 (larger: brighter and sharper)
  float width = 0;           // estimated Gaussian sigma of the line's profile across it, px
  float normal_u = 0, normal_v = 0;  // unit normal of the line (across it)
};

// Centres linked along one line, in order.
struct LinePolyline {
  std::vector<LinePoint> points;
};

struct SegmentationOptions {
  LaserColor color = LaserColor::kGreen;
  // A pixel can hold the line when its laser signal (the laser channel minus the mean of the
  // other two for a colour; brightness for white) reaches this, in 8-bit grey levels (16-bit
  // images are scaled to 8-bit units).
  double min_signal = 25.0;
  // Subtract a Gaussian blur of this sigma (px) from the signal first, removing smooth
  // background; 0 turns the high-pass off.
  double high_pass_sigma_px = 0.0;
  // Every step-th row and column is tested; a line several pixels wide is not missed.
  int sample_step = 2;
};

struct StegerOptions {
  // Scale of the Gaussian derivatives, px: best about max(1, the line profile's sigma) (measured
  // by bench_line_accuracy; width / sqrt(3) is Steger's rule for flat-topped lines, not these).
  double sigma_px = 1.5;
  double min_strength = 2.0;     // least -(second derivative) at a centre, 8-bit units / px^2
  // Ridges only: the larger-magnitude Hessian eigenvalue must exceed the other by this factor,
  // which rejects blobs, corners and saddles.
  double min_anisotropy = 2.0;
  double max_link_distance_px = 2.5;  // between consecutive centres of one polyline
  double max_link_angle_deg = 35.0;   // turn between consecutive normals
  int min_points = 10;                // polylines with fewer centres are dropped
};

struct LineExtractorOptions {
  SegmentationOptions segmentation;
  StegerOptions steger;
};

// What one call found, with the regions that were searched (for debug overlays).
struct LineDetections {
  std::vector<LinePolyline> lines;
  std::vector<cv::Rect> regions;  // the regions of interest the detector ran in
  // The coded projector: the laser (sheet) id of each line, -1 where it was not decoded. Empty
  // for the cross-line projector, whose frame's one laser made every line.
  std::vector<int> line_laser_ids;
  size_t points() const;
};

// What the line extractor node and the offline reconstruction run on each camera frame: the
// cross-line projector's LineExtractor, or the coded projector's CodedLineExtractor
// (coded_decoding.h).
class FrameLineExtractor {
 public:
  virtual ~FrameLineExtractor() = default;
  // The lines of an image of the given sensor_msgs encoding. Throws std::invalid_argument for an
  // encoding it cannot read or a size that does not match it.
  virtual LineDetections extract(const cv::Mat& image, const std::string& encoding) const = 0;
};

class LineExtractor : public FrameLineExtractor {
 public:
  // Throws std::invalid_argument for an impossible option (names it).
  explicit LineExtractor(const LineExtractorOptions& options);

  // Finds the laser lines in an image of the given sensor_msgs encoding (mono8, mono16, bgr8,
  // rgb8, bgra8, rgba8, bayer_rggb8/bggr8/gbrg8/grbg8 and their 16-bit forms). The image is
  // converted once, into the laser signal. Throws std::invalid_argument for an unknown encoding
  // or a size that does not match it.
  LineDetections extract(const cv::Mat& image, const std::string& encoding) const override;

  // The same on an already computed laser signal (CV_32F, 8-bit grey-level units).
  LineDetections extractFromSignal(const cv::Mat& signal) const;

  const LineExtractorOptions& options() const { return options_; }

 private:
  LineExtractorOptions options_;
};

// The laser signal of an image: one float channel, 8-bit grey-level units, computed for the
// colour as SegmentationOptions::min_signal describes. Throws as LineExtractor::extract does.
cv::Mat laserSignal(const cv::Mat& image, const std::string& encoding, LaserColor color);

// A colour image of any colour encoding LineExtractor::extract reads (Bayer demosaiced) as
// CV_32FC3 in R, G, B order, 8-bit grey-level units. Throws std::invalid_argument for a mono or
// unknown encoding, or a size that does not match it.
cv::Mat colorImageRgb(const cv::Mat& image, const std::string& encoding);

// An 8-bit BGR picture of an image of any encoding LineExtractor::extract reads (Bayer
// demosaiced, 16-bit scaled down, grey as grey), a copy to draw on. Throws as colorImageRgb does
// for an unknown encoding or a size that does not match it.
cv::Mat drawableImage(const cv::Mat& image, const std::string& encoding);

// The plain full-frame Steger detector (every filter over the whole image, no segmentation):
// the baseline the benchmark compares against, and a reference in tests.
LineDetections extractFullFrame(const cv::Mat& signal, const StegerOptions& options);

}  // namespace scanner
