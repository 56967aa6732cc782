// Calibration targets and their detection: on AprilTag targets rendered here from libapriltag's
// own code tables (known corners), on real photos (../shared/data/real/, see its README.md) and on
// corners exported by yac for the EuRoC calibration sequence. The floors on the real sets are
// the counts measured with the detector of the commit that added this test; it prints them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <apriltag/apriltag.h>
#include <apriltag/common/pjpeg.h>
#include <apriltag/tag36h11.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/calibration_target.h"
#include "scanner/core/target_detection.h"
#include "scanner/core/yaml_strict.h"
#include "../support/image_files.h"
#include "../support/real_data.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

const std::string kReal = std::string(SCANNER_SHARED_DATA) + "/real";
const std::string kTargets = std::string(SCANNER_SOURCE_DIR) + "/config/targets/";

using test_support::imagesIn;

std::string nameOf(const std::string& path) { return fs::path(path).filename().string(); }

// --- a renderer of AprilTag targets, written from libapriltag's family tables -----------------

// libapriltag's tag36h11 family (codes, bit positions), freed with the test.
class Family36h11 {
 public:
  Family36h11() : family_(tag36h11_create()) {}
  ~Family36h11() { tag36h11_destroy(family_); }
  Family36h11(const Family36h11&) = delete;
  Family36h11& operator=(const Family36h11&) = delete;
  const apriltag_family_t& operator*() const { return *family_; }

 private:
  apriltag_family_t* family_;
};

// A pinhole camera without distortion looking at the target.
struct SimCamera {
  double f_px = 460, cx = 376, cy = 240;
  int width = 752, height = 480;
  Rigid3 camera_T_target = Rigid3::Identity();
  Pixel project(const Point3& in_target) const {
    const Point3 p = camera_T_target * in_target;
    return Pixel(f_px * p.x() / p.z() + cx, f_px * p.y() / p.z() + cy);
  }
};

// The camera at `eye` looking at `at` (target frame), image up along `up` as far as it can be.
Rigid3 lookAt(const Point3& eye, const Point3& at, const Vector3& up) {
  const Vector3 z = (at - eye).normalized();
  const Vector3 y = (-up + up.dot(z) * z).normalized();  // image down
  const Vector3 x = y.cross(z);
  Rigid3 camera_T_target = Rigid3::Identity();
  camera_T_target.linear().row(0) = x;
  camera_T_target.linear().row(1) = y;
  camera_T_target.linear().row(2) = z;
  camera_T_target.translation() = -(camera_T_target.linear() * eye);
  return camera_T_target;
}

// The AprilTag boards as printed: each tag's bits in its 8 x 8 black-bordered square (rows from
// the tag's top, as apriltag_to_image draws them), white between tags and half a tag around.
class TargetRenderer {
 public:
  TargetRenderer(const CalibrationTarget& target, const apriltag_family_t& family)
      : target_(target), family_(family) {}

  // Reflectance (0 black, 1 white) at board point (x, y), metres; negative off the board.
  double reflectance(const TargetBoard& board, double x, double y) const {
    const double s = board.tag_size_m, pitch = s * (1 + board.tag_spacing), margin = 0.5 * s;
    const double width = (board.cols - 1) * pitch + s, height = (board.rows - 1) * pitch + s;
    if (x < -margin || y < -margin || x > width + margin || y > height + margin) return -1;
    const int col = static_cast<int>(std::floor(x / pitch));
    const int row = static_cast<int>(std::floor(y / pitch));
    if (col < 0 || row < 0 || col >= board.cols || row >= board.rows) return 1;
    const double lx = x - col * pitch, ly = y - row * pitch;
    if (lx >= s || ly >= s) return 1;
    const int n = family_.width_at_border;
    const int bx = std::min(n - 1, static_cast<int>(lx / s * n));
    const int by = std::min(n - 1, static_cast<int>((s - ly) / s * n));  // from the tag's top
    if (bx == 0 || by == 0 || bx == n - 1 || by == n - 1) return 0;
    const uint64_t code = family_.codes[board.first_tag_id + row * board.cols + col];
    for (uint32_t i = 0; i < family_.nbits; ++i) {
      if (static_cast<int>(family_.bit_x[i]) == bx && static_cast<int>(family_.bit_y[i]) == by) {
        return (code >> (family_.nbits - 1 - i)) & 1 ? 1 : 0;
      }
    }
    return 0;
  }

  // The image the camera sees: each pixel the mean of 5 x 5 rays onto the nearest board, one
  // at a random place in each cell of a 5 x 5 grid (a regular grid would put axis-aligned
  // edges on steps of 1/5 px); black 30, white 220, background 110, plus Gaussian noise.
  cv::Mat render(const SimCamera& camera, double noise_sigma) const {
    std::vector<Rigid3> board_T_camera;
    for (const TargetBoard& b : target_.boards) {
      board_T_camera.push_back((camera.camera_T_target * b.target_T_board).inverse());
    }
    cv::Mat_<float> image(camera.height, camera.width);
    constexpr int kSub = 5;
    cv::RNG jitter(7);
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        double sum = 0;
        for (int j = 0; j < kSub; ++j) {
          for (int i = 0; i < kSub; ++i) {
            const double du = (i + jitter.uniform(0.0, 1.0)) / kSub - 0.5;
            const double dv = (j + jitter.uniform(0.0, 1.0)) / kSub - 0.5;
            const Vector3 ray((u + du - camera.cx) / camera.f_px,
                              (v + dv - camera.cy) / camera.f_px, 1.0);
            double nearest = 1e9, value = 110;
            for (size_t b = 0; b < board_T_camera.size(); ++b) {
              // The board's z = 0 plane along the ray from the camera centre.
              const Rigid3& T = board_T_camera[b];
              const Vector3 d = T.linear() * ray;
              if (std::abs(d.z()) < 1e-12) continue;
              const double t = -T.translation().z() / d.z();
              if (t <= 0 || t >= nearest) continue;
              const Vector3 p = T.translation() + t * d;
              const double r = reflectance(target_.boards[b], p.x(), p.y());
              if (r < 0) continue;
              nearest = t;
              value = 30 + 190 * r;
            }
            sum += value;
          }
        }
        image(v, u) = static_cast<float>(sum / (kSub * kSub));
      }
    }
    cv::Mat_<float> noise(image.size());
    cv::RNG rng(20240611);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    cv::Mat out;
    cv::Mat(image + noise).convertTo(out, CV_8U);
    return out;
  }

 private:
  const CalibrationTarget& target_;
  const apriltag_family_t& family_;
};

// RMS and largest distance of the detected corners from the target's corners projected.
struct CornerErrors {
  double rms_px = 0, max_px = 0;
  Pixel mean_px = Pixel::Zero();  // a bias, e.g. a pixel convention off by half a pixel
};
CornerErrors cornerErrors(const TargetDetection& d, const SimCamera& camera, const Pixel& offset) {
  CornerErrors e;
  for (size_t i = 0; i < d.size(); ++i) {
    const double err = (d.pixels[i] + offset - camera.project(d.points[i])).norm();
    e.rms_px += err * err;
    e.max_px = std::max(e.max_px, err);
  }
  e.rms_px = d.size() ? std::sqrt(e.rms_px / d.size()) : 0.0;
  for (size_t i = 0; i < d.size(); ++i) {
    e.mean_px += (d.pixels[i] + offset - camera.project(d.points[i])) / d.size();
  }
  return e;
}

// The EuRoC aprilgrid, seen from 0.9 m, about 25 degrees off its normal: tags of about 45 px.
class TargetSyntheticGrid : public ::testing::Test {
 protected:
  void SetUp() override {
    target_ = loadTarget(kTargets + "aprilgrid_6x6_88mm.yaml");
    const Point3 centre(0.33, 0.33, 0);
    camera_.camera_T_target =
        lookAt(centre + 0.9 * Vector3(0.35, -0.25, 0.9).normalized(), centre, Vector3::UnitY());
    image_ = TargetRenderer(target_, *family_).render(camera_, 1.5);
  }
  Family36h11 family_;
  CalibrationTarget target_;
  SimCamera camera_;
  cv::Mat image_;
};

TEST_F(TargetSyntheticGrid, RenderedTagsUseTheFamilyTable) {
  // The renderer's layout assumption: tag36h11's bits lie inside the 8-bit border, 1..6.
  const apriltag_family_t& f = *family_;
  EXPECT_EQ(f.width_at_border, 8);
  EXPECT_FALSE(f.reversed_border);
  EXPECT_EQ(*std::min_element(f.bit_x, f.bit_x + f.nbits), 1u);
  EXPECT_EQ(*std::max_element(f.bit_y, f.bit_y + f.nbits), 6u);
}

TEST_F(TargetSyntheticGrid, EveryCornerWithinAFewHundredthsOfAPixel) {
  const TargetDetector detector(target_);
  const TargetDetection d = detector.detect(image_, "synthetic");
  EXPECT_TRUE(d.usable()) << d.rejection;
  ASSERT_EQ(d.size(), 144u);
  EXPECT_EQ(d.unknown_tags + d.duplicate_tags + d.weak_tags, 0);
  EXPECT_EQ(d.source, "synthetic");
  EXPECT_EQ(d.image_width, 752);
  for (size_t i = 0; i < d.size(); ++i) {
    EXPECT_EQ(d.point_ids[i], static_cast<int>(i));
    EXPECT_EQ(d.boards[i], 0);
  }
  const CornerErrors e = cornerErrors(d, camera_, Pixel::Zero());
  std::printf("synthetic aprilgrid: corner error RMS %.3f px, max %.3f px, mean (%.3f, %.3f) px, "
              "sharpness %.2f / px\n", e.rms_px, e.max_px, e.mean_px.x(), e.mean_px.y(),
              d.sharpness_per_px);
  EXPECT_LT(e.rms_px, 0.04);
  EXPECT_LT(e.max_px, 0.12);
  EXPECT_LT(e.mean_px.norm(), 0.01);
  // Rendered 5 x 5 supersampled: edges about a pixel wide.
  EXPECT_GT(d.sharpness_per_px, 0.6);
  EXPECT_LT(d.sharpness_per_px, 1.2);
}

// libapriltag's corners are half a pixel off OpenCV's convention whatever its settings; our
// refinement takes them to a few hundredths of a pixel when they start within about a pixel.
TEST_F(TargetSyntheticGrid, NoBiasWithAnySetting) {
  for (const bool refine_corners : {false, true}) {
    for (const double decimate : {1.0, 2.0}) {
      for (const bool refine_edges : {true, false}) {
        DetectorOptions o;
        o.quad_decimate = decimate;
        o.refine_edges = refine_edges;
        o.refine_corners = refine_corners;
        const TargetDetection d = TargetDetector(target_, o).detect(image_);
        const CornerErrors e = cornerErrors(d, camera_, Pixel::Zero());
        std::printf("refine_corners %d, quad_decimate %.0f, refine_edges %d: %zu corners, RMS "
                    "%.3f px, max %.3f px, mean (%.3f, %.3f) px\n", refine_corners, decimate,
                    refine_edges, d.size(), e.rms_px, e.max_px, e.mean_px.x(), e.mean_px.y());
        EXPECT_EQ(d.size(), 144u);
        if (refine_edges) {
          EXPECT_LT(e.mean_px.norm(), 0.03);
        }
        if (!refine_corners) continue;
        EXPECT_LT(e.mean_px.norm(), 0.02);
        EXPECT_LT(e.rms_px, decimate == 1.0 || refine_edges ? 0.04 : 0.3);
      }
    }
  }
}

TEST_F(TargetSyntheticGrid, CroppedImageGivesTheTagsItShows) {
  const cv::Rect crop(40, 60, 330, 300);
  const Pixel offset(crop.x, crop.y);
  const TargetDetector detector(target_);
  const TargetDetection d = detector.detect(image_(crop).clone());
  // Tags wholly inside (2 px to spare) must be found; no tag with a corner outside may be.
  std::set<int> required, allowed, found;
  const std::vector<TargetPoint> points = targetPoints(target_);
  for (int tag = 0; tag < 36; ++tag) {
    bool inside = true, inside_margin = true;
    for (int k = 0; k < 4; ++k) {
      const Pixel p = camera_.project(points[tag * 4 + k].position) - offset;
      inside &= p.x() >= 0 && p.y() >= 0 && p.x() <= crop.width - 1 && p.y() <= crop.height - 1;
      inside_margin &= p.x() >= 2 && p.y() >= 2 && p.x() <= crop.width - 3 &&
                       p.y() <= crop.height - 3;
    }
    if (inside) allowed.insert(tag);
    if (inside_margin) required.insert(tag);
  }
  for (int id : d.point_ids) found.insert(id / 4);
  std::printf("cropped: %zu tags found, %zu wholly inside, %zu with a margin\n", found.size(),
              allowed.size(), required.size());
  ASSERT_GE(required.size(), 6u);
  ASSERT_LE(allowed.size(), 20u);
  for (int tag : required) EXPECT_EQ(found.count(tag), 1u) << "tag " << tag << " not found";
  for (int tag : found) EXPECT_EQ(allowed.count(tag), 1u) << "tag " << tag << " is cut off";
  EXPECT_EQ(d.size(), 4 * found.size());
  EXPECT_TRUE(d.usable()) << d.rejection;
  EXPECT_LT(cornerErrors(d, camera_, offset).rms_px, 0.04);
}

TEST_F(TargetSyntheticGrid, TagsTheTargetLacksAreCounted) {
  // A 3 x 3 grid has ids 0..8: of the 36 tags shown, 27 are not its own.
  CalibrationTarget small = target_;
  small.boards[0].cols = small.boards[0].rows = 3;
  const TargetDetection d = TargetDetector(small).detect(image_);
  EXPECT_EQ(d.size(), 36u);
  EXPECT_EQ(d.unknown_tags, 27);
  EXPECT_EQ(d.point_ids.back(), 8 * 4 + 3);
}

TEST_F(TargetSyntheticGrid, OneTagIsTooFewCorners) {
  const std::vector<TargetPoint> points = targetPoints(target_);
  // A crop around tag 14 with half a tag to spare.
  std::vector<cv::Point2f> corners;
  for (int k = 0; k < 4; ++k) {
    const Pixel p = camera_.project(points[14 * 4 + k].position);
    corners.emplace_back(p.x(), p.y());
  }
  cv::Rect box = cv::boundingRect(corners);
  box.x -= box.width / 4;
  box.y -= box.height / 4;
  box.width += box.width / 2;
  box.height += box.height / 2;
  const TargetDetection d = TargetDetector(target_).detect(image_(box).clone());
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d.point_ids[0], 56);
  EXPECT_FALSE(d.usable());
  EXPECT_EQ(d.rejection, "too few corners: 4 of at least 8 (1 tag)");
}

// A fixture whose three tags sit where tags 3, 14 and 20 of the grid are.
TEST_F(TargetSyntheticGrid, FixtureTagsGetTheirSurveyedPoints) {
  CalibrationTarget fixture;
  fixture.type = CalibrationTarget::Type::kAprilTagFixture;
  const std::vector<TargetPoint> grid = targetPoints(target_);
  for (int id : {3, 14, 20}) {
    FixtureTag tag;
    tag.id = id;
    for (int k = 0; k < 4; ++k) tag.corners[k] = grid[id * 4 + k].position;
    fixture.fixture_tags.push_back(tag);
  }
  const TargetDetection d = TargetDetector(fixture).detect(image_);
  ASSERT_EQ(d.size(), 12u);
  EXPECT_EQ(d.unknown_tags, 33);
  EXPECT_EQ(d.point_ids[4], 14 * 4);
  EXPECT_EQ(d.points[4], grid[14 * 4].position);
  EXPECT_LT(cornerErrors(d, camera_, Pixel::Zero()).rms_px, 0.04);
}

TEST_F(TargetSyntheticGrid, TwiceSeenAndWeakTagsAreCounted) {
  const cv::Mat left = image_(cv::Rect(0, 0, 376, 480));
  cv::Mat twice;
  cv::hconcat(left, left, twice);  // every tag in the left half, twice
  const TargetDetection d = TargetDetector(target_).detect(twice);
  const TargetDetection once = TargetDetector(target_).detect(left);
  std::printf("left half: %zu tags; shown twice: %d ignored as seen twice\n", once.size() / 4,
              d.duplicate_tags);
  EXPECT_GE(once.size(), 40u);
  EXPECT_EQ(d.duplicate_tags, static_cast<int>(once.size() / 2));
  EXPECT_TRUE(d.empty());
  EXPECT_NE(d.rejection.find("tags seen twice"), std::string::npos) << d.rejection;

  DetectorOptions strict;
  strict.min_decision_margin = 1000;  // no tag decodes that clearly
  const TargetDetection weak = TargetDetector(target_, strict).detect(image_);
  EXPECT_EQ(weak.weak_tags, 36);
  EXPECT_EQ(weak.rejection, "no target found: no tag of the target's tag36h11 ids (ignored: 36 "
                            "tags below the decision margin)");
}

TEST_F(TargetSyntheticGrid, DetectFromTwoThreadsAtOnce) {
  const TargetDetector detector(target_);
  const TargetDetection alone = detector.detect(image_);
  TargetDetection a, b;
  std::thread first([&] { a = detector.detect(image_); });
  std::thread second([&] { b = detector.detect(image_); });
  first.join();
  second.join();
  EXPECT_EQ(a.pixels, alone.pixels);
  EXPECT_EQ(b.pixels, alone.pixels);
}

TEST_F(TargetSyntheticGrid, EveryImageTypeGivesTheSameCorners) {
  const TargetDetector detector(target_);
  const TargetDetection mono8 = detector.detect(image_);
  cv::Mat bgr8, mono16, bgr16;
  cv::cvtColor(image_, bgr8, cv::COLOR_GRAY2BGR);
  image_.convertTo(mono16, CV_16U, 4.0);  // 10-bit data in 16-bit words
  cv::cvtColor(mono16, bgr16, cv::COLOR_GRAY2BGR);
  for (const cv::Mat& image : {bgr8, mono16, bgr16}) {
    const TargetDetection d = detector.detect(image);
    ASSERT_EQ(d.size(), mono8.size());
    double largest = 0;
    for (size_t i = 0; i < d.size(); ++i) {
      largest = std::max(largest, (d.pixels[i] - mono8.pixels[i]).norm());
    }
    // The 16-bit images are scaled back by 255 / max, so grey levels may round differently.
    EXPECT_LT(largest, 0.05) << cv::typeToString(image.type());
  }
  EXPECT_THROW(detector.detect(cv::Mat(10, 10, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(detector.detect(cv::Mat()), std::invalid_argument);
}

TEST_F(TargetSyntheticGrid, BlurredAndEmptyViewsAreRejectedWithTheReason) {
  // Closer (tags of about 100 px, bits of 12 px), so that libapriltag still decodes through a
  // blur of sigma 3 px: edges 2.5 * 3 = 7.5 px wide, sharpness 0.13 / px.
  SimCamera near = camera_;
  const Point3 centre(0.2, 0.2, 0);
  near.camera_T_target = lookAt(centre + Vector3(0.05, -0.05, 0.4), centre, Vector3::UnitY());
  const cv::Mat sharp = TargetRenderer(target_, *family_).render(near, 1.5);
  cv::Mat blurred;
  cv::GaussianBlur(sharp, blurred, cv::Size(), 3.0);
  const TargetDetector detector(target_);
  const TargetDetection s = detector.detect(sharp);
  const TargetDetection b = detector.detect(blurred);
  std::printf("sharpness: sharp %.3f / px (%zu corners), blurred %.3f / px (%zu corners)\n",
              s.sharpness_per_px, s.size(), b.sharpness_per_px, b.size());
  EXPECT_TRUE(s.usable()) << s.rejection;
  EXPECT_GT(s.sharpness_per_px, 0.6);
  ASSERT_GE(b.size(), 8u);
  EXPECT_NEAR(b.sharpness_per_px, 1.0 / (2.507 * 3.0), 0.03);
  EXPECT_FALSE(b.usable());
  EXPECT_EQ(b.rejection.rfind("blurred: sharpness 0.1", 0), 0u) << b.rejection;
  EXPECT_NE(b.rejection.find("below 0.25 / px"), std::string::npos) << b.rejection;
  // With the check off the same view is usable.
  DetectorOptions lenient;
  lenient.min_sharpness_per_px = 0.0;
  EXPECT_TRUE(TargetDetector(target_, lenient).detect(blurred).usable());

  const cv::Mat empty(480, 752, CV_8UC1, cv::Scalar(128));
  const TargetDetection e = detector.detect(empty, "grey");
  EXPECT_TRUE(e.empty());
  EXPECT_EQ(e.rejection.rfind("no target found", 0), 0u) << e.rejection;
  const TargetDetection c =
      TargetDetector(loadTarget(kTargets + "checkerboard_stripe.yaml")).detect(empty);
  EXPECT_EQ(c.rejection, "no target found: no 11 x 7 checkerboard (every inner corner must be "
                         "in view)");
}

// An L target: two 4 x 3 grids meeting at a right angle like two faces of a box, the second
// hanging below the first's front edge, seen from across that edge.
TEST(TargetSyntheticL, CornersCarryTheirBoard) {
  const CalibrationTarget target = parseTarget(R"(
target_type: apriltag_l_target
boards:
  - {tagCols: 4, tagRows: 3, tagSize: 0.05, tagSpacing: 0.3}
  - {tagCols: 4, tagRows: 3, tagSize: 0.05, tagSpacing: 0.3, firstTagId: 12,
     translation: [0, 0, -0.23], rpy_deg: [90, 0, 0]}
)", "l_target");
  Family36h11 family;
  SimCamera camera;
  camera.width = 640;
  camera.height = 480;
  camera.f_px = 600;
  camera.cx = 320;
  const Point3 fold(0.1225, 0, 0);
  camera.camera_T_target =
      lookAt(fold + 0.6 * Vector3(0, -1, 1).normalized(), fold, Vector3(0, 1, 1));
  const cv::Mat image = TargetRenderer(target, *family).render(camera, 1.5);
  const TargetDetection d = TargetDetector(target).detect(image);
  ASSERT_EQ(d.size(), 96u) << d.rejection;
  for (size_t i = 0; i < d.size(); ++i) {
    EXPECT_EQ(d.boards[i], d.point_ids[i] < 48 ? 0 : 1) << d.point_ids[i];
  }
  const CornerErrors e = cornerErrors(d, camera, Pixel::Zero());
  std::printf("L target: corner error RMS %.3f px, max %.3f px\n", e.rms_px, e.max_px);
  EXPECT_LT(e.rms_px, 0.05);
}

// --- libapriltag's own test photos -------------------------------------------------------------

struct ExpectedTag {
  int id = 0;
  std::array<Pixel, 4> corners;
};

std::vector<ExpectedTag> readExpectedTags(const std::string& path) {
  std::vector<ExpectedTag> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    ExpectedTag t;
    double p[8];
    if (std::sscanf(line.c_str(), "%d, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &t.id, &p[0],
                    &p[1], &p[2], &p[3], &p[4], &p[5], &p[6], &p[7]) != 9) {
      ADD_FAILURE() << path << ": cannot read '" << line << "'";
      continue;
    }
    for (int k = 0; k < 4; ++k) t.corners[k] = Pixel(p[2 * k], p[2 * k + 1]);
    out.push_back(t);
  }
  return out;
}

// The photo as libapriltag's test decodes it (its own JPEG decoder, luma only), or with OpenCV.
cv::Mat decodeLikeLibapriltag(const std::string& path) {
  int error = 0;
  pjpeg_t* jpeg = pjpeg_create_from_file(path.c_str(), 0, &error);
  if (jpeg == nullptr) return cv::Mat();
  image_u8_t* im = pjpeg_to_u8_baseline(jpeg);
  const cv::Mat out = cv::Mat(im->height, im->width, CV_8UC1, im->buf, im->stride).clone();
  image_u8_destroy(im);
  pjpeg_destroy(jpeg);
  return out;
}

// Every expected tag of the three photos: the largest distance, px, of a corner from where
// libapriltag's test expects it (for the detection of that id whose corners lie nearest), and
// how many were found and expected.
struct PhotoMatch {
  double worst_px = 0;
  size_t found = 0, expected = 0, unmatched = 0;
  size_t exact = 0;  // within 1e-3 px (the expected files give 4 decimals)
  double least_margin = 1e9;  // of the tags found, 8-bit grey levels
};

PhotoMatch matchPhotos(bool libapriltag_decoder) {
  const CalibrationTarget target =
      parseTarget("{target_type: aprilgrid, tagCols: 2, tagRows: 1, tagSize: 0.1, "
                  "tagSpacing: 0.3}", "tag36h11");
  // The settings the expected detections were made with.
  DetectorOptions options;
  options.quad_decimate = 1.0;
  options.refine_edges = false;
  const TargetDetector detector(target, options);
  PhotoMatch m;
  for (const std::string& photo : imagesIn(kReal + "/apriltag_photos")) {
    const std::vector<ExpectedTag> expected =
        readExpectedTags(photo.substr(0, photo.size() - 4) + ".txt");
    const cv::Mat image = libapriltag_decoder ? decodeLikeLibapriltag(photo)
                                              : cv::imread(photo, cv::IMREAD_GRAYSCALE);
    std::vector<TagDetection> tags = detector.detectTags(image);
    // The expected corners are libapriltag's, whose pixel centres lie at +0.5.
    for (TagDetection& t : tags) {
      for (Pixel& p : t.corners) p += Pixel(0.5, 0.5);
    }
    for (const ExpectedTag& want : expected) {
      double best = 1e9;
      for (const TagDetection& got : tags) {
        if (got.id != want.id) continue;
        double err = 0;
        for (int k = 0; k < 4; ++k) err = std::max(err, (got.corners[k] - want.corners[k]).norm());
        best = std::min(best, err);
      }
      if (best > 1.0) ++m.unmatched;
      else m.worst_px = std::max(m.worst_px, best);
      if (best < 1e-3) ++m.exact;
    }
    for (const TagDetection& t : tags) m.least_margin = std::min(m.least_margin, t.decision_margin);
    m.found += tags.size();
    m.expected += expected.size();
  }
  std::printf("apriltag photos, %s decoder: %zu tags found, %zu expected, %zu not matched, %zu "
              "within 1e-3 px, worst corner %.4f px from libapriltag's, least decision margin "
              "%.1f\n", libapriltag_decoder ? "libapriltag's" : "OpenCV's", m.found, m.expected,
              m.unmatched, m.exact, m.worst_px, m.least_margin);
  return m;
}

TEST(TargetAprilTagPhotos, SameImageGivesLibapriltagsCorners) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/apriltag_photos");
  ASSERT_EQ(imagesIn(kReal + "/apriltag_photos").size(), 3u)
      << "missing " << kReal << "/apriltag_photos";
  const PhotoMatch m = matchPhotos(true);
  EXPECT_EQ(m.expected, 47u);
  EXPECT_EQ(m.found, 47u);
  EXPECT_EQ(m.unmatched, 0u);
  // 44 of 47 to the files' 4 decimals; the other three by 0.012, 0.11 and 0.14 px, which is
  // libapriltag 3.3 against the newer release that wrote the files (its own test allows 0.1 px
  // in each coordinate).
  EXPECT_GE(m.exact, 44u);
  EXPECT_LT(m.worst_px, 0.15);
  // The default min_decision_margin keeps every one of these real tags.
  EXPECT_GT(m.least_margin, DetectorOptions().min_decision_margin);
}

TEST(TargetAprilTagPhotos, OpenCvsJpegDecoderMovesCornersByLittle) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/apriltag_photos");
  ASSERT_EQ(imagesIn(kReal + "/apriltag_photos").size(), 3u);
  const PhotoMatch m = matchPhotos(false);
  EXPECT_EQ(m.found, 47u);
  EXPECT_EQ(m.unmatched, 0u);
  // libjpeg's and libapriltag's decoders differ by a grey level here and there.
  EXPECT_GE(m.exact, 33u);
  EXPECT_LT(m.worst_px, 0.2);
}

// --- real checkerboard photos --------------------------------------------------------------------

struct SetResult {
  int images = 0, complete = 0, usable = 0;
  std::set<std::string> blurred;  // file names
  // Views whose corners turn the wrong way: with v down, x (along a row) then y (along a
  // column) must turn clockwise, as x right and y up do, the printed face towards the camera.
  int mirrored = 0;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::vector<cv::Point3f>> object_points;
  cv::Size size;
};

SetResult detectSet(const std::string& dir, const std::string& target_file,
                    const DetectorOptions& options = {}) {
  const CalibrationTarget target = loadTarget(kTargets + target_file);
  const TargetDetector detector(target, options);
  const size_t corners = targetPoints(target).size();
  SetResult r;
  for (const std::string& path : imagesIn(dir)) {
    const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
    const TargetDetection d = detector.detect(image, path);
    ++r.images;
    r.size = image.size();
    if (d.size() == corners) ++r.complete;
    std::printf("  %s: %zu corners, sharpness %.3f / px%s%s\n", nameOf(path).c_str(), d.size(),
                d.sharpness_per_px, d.usable() ? "" : ", rejected: ", d.rejection.c_str());
    if (d.rejection.rfind("blurred", 0) == 0) r.blurred.insert(nameOf(path));
    if (d.size() == corners) {
      const int cols = target.boards[0].cols;
      const Pixel x = d.pixels[cols - 1] - d.pixels[0], y = d.pixels[corners - cols] - d.pixels[0];
      if (x.x() * y.y() - x.y() * y.x() > 0) ++r.mirrored;
    }
    if (!d.usable()) continue;
    ++r.usable;
    r.image_points.emplace_back();
    r.object_points.emplace_back();
    for (size_t i = 0; i < d.size(); ++i) {
      r.image_points.back().emplace_back(d.pixels[i].x(), d.pixels[i].y());
      r.object_points.back().emplace_back(d.points[i].x(), d.points[i].y(), d.points[i].z());
    }
  }
  return r;
}

// The corners' RMS reprojection error after OpenCV calibrates the camera from them.
double calibrationRms(const SetResult& r) {
  if (r.usable < 3) return 1e9;
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  return cv::calibrateCamera(r.object_points, r.image_points, r.size, K, dist, rvecs, tvecs);
}

DetectorOptions withMethod(DetectorOptions::CheckerboardMethod method) {
  DetectorOptions o;
  o.checkerboard_method = method;
  return o;
}
using Method = DetectorOptions::CheckerboardMethod;

// 14 views of a vertical board, the last with the board cut off by the image's edge. Beside it
// lies a ChArUco-like board, which the sector-based finder stumbles on.
TEST(TargetCheckerboardReal, StripeOnCheckerboard) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/stripe_on_checkerboard/images");
  const std::string dir = kReal + "/stripe_on_checkerboard/images";
  const SetResult r = detectSet(dir, "checkerboard_stripe.yaml");
  ASSERT_EQ(r.images, 14) << "missing " << dir;
  const double rms = calibrationRms(r);
  std::printf("stripe_on_checkerboard: %d of %d with all 77 corners, %d usable, calibration RMS "
              "%.3f px\n", r.complete, r.images, r.usable, rms);
  EXPECT_GE(r.complete, 13);
  EXPECT_GE(r.usable, 13);
  EXPECT_EQ(r.mirrored, 0);
  EXPECT_LT(rms, 0.25);  // measured 0.210

  const SetResult sb =
      detectSet(dir, "checkerboard_stripe.yaml", withMethod(Method::kSectorBased));
  const SetResult classic =
      detectSet(dir, "checkerboard_stripe.yaml", withMethod(Method::kClassic));
  std::printf("stripe_on_checkerboard: sector-based alone %d, classic alone %d\n", sb.complete,
              classic.complete);
  EXPECT_GE(sb.complete, 6);
  EXPECT_GE(classic.complete, 13);
}

// 27 views of a board held up for calibration.
TEST(TargetCheckerboardReal, GreenLaserDesktopCameraCalib) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/green_laser_desktop/camera_calib");
  const std::string dir = kReal + "/green_laser_desktop/camera_calib";
  const SetResult r = detectSet(dir, "checkerboard_green_desktop.yaml");
  ASSERT_EQ(r.images, 27) << "missing " << dir;
  const double rms = calibrationRms(r);
  std::printf("green_laser_desktop/camera_calib: %d of %d with all 48 corners, %d usable, "
              "calibration RMS %.3f px\n", r.complete, r.images, r.usable, rms);
  EXPECT_GE(r.complete, 27);
  EXPECT_GE(r.usable, 27);
  EXPECT_EQ(r.mirrored, 0);
  EXPECT_LT(rms, 0.15);  // measured 0.124
}

// 31 views of a hand-held board under a laser line; in 7 the board runs out of the image, and
// in Image115 and Image131 it moves during the exposure.
TEST(TargetCheckerboardReal, GreenLaserDesktopLaserCalib) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/green_laser_desktop/laser_calib");
  const std::string dir = kReal + "/green_laser_desktop/laser_calib";
  const SetResult r = detectSet(dir, "checkerboard_green_desktop.yaml");
  ASSERT_EQ(r.images, 31) << "missing " << dir;
  const double rms = calibrationRms(r);
  std::printf("green_laser_desktop/laser_calib: %d of %d with all 48 corners, %d usable, "
              "calibration RMS %.3f px\n", r.complete, r.images, r.usable, rms);
  EXPECT_GE(r.complete, 24);
  EXPECT_EQ(r.mirrored, 0);
  EXPECT_EQ(r.blurred, (std::set<std::string>{"Image115.jpg", "Image131.jpg"}));
  EXPECT_GE(r.usable, 22);
  EXPECT_LT(rms, 0.17);  // measured 0.135; 0.197 with the two blurred views
}

// --- corners exported by yac for EuRoC ----------------------------------------------------------

const std::string kEurocCorners = kReal + "/euroc_aprilgrid_corners/cam0";

TEST(TargetCornerCsv, EurocCornersMatchOurGridGeometry) {
  SCANNER_NEEDS_REAL_DATA(kEurocCorners);
  const CalibrationTarget target = loadTarget(kTargets + "aprilgrid_6x6_88mm.yaml");
  std::map<int, Point3> ours;
  for (const TargetPoint& p : targetPoints(target)) ours[p.id] = p.position;
  const std::vector<TargetDetection> views = readCornerCsvDirectory(kEurocCorners);
  ASSERT_EQ(views.size(), 288u);
  size_t corners = 0, clockwise_tags = 0, tags = 0, empty = 0;
  double worst_m = 0;
  for (const TargetDetection& v : views) {
    // Frames where yac found no tag have a header only.
    if (v.empty()) {
      ++empty;
      EXPECT_EQ(v.rejection, "no target found: the corner CSV has no corners");
      continue;
    }
    EXPECT_TRUE(v.usable()) << v.source << ": " << v.rejection;
    EXPECT_GT(v.stamp_ns, 1404733400000000000LL);
    EXPECT_EQ(std::to_string(v.stamp_ns) + ".csv", nameOf(v.source));
    EXPECT_TRUE(std::is_sorted(v.point_ids.begin(), v.point_ids.end()));
    for (size_t i = 0; i < v.size(); ++i) {
      ASSERT_EQ(ours.count(v.point_ids[i]), 1u) << v.source;
      worst_m = std::max(worst_m, (v.points[i] - ours[v.point_ids[i]]).norm());
    }
    corners += v.size();
    // Corners 0..3 of a tag run counter-clockwise on the screen (v down): negative area.
    for (size_t i = 0; i + 3 < v.size(); ++i) {
      if (v.point_ids[i] % 4 != 0 || v.point_ids[i + 3] != v.point_ids[i] + 3) continue;
      double area = 0;
      for (int k = 0; k < 4; ++k) {
        const Pixel& a = v.pixels[i + k];
        const Pixel& b = v.pixels[i + (k + 1) % 4];
        area += a.x() * b.y() - b.x() * a.y();
      }
      ++tags;
      if (area > 0) ++clockwise_tags;
    }
  }
  std::printf("EuRoC corner CSVs: %zu files (%zu without corners), %zu corners, %zu whole tags, "
              "worst point %.2g m\n", views.size(), empty, corners, tags, worst_m);
  EXPECT_LT(worst_m, 1e-6);
  EXPECT_GT(corners, 288u * 8);
  EXPECT_EQ(clockwise_tags, 0u);
  EXPECT_TRUE(std::is_sorted(views.begin(), views.end(), [](const auto& a, const auto& b) {
    return a.source < b.source;
  }));

  const CalibrationTarget from_csv = aprilGridFromCornerCsv(views.front().source);
  ASSERT_EQ(from_csv.boards.size(), 1u);
  EXPECT_EQ(from_csv.boards[0].cols, 6);
  EXPECT_EQ(from_csv.boards[0].rows, 6);
  EXPECT_DOUBLE_EQ(from_csv.boards[0].tag_size_m, 0.088);
  EXPECT_DOUBLE_EQ(from_csv.boards[0].tag_spacing, 0.3);
}

class TargetCornerCsvErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/scanner_test_corner_csv";
    fs::create_directories(dir_);
  }
  // The ConfigError text of reading a CSV with these lines.
  std::string errorOf(const std::string& name, const std::vector<std::string>& lines) {
    const std::string path = dir_ + "/" + name;
    std::ofstream out(path);
    for (const std::string& line : lines) out << line << "\n";
    out.close();
    try {
      readCornerCsv(path);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  }
  std::string dir_;
  const std::string header_ =
      "#ts,tag_rows,tag_cols,tag_size,tag_spacing,kp_x,kp_y,p_x,p_y,p_z,tag_id,corner_idx";
  const std::string row_ = "1000,6,6,0.088000,0.300000,175.98,336.82,0.000000,0.000000,0,0,";
};

TEST_F(TargetCornerCsvErrors, EachNamesTheFileAndLine) {
  EXPECT_EQ(errorOf("ok.csv", {header_, row_ + "0", row_ + "1"}), "no error");
  const std::string header = errorOf("header.csv", {"ts,rows,cols", row_ + "0"});
  EXPECT_NE(header.find("header.csv: line 1: the header is 'ts,rows,cols'"), std::string::npos)
      << header;
  const std::string short_line = errorOf("short.csv", {header_, row_ + "0", "1000,6,6,0.088"});
  EXPECT_NE(short_line.find("short.csv: line 3: has 4 fields, not the header's 12"),
            std::string::npos) << short_line;
  const std::string word = errorOf("word.csv", {header_, row_ + "x1"});
  EXPECT_NE(word.find("word.csv: line 2: corner_idx is 'x1', not an integer"), std::string::npos)
      << word;
  const std::string nan = errorOf("nan.csv", {header_, "1000,6,6,0.088,0.3,1.5e,2,0,0,0,0,0"});
  EXPECT_NE(nan.find("line 2: kp_x is '1.5e', not a number"), std::string::npos) << nan;
  const std::string corner = errorOf("corner.csv", {header_, row_ + "4"});
  EXPECT_NE(corner.find("line 2: corner_idx is 4"), std::string::npos) << corner;
  const std::string twice = errorOf("twice.csv", {header_, row_ + "1", row_ + "1"});
  EXPECT_NE(twice.find("line 3: tag 0 corner 1 was given already on line 2"), std::string::npos)
      << twice;
  const std::string grid =
      errorOf("grid.csv", {header_, row_ + "0", "1000,6,7,0.088,0.3,1,2,0,0,0,0,1"});
  EXPECT_NE(grid.find("line 3: ts, tag_rows, tag_cols"), std::string::npos) << grid;
  EXPECT_NE(errorOf("empty.csv", {}).find("empty.csv: is empty"), std::string::npos);
  EXPECT_THROW(readCornerCsv(dir_ + "/none.csv"), ConfigError);
  EXPECT_THROW(readCornerCsvDirectory(dir_ + "/none"), ConfigError);
}

TEST_F(TargetCornerCsvErrors, HeaderOnlyIsAnEmptyRejectedView) {
  errorOf("header_only.csv", {header_});
  const TargetDetection d = readCornerCsv(dir_ + "/header_only.csv");
  EXPECT_TRUE(d.empty());
  EXPECT_EQ(d.rejection, "no target found: the corner CSV has no corners");
  errorOf("one_tag.csv", {header_, row_ + "0", row_ + "1", row_ + "2", row_ + "3"});
  EXPECT_EQ(readCornerCsv(dir_ + "/one_tag.csv").rejection, "too few corners: 4 of at least 8");
  EXPECT_TRUE(readCornerCsv(dir_ + "/one_tag.csv", 4).usable());
  EXPECT_THROW(aprilGridFromCornerCsv(dir_ + "/header_only.csv"), ConfigError);
}

// --- target files --------------------------------------------------------------------------------

TEST(TargetFiles, ShippedTargetsLoad) {
  const CalibrationTarget grid = loadTarget(kTargets + "aprilgrid_6x6_88mm.yaml");
  EXPECT_EQ(targetPoints(grid).size(), 144u);
  EXPECT_EQ(targetPoints(loadTarget(kTargets + "checkerboard_stripe.yaml")).size(), 77u);
  const std::vector<TargetPoint> green =
      targetPoints(loadTarget(kTargets + "checkerboard_green_desktop.yaml"));
  ASSERT_EQ(green.size(), 48u);
  EXPECT_NEAR(green[47].position.x(), 7 * 0.040, 1e-12);  // corner (row 5, col 7)
  EXPECT_NEAR(green[47].position.y(), 5 * 0.040, 1e-12);
}

// The ConfigError text of parsing a target.
std::string targetError(const std::string& yaml) {
  try {
    parseTarget(yaml, "bad.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

const char kFixtureSquare[] =
    "[[0, 0, 0], [0.05, 0, 0], [0.05, 0.05, 0], [0, 0.05, 0]]";

std::string fixture(const std::string& corners_of_tag_2) {
  return "{target_type: apriltag_fixture, tags: [{id: 1, corners: " + std::string(kFixtureSquare) +
         "}, {id: 2, corners: " + corners_of_tag_2 + "}]}";
}

TEST(TargetFiles, BadTargetsNameTheKey) {
  const std::string grid = "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSpacing: 0.3\n";
  EXPECT_EQ(targetError(grid + "tagSize: 0.088\n"), "no error");
  const std::string typo = targetError(grid + "tagSzie: 0.088\ntagSize: 0.088\n");
  EXPECT_NE(typo.find("tagSzie"), std::string::npos) << typo;
  const std::string missing = targetError(grid);
  EXPECT_NE(missing.find("'tagSize' is missing"), std::string::npos) << missing;
  const std::string small = targetError(
      "{target_type: checkerboard, targetCols: 2, targetRows: 2, rowSpacingMeters: 0.02, "
      "colSpacingMeters: 0.02}");
  EXPECT_NE(small.find("'targetCols'"), std::string::npos) << small;
  EXPECT_NE(small.find("at least 3; got 2 x 2"), std::string::npos) << small;
  const std::string twice = targetError(R"(
target_type: apriltag_l_target
boards:
  - {tagCols: 2, tagRows: 2, tagSize: 0.05, tagSpacing: 0.3}
  - {tagCols: 2, tagRows: 2, tagSize: 0.05, tagSpacing: 0.3, rpy_deg: [90, 0, 0]}
)");
  EXPECT_NE(twice.find("'boards'"), std::string::npos) << twice;
  EXPECT_NE(twice.find("tag id 0 is used twice"), std::string::npos) << twice;
  EXPECT_EQ(targetError(fixture("[[0, 0, 0.1], [0.05, 0, 0.1], [0.05, 0.05, 0.1], "
                                "[0, 0.05, 0.1]]")), "no error");
  // Corners out of order (a bow tie), and a rhombus with equal sides.
  const std::string order = targetError(fixture("[[0, 0, 0.1], [0.05, 0.05, 0.1], "
                                                "[0.05, 0, 0.1], [0, 0.05, 0.1]]"));
  EXPECT_NE(order.find("'tags[1].corners'"), std::string::npos) << order;
  EXPECT_NE(order.find("do not form a square"), std::string::npos) << order;
  const std::string rhombus = targetError(fixture("[[0, 0, 0.1], [0.05, 0, 0.1], "
                                                  "[0.075, 0.0433, 0.1], [0.025, 0.0433, 0.1]]"));
  EXPECT_NE(rhombus.find("'tags[1].corners'"), std::string::npos) << rhombus;
  const std::string word = targetError(fixture("[[0, 0, 0.1], [0.05, 0, 0.1], "
                                               "[0.05, 0.05, 0.1], [0, 0.05, a]]"));
  EXPECT_NE(word.find("'tags[1].corners'"), std::string::npos) << word;
  EXPECT_NE(word.find("not a number"), std::string::npos) << word;
  // tag16h5 has 30 tags; a 6 x 6 grid needs 36.
  const std::string family = targetError(grid + "tagSize: 0.088\ntagFamily: tag16h5\n");
  EXPECT_NE(family.find("'tagCols'"), std::string::npos) << family;
  EXPECT_NE(family.find("has only ids 0..29"), std::string::npos) << family;
}

TEST(TargetDetectorOptions, ImpossibleOptionsAreNamed) {
  const CalibrationTarget grid = loadTarget(kTargets + "aprilgrid_6x6_88mm.yaml");
  DetectorOptions o;
  o.quad_decimate = 0.5;
  try {
    TargetDetector detector(grid, o);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("quad_decimate"), std::string::npos) << e.what();
  }
  EXPECT_THROW(TargetDetector(loadTarget(kTargets + "checkerboard_stripe.yaml"))
                   .detectTags(cv::Mat(10, 10, CV_8UC1)),
               std::logic_error);
}

// The detector's table of tag widths agrees with libapriltag's families (it throws if not).
TEST(TargetDetectorOptions, EveryFamilyParseTargetAcceptsHasADetector) {
  for (const std::string family : {"tag36h11", "tag25h9", "tag16h5", "tagStandard41h12"}) {
    const CalibrationTarget target = parseTarget(
        "{target_type: aprilgrid, tagCols: 2, tagRows: 1, tagSize: 0.1, tagSpacing: 0.3, "
        "tagFamily: " + family + "}", family);
    EXPECT_NO_THROW(TargetDetector detector(target)) << family;
  }
}

}  // namespace
}  // namespace scanner
