#include "scanner/core/target_detection.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>

#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

// The families parseTarget accepts, with libapriltag's constructors and the tag's width in bits
// at the detected quad's edge (the family's width_at_border).
struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
  int width_at_border;
};
const FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy, 8},
    {"tag25h9", tag25h9_create, tag25h9_destroy, 7},
    {"tag16h5", tag16h5_create, tag16h5_destroy, 6},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy, 5},
};

const FamilyEntry& familyEntry(const std::string& name) {
  for (const FamilyEntry& f : kFamilies) {
    if (name == f.name) return f;
  }
  throw std::invalid_argument("tag family '" + name +
                              "' is not one the detector knows (tag36h11, tag25h9, tag16h5, "
                              "tagStandard41h12): fix tagFamily in the target file");
}

bool isAprilTagTarget(const CalibrationTarget& target) {
  return target.type != CalibrationTarget::Type::kCheckerboard;
}

std::string formatNumber(double v, int precision = 3) {
  std::ostringstream out;
  out.precision(precision);
  out << v;
  return out.str();
}

// Bilinear grey level at (u, v), OpenCV pixel centres; false when a neighbour is outside.
bool sample(const cv::Mat& grey, const Pixel& p, double* value) {
  const double fu = std::floor(p.x()), fv = std::floor(p.y());
  const int u0 = static_cast<int>(fu), v0 = static_cast<int>(fv);
  if (u0 < 0 || v0 < 0 || u0 + 1 >= grey.cols || v0 + 1 >= grey.rows) return false;
  const double a = p.x() - fu, b = p.y() - fv;
  const uint8_t* r0 = grey.ptr<uint8_t>(v0);
  const uint8_t* r1 = grey.ptr<uint8_t>(v0 + 1);
  *value = (1 - b) * ((1 - a) * r0[u0] + a * r0[u0 + 1]) + b * ((1 - a) * r1[u0] + a * r1[u0 + 1]);
  return true;
}

// Width of the edge along segment a-b, px: the step's height over its steepest slope, measured on
// the mean of profiles across the segment at several places along it, each reaching
// `half_length_px` to either side. Negative when it cannot be measured (outside the image, or
// less than 4 grey levels of contrast).
double edgeWidthPx(const cv::Mat& grey, const Pixel& a, const Pixel& b, double half_length_px,
                   double from, double to) {
  const double length = (b - a).norm();
  if (!(length > 1.0) || !(half_length_px > 0.5)) return -1.0;
  const Pixel along = (b - a) / length;
  const Pixel across(-along.y(), along.x());
  constexpr double kStepPx = 0.25;
  constexpr int kPlaces = 5;
  const int n = 2 * static_cast<int>(std::ceil(half_length_px / kStepPx)) + 1;
  std::vector<double> profile(n, 0.0);
  for (int k = 0; k < kPlaces; ++k) {
    const Pixel centre = a + (b - a) * (from + (to - from) * k / (kPlaces - 1));
    for (int i = 0; i < n; ++i) {
      double value = 0.0;
      if (!sample(grey, centre + across * ((i - n / 2) * kStepPx), &value)) return -1.0;
      profile[i] += value / kPlaces;
    }
  }
  const auto [lo, hi] = std::minmax_element(profile.begin(), profile.end());
  const double contrast = *hi - *lo;
  if (contrast < 4.0) return -1.0;
  double slope = 0.0;
  for (int i = 1; i + 1 < n; ++i) {
    slope = std::max(slope, std::abs(profile[i + 1] - profile[i - 1]) / (2 * kStepPx));
  }
  return contrast / slope;
}

// Where an edge crosses the line p0 + s * across, as s in px: the centroid of the grey-level
// slope's magnitude in a window of 1.5 px around its peak (which for a pixel-sampled step is the
// step itself, where a half-level crossing is off by up to 0.08 px). False without a clear edge.
bool edgeCrossing(const cv::Mat& grey, const Pixel& p0, const Pixel& across, double range_px,
                  double* s_px) {
  constexpr double kStepPx = 0.25, kWindowPx = 1.5;
  const int n = 2 * static_cast<int>(std::ceil(range_px / kStepPx)) + 1;
  std::vector<double> value(n), slope(n, 0.0);
  for (int i = 0; i < n; ++i) {
    if (!sample(grey, p0 + across * ((i - n / 2) * kStepPx), &value[i])) return false;
  }
  int peak = 1;
  for (int i = 1; i + 1 < n; ++i) {
    slope[i] = std::abs(value[i + 1] - value[i - 1]) / (2 * kStepPx);
    if (slope[i] > slope[peak]) peak = i;
  }
  if (slope[peak] < 3.0) return false;  // grey levels per px
  double centre = (peak - n / 2) * kStepPx;
  for (int iteration = 0; iteration < 3; ++iteration) {
    double sum = 0, moment = 0;
    for (int i = 1; i + 1 < n; ++i) {
      const double s = (i - n / 2) * kStepPx;
      if (std::abs(s - centre) > kWindowPx) continue;
      sum += slope[i];
      moment += slope[i] * s;
    }
    if (!(sum > 0)) return false;
    centre = moment / sum;
  }
  // The window must lie inside the profile, or the centroid leans towards its middle.
  if (std::abs(centre) + kWindowPx > range_px) return false;
  *s_px = centre;
  return true;
}

// The line through the edge from corner a to corner b of a tag (a point on it and its
// direction), fitted to sub-pixel crossings in its middle 70 %. False with too few crossings.
bool fitTagEdge(const cv::Mat& grey, const Pixel& a, const Pixel& b, double range_px,
                Pixel* point, Pixel* direction) {
  const double length = (b - a).norm();
  const Pixel along = (b - a) / length;
  const Pixel across(-along.y(), along.x());
  std::vector<Pixel> crossings;
  for (double t = 0.15 * length; t <= 0.85 * length; t += 0.5) {
    double s = 0;
    if (edgeCrossing(grey, a + along * t, across, range_px, &s)) {
      crossings.push_back(a + along * t + across * s);
    }
  }
  if (crossings.size() < 6) return false;
  Pixel mean = Pixel::Zero();
  for (const Pixel& c : crossings) mean += c / crossings.size();
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Pixel& c : crossings) scatter += (c - mean) * (c - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(scatter);
  *point = mean;
  *direction = eigen.eigenvectors().col(1);  // the larger eigenvalue's
  return true;
}

// Each corner of a tag moved to where the lines fitted to its two edges meet. Leaves the corners
// as they are (and returns false) when an edge cannot be fitted or a corner would move by more
// than half a bit: the tag's edges are then not straight (blur, occlusion, strong distortion).
bool refineTagCorners(const cv::Mat& grey, int width_at_border, std::array<Pixel, 4>* corners) {
  const std::array<Pixel, 4>& c = *corners;
  double side = 0;
  for (int k = 0; k < 4; ++k) side += (c[(k + 1) % 4] - c[k]).norm() / 4;
  const double bit_px = side / width_at_border;
  const double range_px = std::clamp(0.45 * bit_px, 2.0, 4.0);
  Pixel point[4], direction[4];
  for (int k = 0; k < 4; ++k) {
    if (!fitTagEdge(grey, c[k], c[(k + 1) % 4], range_px, &point[k], &direction[k])) return false;
  }
  std::array<Pixel, 4> refined;
  for (int k = 0; k < 4; ++k) {
    const int before = (k + 3) % 4;  // the edge that ends at corner k
    Eigen::Matrix2d m;
    m.col(0) = direction[before];
    m.col(1) = -direction[k];
    if (std::abs(m.determinant()) < 0.1) return false;
    const Eigen::Vector2d uv = m.inverse() * (point[k] - point[before]);
    refined[k] = point[before] + uv(0) * direction[before];
    if ((refined[k] - c[k]).norm() > std::max(1.0, 0.5 * bit_px)) return false;
  }
  *corners = refined;
  return true;
}

// Flips, rotations of a found checkerboard: index of old corner for new (r, c).
using GridMap = int (*)(int r, int c, int rows, int cols);
int gridIdentity(int r, int c, int, int cols) { return r * cols + c; }
int gridMirror(int r, int c, int, int cols) { return r * cols + (cols - 1 - c); }
int gridRotate180(int r, int c, int rows, int cols) {
  return (rows - 1 - r) * cols + (cols - 1 - c);
}
int gridRotate90(int r, int c, int rows, int cols) { return c * cols + (rows - 1 - r); }
int gridRotate270(int r, int c, int rows, int cols) { return (rows - 1 - c) * cols + r; }

std::vector<cv::Point2f> remap(const std::vector<cv::Point2f>& in, GridMap map, int rows,
                               int cols) {
  std::vector<cv::Point2f> out(in.size());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) out[r * cols + c] = in[map(r, c, rows, cols)];
  }
  return out;
}

// OpenCV orders the corners row by row from either end, and a square board in any of four
// rotations; our boards have x right and y up seen from the front, starting bottom-left.
std::vector<cv::Point2f> orderLikeBoard(std::vector<cv::Point2f> corners, int rows, int cols) {
  const cv::Point2f& p00 = corners[0];
  const cv::Point2f& p0c = corners[cols - 1];
  const cv::Point2f& pr0 = corners[(rows - 1) * cols];
  // x along the columns, y along the rows: with v down, x right and y up turn clockwise.
  const double turn = (p0c.x - p00.x) * (pr0.y - p00.y) - (p0c.y - p00.y) * (pr0.x - p00.x);
  if (turn > 0) corners = remap(corners, gridMirror, rows, cols);
  std::vector<GridMap> rotations = {gridIdentity, gridRotate180};
  if (rows == cols) {
    rotations.push_back(gridRotate90);
    rotations.push_back(gridRotate270);
  }
  // Of the orderings the pattern cannot tell apart, the one starting nearest the bottom-left.
  std::vector<cv::Point2f> best;
  double best_score = 0.0;
  for (GridMap rotation : rotations) {
    std::vector<cv::Point2f> candidate = remap(corners, rotation, rows, cols);
    const double score = candidate[0].x - candidate[0].y;
    if (best.empty() || score < best_score) {
      best = std::move(candidate);
      best_score = score;
    }
  }
  return best;
}

std::string tagCounts(const TargetDetection& d) {
  std::string out;
  auto add = [&out](int n, const std::string& what) {
    if (n > 0) out += (out.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  };
  add(d.unknown_tags, "tags of ids the target lacks");
  add(d.duplicate_tags, "tags seen twice");
  add(d.weak_tags, "tags below the decision margin");
  return out.empty() ? "" : " (ignored: " + out + ")";
}

}  // namespace

cv::Mat greyImage8(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("the image is empty");
  cv::Mat grey;
  switch (image.type()) {
    case CV_8UC1: return image;
    case CV_8UC3: cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY); return grey;
    case CV_8UC4: cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY); return grey;
    case CV_16UC1: grey = image; break;
    case CV_16UC3: cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY); break;
    default:
      throw std::invalid_argument("image type " + cv::typeToString(image.type()) +
                                  " is not mono8, bgr8, bgra8, mono16 or bgr16: convert it first");
  }
  double max_value = 0.0;
  cv::minMaxLoc(grey, nullptr, &max_value);
  cv::Mat out;
  grey.convertTo(out, CV_8U, max_value > 0 ? 255.0 / max_value : 1.0);
  return out;
}

double edgeSharpness(const cv::Mat& grey8, const CalibrationTarget& target,
                     const TargetDetection& detection) {
  if (grey8.type() != CV_8UC1) {
    throw std::invalid_argument("edgeSharpness needs an 8-bit grey image (see greyImage8)");
  }
  std::map<int, Pixel> pixel_of;
  for (size_t i = 0; i < detection.size(); ++i) {
    pixel_of[detection.point_ids[i]] = detection.pixels[i];
  }
  std::vector<double> widths[2];  // edges along the board's x, along its y
  auto measure = [&](int id_a, int id_b, int along, double half_length_fraction, double from,
                     double to) {
    const auto a = pixel_of.find(id_a), b = pixel_of.find(id_b);
    if (a == pixel_of.end() || b == pixel_of.end()) return;
    const double half = half_length_fraction * (b->second - a->second).norm();
    const double width = edgeWidthPx(grey8, a->second, b->second, half, from, to);
    if (width > 0) widths[along].push_back(width);
  };
  if (isAprilTagTarget(target)) {
    // Along each tag's outer border, 0.9 bit into the black ring and out into the white one.
    const double half_fraction = 0.9 / familyEntry(target.tag_family).width_at_border;
    std::vector<int> tags;
    for (const auto& [id, pixel] : pixel_of) {
      if (id % 4 == 0) tags.push_back(id / 4);
    }
    for (int tag : tags) {
      for (int k = 0; k < 4; ++k) {
        measure(tag * 4 + k, tag * 4 + (k + 1) % 4, k % 2, half_fraction, 0.25, 0.75);
      }
    }
  } else {
    // Between neighbouring inner corners; the profile reaches 0.4 square into either square.
    const TargetBoard& board = target.boards.at(0);
    for (int r = 0; r < board.rows; ++r) {
      for (int c = 0; c < board.cols; ++c) {
        const int id = r * board.cols + c;
        if (c + 1 < board.cols) measure(id, id + 1, 0, 0.4, 0.3, 0.7);
        if (r + 1 < board.rows) measure(id, id + board.cols, 1, 0.4, 0.3, 0.7);
      }
    }
  }
  double widest = 0.0;
  for (std::vector<double>& w : widths) {
    if (w.empty()) continue;
    std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
    widest = std::max(widest, w[w.size() / 2]);
  }
  return widest > 0 ? 1.0 / widest : 0.0;
}

struct TargetDetector::AprilTagState {
  const FamilyEntry* entry = nullptr;
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~AprilTagState() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) entry->destroy(family);
  }
};

TargetDetector::TargetDetector(const CalibrationTarget& target, const DetectorOptions& options)
    : target_(target), options_(options), points_(targetPoints(target)) {
  if (!(options_.quad_decimate >= 1.0)) {
    throw std::invalid_argument("DetectorOptions::quad_decimate must be at least 1, not " +
                                formatNumber(options_.quad_decimate));
  }
  if (options_.max_hamming < 0 || options_.max_hamming > 3) {
    throw std::invalid_argument("DetectorOptions::max_hamming must lie in 0..3, not " +
                                std::to_string(options_.max_hamming));
  }
  if (!(options_.min_decision_margin >= 0.0) || options_.min_apriltag_corners < 0 ||
      !(options_.min_sharpness_per_px >= 0.0)) {
    throw std::invalid_argument("DetectorOptions: min_decision_margin, min_apriltag_corners and "
                                "min_sharpness_per_px must not be negative");
  }
  if (points_.empty()) {
    throw std::invalid_argument("the target from '" + target.source + "' has no corners");
  }
  if (!isAprilTagTarget(target_)) {
    if (target_.boards.size() != 1) {
      throw std::invalid_argument("a checkerboard target has exactly one board");
    }
    return;
  }
  apriltag_ = std::make_unique<AprilTagState>();
  apriltag_->entry = &familyEntry(target_.tag_family);
  apriltag_->family = apriltag_->entry->create();
  if (apriltag_->family->width_at_border != apriltag_->entry->width_at_border) {
    throw std::logic_error("libapriltag's " + target_.tag_family + " is " +
                           std::to_string(apriltag_->family->width_at_border) +
                           " bits wide at the border, not the expected " +
                           std::to_string(apriltag_->entry->width_at_border));
  }
  apriltag_->detector = apriltag_detector_create();
  apriltag_detector_t* td = apriltag_->detector;
  td->nthreads = 1;
  td->quad_decimate = static_cast<float>(options_.quad_decimate);
  td->quad_sigma = 0.0f;
  td->refine_edges = options_.refine_edges;
  apriltag_detector_add_family_bits(td, apriltag_->family, options_.max_hamming);
}

TargetDetector::~TargetDetector() = default;

std::vector<TagDetection> TargetDetector::detectTags(const cv::Mat& image) const {
  if (!apriltag_) {
    throw std::logic_error("detectTags: the target from '" + target_.source +
                           "' is a checkerboard, not an AprilTag target");
  }
  return detectTagsGrey(greyImage8(image));
}

std::vector<TagDetection> TargetDetector::detectTagsGrey(const cv::Mat& grey) const {
  // libapriltag only reads the pixels; image_u8_t has no const form.
  image_u8_t im{grey.cols, grey.rows, static_cast<int32_t>(grey.step[0]),
                const_cast<uint8_t*>(grey.ptr<uint8_t>(0))};
  std::vector<TagDetection> tags;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    zarray_t* found = apriltag_detector_detect(apriltag_->detector, &im);
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* det = nullptr;
      zarray_get(found, i, &det);
      TagDetection tag;
      tag.id = det->id;
      tag.hamming = det->hamming;
      tag.decision_margin = det->decision_margin;
      // libapriltag puts pixel centres at +0.5 (its quad fit and edge refinement both do;
      // measured on rendered tags: 0.50 px in u and v); OpenCV's are at integers.
      for (int k = 0; k < 4; ++k) tag.corners[k] = Pixel(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
      tags.push_back(tag);
    }
    apriltag_detections_destroy(found);
  }
  std::sort(tags.begin(), tags.end(), [](const TagDetection& a, const TagDetection& b) {
    if (a.id != b.id) return a.id < b.id;
    if (a.corners[0].y() != b.corners[0].y()) return a.corners[0].y() < b.corners[0].y();
    return a.corners[0].x() < b.corners[0].x();
  });
  return tags;
}

TargetDetection TargetDetector::detectAprilTags(const cv::Mat& grey) const {
  std::map<int, size_t> index_of;  // point id -> points_
  for (size_t i = 0; i < points_.size(); ++i) index_of[points_[i].id] = i;

  TargetDetection out;
  std::map<int, std::vector<TagDetection>> by_id;
  for (const TagDetection& tag : detectTagsGrey(grey)) {
    if (index_of.count(tag.id * 4) == 0) {
      ++out.unknown_tags;
    } else if (tag.decision_margin < options_.min_decision_margin) {
      ++out.weak_tags;
    } else {
      by_id[tag.id].push_back(tag);
    }
  }
  for (const auto& [id, seen] : by_id) {
    // Two tags of one id: a reflection, or a second target; neither can be told to be ours.
    if (seen.size() > 1) {
      out.duplicate_tags += static_cast<int>(seen.size());
      continue;
    }
    std::array<Pixel, 4> corners = seen[0].corners;
    if (options_.refine_corners) {
      refineTagCorners(grey, apriltag_->entry->width_at_border, &corners);
    }
    for (int k = 0; k < 4; ++k) {
      const TargetPoint& point = points_[index_of.at(id * 4 + k)];
      out.point_ids.push_back(point.id);
      out.pixels.push_back(corners[k]);
      out.points.push_back(point.position);
      out.boards.push_back(point.board);
    }
  }
  if (out.empty()) {
    out.rejection = "no target found: no tag of the target's " + target_.tag_family + " ids" +
                    tagCounts(out);
  } else if (static_cast<int>(out.size()) < options_.min_apriltag_corners) {
    out.rejection = "too few corners: " + std::to_string(out.size()) + " of at least " +
                    std::to_string(options_.min_apriltag_corners) + " (" +
                    std::to_string(out.size() / 4) + (out.size() == 4 ? " tag)" : " tags)") +
                    tagCounts(out);
  }
  return out;
}

TargetDetection TargetDetector::detectCheckerboard(const cv::Mat& grey) const {
  const TargetBoard& board = target_.boards[0];
  const cv::Size size(board.cols, board.rows);
  using Method = DetectorOptions::CheckerboardMethod;
  std::vector<cv::Point2f> corners;
  bool found = false;
  if (options_.checkerboard_method != Method::kClassic) {
    // Not CALIB_CB_NORMALIZE_IMAGE: its histogram equalisation costs accuracy (calibration RMS
    // 0.196 px against 0.124 on green_laser_desktop/camera_calib).
    found = cv::findChessboardCornersSB(grey, size, corners,
                                        cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  }
  if (!found && options_.checkerboard_method != Method::kSectorBased) {
    found = cv::findChessboardCorners(grey, size, corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (found) {
      // A window of about half a square: larger reaches the next corner, smaller sees noise.
      double spacing_px = 1e9;
      for (int r = 0; r < board.rows; ++r) {
        for (int c = 0; c + 1 < board.cols; ++c) {
          const cv::Point2f d = corners[r * board.cols + c + 1] - corners[r * board.cols + c];
          spacing_px = std::min(spacing_px, static_cast<double>(std::hypot(d.x, d.y)));
        }
      }
      const int half = std::clamp(static_cast<int>(spacing_px / 4), 2, 10);
      cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40,
                                        0.01));
    }
  }
  TargetDetection out;
  if (!found || static_cast<int>(corners.size()) != board.cols * board.rows) {
    out.rejection = "no target found: no " + std::to_string(board.cols) + " x " +
                    std::to_string(board.rows) +
                    " checkerboard (every inner corner must be in view)";
    return out;
  }
  corners = orderLikeBoard(std::move(corners), board.rows, board.cols);
  for (size_t i = 0; i < corners.size(); ++i) {
    out.point_ids.push_back(points_[i].id);
    out.pixels.push_back(Pixel(corners[i].x, corners[i].y));
    out.points.push_back(points_[i].position);
    out.boards.push_back(points_[i].board);
  }
  return out;
}

TargetDetection TargetDetector::detect(const cv::Mat& image, const std::string& source) const {
  const cv::Mat grey = greyImage8(image);
  TargetDetection out = apriltag_ ? detectAprilTags(grey) : detectCheckerboard(grey);
  out.image_width = image.cols;
  out.image_height = image.rows;
  out.source = source;
  if (!out.empty()) out.sharpness_per_px = edgeSharpness(grey, target_, out);
  if (out.rejection.empty() && out.sharpness_per_px < options_.min_sharpness_per_px) {
    const double min = options_.min_sharpness_per_px;
    out.rejection = "blurred: sharpness " + formatNumber(out.sharpness_per_px) + " below " +
                    formatNumber(min) + " / px (edges " +
                    (out.sharpness_per_px > 0 ? formatNumber(1.0 / out.sharpness_per_px)
                                              : std::string("without contrast,")) +
                    " px wide, at most " + formatNumber(1.0 / min) +
                    " allowed): refocus, or shorten the exposure against motion blur";
  }
  return out;
}

// --- corner CSV ------------------------------------------------------------------------------

namespace {

const char kCsvHeader[] =
    "ts,tag_rows,tag_cols,tag_size,tag_spacing,kp_x,kp_y,p_x,p_y,p_z,tag_id,corner_idx";

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// Where a corner CSV is being read, for errors.
struct CsvPlace {
  const std::string& path;
  int line = 0;
  [[noreturn]] void fail(const std::string& message) const {
    throw ConfigError(path + ": line " + std::to_string(line) + ": " + message);
  }
};

template <typename T>
T parseField(const std::string& field, const char* name, const CsvPlace& place) {
  T value{};
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (field.empty() || ec != std::errc() || ptr != end) {
    place.fail(std::string(name) + " is '" + field + "', not " +
               (std::is_integral_v<T> ? "an integer" : "a number"));
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(value)) place.fail(std::string(name) + " is not finite: '" + field + "'");
  }
  return value;
}

struct CsvGrid {
  std::int64_t ts = 0;
  int rows = 0, cols = 0;
  double size = 0, spacing = 0;
  bool operator!=(const CsvGrid& o) const {
    return ts != o.ts || rows != o.rows || cols != o.cols || size != o.size ||
           spacing != o.spacing;
  }
};

// Reads a corner CSV; `grid` gets the columns that describe the grid (unset without corners).
TargetDetection readCsv(const std::string& path, CsvGrid* grid, bool* has_grid) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the corner CSV (does it exist?)");
  TargetDetection out;
  out.source = path;
  CsvPlace place{path};
  std::string line;
  bool header = false;
  *has_grid = false;
  std::map<int, int> line_of_id;
  int first_line = 0;
  while (std::getline(in, line)) {
    ++place.line;
    line = trim(line);
    if (!header) {
      const std::string text = trim(!line.empty() && line[0] == '#' ? line.substr(1) : line);
      if (text != kCsvHeader) {
        place.fail("the header is '" + line + "', but a corner CSV starts with '" + kCsvHeader +
                   "' (optionally after '#'): export the corners in yac's format");
      }
      header = true;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream row(line);
    for (std::string field; std::getline(row, field, ',');) fields.push_back(trim(field));
    if (line.back() == ',') fields.push_back("");
    if (fields.size() != 12) {
      place.fail("has " + std::to_string(fields.size()) + " fields, not the header's 12");
    }
    CsvGrid g;
    g.ts = parseField<std::int64_t>(fields[0], "ts", place);
    g.rows = parseField<int>(fields[1], "tag_rows", place);
    g.cols = parseField<int>(fields[2], "tag_cols", place);
    g.size = parseField<double>(fields[3], "tag_size", place);
    g.spacing = parseField<double>(fields[4], "tag_spacing", place);
    const Pixel kp(parseField<double>(fields[5], "kp_x", place),
                   parseField<double>(fields[6], "kp_y", place));
    const Point3 p(parseField<double>(fields[7], "p_x", place),
                   parseField<double>(fields[8], "p_y", place),
                   parseField<double>(fields[9], "p_z", place));
    const int tag_id = parseField<int>(fields[10], "tag_id", place);
    const int corner = parseField<int>(fields[11], "corner_idx", place);
    if (g.rows < 1 || g.cols < 1 || !(g.size > 0) || g.spacing < 0) {
      place.fail("tag_rows and tag_cols must be at least 1, tag_size positive and tag_spacing "
                 "not negative");
    }
    if (!*has_grid) {
      *grid = g;
      *has_grid = true;
      first_line = place.line;
    } else if (g != *grid) {
      place.fail("ts, tag_rows, tag_cols, tag_size or tag_spacing differ from line " +
                 std::to_string(first_line) +
                 "'s: one file holds the corners of one image of one grid");
    }
    if (corner < 0 || corner > 3) {
      place.fail("corner_idx is " + std::to_string(corner) + "; a tag's corners are 0..3");
    }
    if (tag_id < 0 || tag_id >= g.rows * g.cols) {
      place.fail("tag_id is " + std::to_string(tag_id) + "; a " + std::to_string(g.cols) + " x " +
                 std::to_string(g.rows) + " grid has tags 0.." +
                 std::to_string(g.rows * g.cols - 1));
    }
    const int id = tag_id * 4 + corner;
    if (!line_of_id.emplace(id, place.line).second) {
      place.fail("tag " + std::to_string(tag_id) + " corner " + std::to_string(corner) +
                 " was given already on line " + std::to_string(line_of_id.at(id)));
    }
    out.point_ids.push_back(id);
    out.pixels.push_back(kp);
    out.points.push_back(p);
    out.boards.push_back(0);
    out.stamp_ns = g.ts;
  }
  if (!header) {
    throw ConfigError(path + ": is empty; a corner CSV starts with the header '" +
                      std::string(kCsvHeader) + "'");
  }
  // By point id, as the detector gives them.
  std::vector<size_t> order(out.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return out.point_ids[a] < out.point_ids[b]; });
  TargetDetection sorted = out;
  for (size_t i = 0; i < order.size(); ++i) {
    sorted.point_ids[i] = out.point_ids[order[i]];
    sorted.pixels[i] = out.pixels[order[i]];
    sorted.points[i] = out.points[order[i]];
  }
  return sorted;
}

}  // namespace

TargetDetection readCornerCsv(const std::string& path, int min_corners) {
  CsvGrid grid;
  bool has_grid = false;
  TargetDetection out = readCsv(path, &grid, &has_grid);
  if (out.empty()) {
    out.rejection = "no target found: the corner CSV has no corners";
  } else if (static_cast<int>(out.size()) < min_corners) {
    out.rejection = "too few corners: " + std::to_string(out.size()) + " of at least " +
                    std::to_string(min_corners);
  }
  return out;
}

CalibrationTarget aprilGridFromCornerCsv(const std::string& path) {
  CsvGrid grid;
  bool has_grid = false;
  readCsv(path, &grid, &has_grid);
  if (!has_grid) {
    throw ConfigError(path + ": has no corners, so it does not say which grid it saw; take the "
                             "target from a file with corners");
  }
  CalibrationTarget target;
  target.type = CalibrationTarget::Type::kAprilGrid;
  target.tag_family = "tag36h11";
  target.source = path;
  TargetBoard board;
  board.pattern = TargetBoard::Pattern::kAprilGrid;
  board.cols = grid.cols;
  board.rows = grid.rows;
  board.tag_size_m = grid.size;
  board.tag_spacing = grid.spacing;
  target.boards.push_back(board);
  return target;
}

std::vector<TargetDetection> readCornerCsvDirectory(const std::string& dir, int min_corners) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw ConfigError(dir + ": is not a directory of corner CSV files");
  }
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".csv") {
      files.push_back(entry.path().string());
    }
  }
  if (files.empty()) throw ConfigError(dir + ": holds no *.csv corner files");
  std::sort(files.begin(), files.end());
  std::vector<TargetDetection> out;
  out.reserve(files.size());
  for (const std::string& file : files) out.push_back(readCornerCsv(file, min_corners));
  return out;
}

}  // namespace scanner
