// Finding a calibration target in an image (checkerboards with OpenCV, AprilTag targets with
// libapriltag), judging whether the view is usable, and reading corners that other tools
// (Kalibr, yac) exported as CSV. ROS-free.
//
// AprilTag targets must be printed from libapriltag's own tag images: a 1-bit black border with
// white around every tag, tag_size_m the black square's edge. Kalibr's printed aprilgrids (a
// 2-bit border, and black squares joining the tags' corners) are not found by libapriltag 3
// (AprilRobotics/apriltag issues 45 and 141): detect those with Kalibr, and read its corners with
// readCornerCsv.
#pragma once

#include <array>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/calibration_target.h"

namespace scanner {

struct DetectorOptions {
  // --- AprilTag targets (libapriltag's detector settings) ---
  // Quads are searched in an image decimated by this factor (>= 1); 1 finds the smallest tags,
  // 2 is about 3 times faster. Corners are fitted at full resolution either way.
  double quad_decimate = 1.0;
  // Snap the quad's edges to the strongest gradient at full resolution (libapriltag's
  // refine_edges); more accurate corners, above all with quad_decimate > 1.
  bool refine_edges = true;
  // Move each tag corner to where straight lines fitted to its two edges (sub-pixel edge points
  // along their middle 70 %) meet: on rendered tags 0.026 px RMS against libapriltag's 0.09
  // (0.2 without refine_edges). It needs libapriltag's corners within about a pixel (not so with
  // quad_decimate 2 and no refine_edges); a tag whose edges do not fit keeps libapriltag's.
  bool refine_corners = true;
  // Bits libapriltag may correct when decoding (0..3); more finds damaged tags, and more false
  // ones in clutter.
  int max_hamming = 2;
  // Tags whose decision margin (libapriltag's mean contrast of the code bits against the
  // threshold, 8-bit grey levels) is below this are dropped as unreliable (and counted).
  double min_decision_margin = 20.0;
  // A view of an AprilTag target is usable with at least this many corners (4 per tag).
  int min_apriltag_corners = 8;

  // --- checkerboards (a checkerboard view is usable only with all of its inner corners) ---
  enum class CheckerboardMethod {
    kSectorBased,  // cv::findChessboardCornersSB: the more accurate corners, slower
    kClassic,      // cv::findChessboardCorners, then cv::cornerSubPix
    // The sector-based finder, and the classic one where it finds nothing: it misses boards
    // beside a second, ChArUco-like board that the classic one finds (stripe_on_checkerboard: 6
    // of 14 views alone, 13 of 14 together).
    kSectorBasedThenClassic,
  };
  CheckerboardMethod checkerboard_method = CheckerboardMethod::kSectorBasedThenClassic;

  // --- every target ---
  // Views whose edge sharpness (see edgeSharpness()) is below this are rejected as blurred; 0
  // turns the check off. 0.25 / px lets edges be up to 4 px wide (a Gaussian blur of sigma
  // 1.6 px); sharp real views measure 0.4 to 0.7, the two motion-blurred ones of
  // green_laser_desktop/laser_calib 0.22 and 0.24.
  double min_sharpness_per_px = 0.25;
};

// One AprilTag as libapriltag reports it, before it is matched to a target.
struct TagDetection {
  int id = 0;
  int hamming = 0;               // bits corrected
  double decision_margin = 0.0;  // 8-bit grey levels
  // Pixels, OpenCV convention (libapriltag's own put pixel centres at +0.5, so its numbers are
  // 0.5 larger); counter-clockwise in the image starting at the tag's bottom-left (libapriltag's
  // order: corner k of tag id has target point id id * 4 + k).
  std::array<Pixel, 4> corners;
};

// The image as 8-bit grey: mono8 as it is; bgr8 (CV_8UC3) and bgra8 converted with OpenCV's
// luma weights; mono16 and bgr16 scaled by 255 / their largest value, so that 10- and 12-bit data
// in 16-bit words is not dark. Throws std::invalid_argument for an empty image or another type.
cv::Mat greyImage8(const cv::Mat& image);

// Sharpness of the target's edges in an 8-bit grey image, 1/px: for each edge next to the
// detected corners (between neighbouring checkerboard corners; along each tag's outer border)
// the steepest grey-level slope across it divided by the step's height; the median over the
// edges along the board's x and, separately, along its y, and of the two the smaller, so that
// motion blur along either is seen. A step sampled by pixels gives about 1; a Gaussian blur of
// sigma s about 1 / (2.5 s).
// AprilTag edges are profiled 0.9 bit to either side, so the value cannot drop below about
// 1 / (1.8 bits): blur much wider than a bit cannot be told from a bit's width. Returns 0 when
// no edge has contrast (4 grey levels or more) or lies inside the image.
double edgeSharpness(const cv::Mat& grey8, const CalibrationTarget& target,
                     const TargetDetection& detection);

// Finds one calibration target in images. Built once per target (the libapriltag detector and
// its decoding tables are made here, freed in the destructor).
// detect() and detectTags() are thread-safe. AprilTag detection on one detector is serialised by
// a mutex, because libapriltag's detector keeps state across a call: use a detector per thread
// to detect tags in parallel.
class TargetDetector {
 public:
  // Throws std::invalid_argument naming an impossible option (quad_decimate < 1, max_hamming
  // outside 0..3, a negative margin, corner count or sharpness).
  TargetDetector(const CalibrationTarget& target, const DetectorOptions& options = {});
  ~TargetDetector();
  TargetDetector(const TargetDetector&) = delete;
  TargetDetector& operator=(const TargetDetector&) = delete;

  // The target's corners found in an image (mono8, bgr8, bgra8, mono16 or bgr16; see
  // greyImage8), ordered by point id, with their target-frame points and boards. AprilTags whose
  // id the target lacks, that are seen twice, or that decode with too small a margin are left
  // out and counted. A view that cannot be used keeps what was found and says why in
  // `rejection` ("no target found", "too few corners: ...", "blurred: ..."). `source` is copied
  // into the detection for reports. Throws std::invalid_argument for an unsupported image type.
  TargetDetection detect(const cv::Mat& image, const std::string& source = "") const;

  // Every tag of the target's family in the image, as libapriltag finds it (no target matching,
  // no margin filter), sorted by id and then by the first corner's v, u. AprilTag targets only:
  // throws std::logic_error for a checkerboard.
  std::vector<TagDetection> detectTags(const cv::Mat& image) const;

  const CalibrationTarget& target() const { return target_; }
  const DetectorOptions& options() const { return options_; }

 private:
  struct AprilTagState;  // the libapriltag detector and family

  TargetDetection detectCheckerboard(const cv::Mat& grey) const;
  TargetDetection detectAprilTags(const cv::Mat& grey) const;
  std::vector<TagDetection> detectTagsGrey(const cv::Mat& grey) const;

  CalibrationTarget target_;
  DetectorOptions options_;
  std::vector<TargetPoint> points_;  // targetPoints(target_), by id
  std::unique_ptr<AprilTagState> apriltag_;
  mutable std::mutex mutex_;  // guards apriltag_'s detector
};

// Corners exported by other tools (yac; the format of ../shared/data/real/euroc_aprilgrid_corners),
// one CSV file per image, header exactly
// `ts,tag_rows,tag_cols,tag_size,tag_spacing,kp_x,kp_y,p_x,p_y,p_z,tag_id,corner_idx` (it may
// start with '#'; other lines starting with '#' are comments): ts in ns, kp_* in pixels, p_* in
// metres, corner_idx 0..3. Point ids are tag_id * 4 + corner_idx, boards 0, stamp_ns is ts; the
// image size is unknown (0). A file without corners is rejected as "no target found", one with
// fewer than `min_corners` as "too few corners" (as TargetDetector would). Throws ConfigError
// naming the file and line: wrong header, a line without 12 fields, a field that is not a
// number, a corner index or tag id out of range, a corner given twice, or a grid or time stamp
// that changes within the file.
TargetDetection readCornerCsv(const std::string& path, int min_corners = 8);

// The tag36h11 aprilgrid (the CSV does not name the family) that a corner CSV's tag_rows,
// tag_cols, tag_size and tag_spacing describe. Throws ConfigError as readCornerCsv, and for a file
// without corners.
CalibrationTarget aprilGridFromCornerCsv(const std::string& path);

// readCornerCsv of every *.csv in a directory, sorted by file name. Throws ConfigError for a
// missing directory, one without CSV files, or a bad file.
std::vector<TargetDetection> readCornerCsvDirectory(const std::string& dir, int min_corners = 8);

}  // namespace scanner
