// The calibration solvers on other people's real data (../shared/data/real/README.md): camera
// intrinsics from checkerboard photos and from AprilGrid corner detections, compared with
// OpenCV's calibrateCamera on the same corners, and laser planes from the line on the boards.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "scanner/core/camera_calibration.h"
#include "scanner/core/laser_calibration.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/target_detection.h"
#include "../support/image_files.h"
#include "../support/real_data.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

const std::string kReal = std::string(SCANNER_SHARED_DATA) + "/real";
const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

using test_support::imagesIn;

// Every image of a folder through the detector, once per test suite.
struct Views {
  CalibrationTarget target;
  std::vector<cv::Mat> images;
  std::vector<TargetDetection> detections;
  int width = 0, height = 0;
};

Views detectAll(const std::string& target_file, const std::string& dir) {
  Views v;
  v.target = loadTarget(target_file);
  const TargetDetector detector(v.target);
  for (const std::string& file : imagesIn(dir)) {
    v.images.push_back(cv::imread(file, cv::IMREAD_UNCHANGED));
    v.width = v.images.back().cols;
    v.height = v.images.back().rows;
    v.detections.push_back(detector.detect(v.images.back(), file));
  }
  return v;
}

class StripeOnCheckerboard : public ::testing::Test {
 protected:
  void SetUp() override { SCANNER_NEEDS_REAL_DATA(kReal + "/stripe_on_checkerboard/images"); }
  static void SetUpTestSuite() {
    if (!std::filesystem::exists(kReal + "/stripe_on_checkerboard/images")) return;
    views_ = new Views(detectAll(kConfig + "/targets/checkerboard_stripe.yaml",
                                 kReal + "/stripe_on_checkerboard/images"));
    result_ = new CameraCalibrationResult(
        calibrateCamera(views_->detections, views_->width, views_->height));
  }
  static void TearDownTestSuite() {
    delete views_;
    delete result_;
  }
  static Views* views_;
  static CameraCalibrationResult* result_;
};
Views* StripeOnCheckerboard::views_ = nullptr;
CameraCalibrationResult* StripeOnCheckerboard::result_ = nullptr;

TEST_F(StripeOnCheckerboard, CameraAgreesWithOpenCv) {
  const CameraCalibrationResult& r = *result_;
  ASSERT_TRUE(r.usable) << r.error;
  // 13 of the 14 photos show the whole board (the 14th is cut by the image edge).
  EXPECT_EQ(r.views_used, 13);
  EXPECT_NE(r.views[13].rejection.find("no target found"), std::string::npos);
  EXPECT_LT(r.rms_px, 0.22);  // measured 0.188
  const OpenCvCalibration opencv =
      openCvCalibration(views_->detections, r, views_->width, views_->height);
  const Intrinsics& cv = opencv.intrinsics;
  // Measured: fx 819.54 +- 0.34 against OpenCV's 818.89 (OpenCV keeps the outlier corners that
  // we remove, RMS 0.211 px).
  EXPECT_NEAR(r.intrinsics.fx, cv.fx, 3 * r.stddev[0] + 0.2);
  EXPECT_NEAR(r.intrinsics.fy, cv.fy, 3 * r.stddev[1] + 0.2);
  EXPECT_NEAR(r.intrinsics.cx, cv.cx, 3 * r.stddev[2] + 0.2);
  EXPECT_NEAR(r.intrinsics.cy, cv.cy, 3 * r.stddev[3] + 0.3);
  EXPECT_LE(r.rms_px, opencv.rms_px);
}

TEST_F(StripeOnCheckerboard, LaserPlaneFitsTheLineOnEveryBoard) {
  ASSERT_TRUE(result_->usable);
  const CameraModel camera(result_->intrinsics);
  const LineExtractor extractor(
      loadLineExtractorOptions(kConfig + "/line_extractor_red_turntable.yaml"));
  std::vector<LaserViewPoints> views;
  for (size_t v = 0; v < views_->detections.size(); ++v) {
    if (!result_->views[v].used) continue;
    std::vector<Pixel> centres;
    for (const LinePolyline& line : extractor.extract(views_->images[v], "bgr8").lines) {
      for (const LinePoint& p : line.points) centres.emplace_back(p.u, p.v);
    }
    const std::optional<Rigid3> pose = estimateTargetPose(camera, views_->detections[v]);
    ASSERT_TRUE(pose) << views_->detections[v].source;
    views.push_back(laserPointsOnTarget(camera, views_->target, *pose, centres));
  }
  const LaserPlaneResult fit = fitLaserPlane(views);
  ASSERT_TRUE(fit.usable) << fit.error;
  EXPECT_EQ(fit.views_used, 13);
  EXPECT_GT(fit.inliers, 4500);        // measured 5002
  EXPECT_LT(fit.rms_m, 0.00015);       // measured 0.114 mm
  EXPECT_LT(fit.stddev[0], 0.01);      // deg
  // The sheet passes about 12 cm from the camera centre, on its right (+x).
  EXPECT_NEAR(fit.plane.d, 0.123, 0.01);
  EXPECT_GT(fit.plane.normal.x(), 0.8);
}

TEST(GreenLaserDesktop, CameraFromTheChessboardAndTheLaserPlaneFromTheHandHeldBoard) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/green_laser_desktop");
  const Views views = detectAll(kConfig + "/targets/checkerboard_green_desktop.yaml",
                                kReal + "/green_laser_desktop/camera_calib");
  const CameraCalibrationResult r = calibrateCamera(views.detections, views.width, views.height);
  ASSERT_TRUE(r.usable) << r.error;
  EXPECT_EQ(r.views_used, 27);
  EXPECT_LT(r.rms_px, 0.16);  // measured 0.124
  const Intrinsics cv =
      openCvCalibration(views.detections, r, views.width, views.height).intrinsics;
  EXPECT_NEAR(r.intrinsics.fx, cv.fx, 3 * r.stddev[0] + 0.2);
  EXPECT_NEAR(r.intrinsics.cy, cv.cy, 3 * r.stddev[3] + 0.2);

  // The laser line falls on the board's wide white border, beyond the squares: a margin of
  // 110 mm (under 3 squares) keeps it and stays on the board.
  const Views laser = detectAll(kConfig + "/targets/checkerboard_green_desktop.yaml",
                                kReal + "/green_laser_desktop/laser_calib");
  const CameraModel camera(r.intrinsics);
  const LineExtractor extractor(
      loadLineExtractorOptions(kConfig + "/line_extractor_green_desktop.yaml"));
  std::vector<LaserViewPoints> points;
  int blurred = 0;
  for (size_t v = 0; v < laser.detections.size(); ++v) {
    if (!laser.detections[v].usable()) {
      blurred += laser.detections[v].rejection.rfind("blurred", 0) == 0;
      continue;
    }
    const std::optional<Rigid3> pose = estimateTargetPose(camera, laser.detections[v]);
    if (!pose) continue;
    std::vector<Pixel> centres;
    for (const LinePolyline& line : extractor.extract(laser.images[v], "bgr8").lines) {
      for (const LinePoint& p : line.points) centres.emplace_back(p.u, p.v);
    }
    points.push_back(laserPointsOnTarget(camera, laser.target, *pose, centres, 0.110));
  }
  EXPECT_EQ(blurred, 2);  // Image115 and Image131 show motion blur
  const LaserPlaneResult fit = fitLaserPlane(points);
  ASSERT_TRUE(fit.usable) << fit.error;
  EXPECT_GE(fit.views_used, 20);     // measured 21
  EXPECT_GT(fit.inliers, 5000);      // measured 5911
  EXPECT_LT(fit.rms_m, 0.0006);      // measured 0.50 mm: 640x480 JPEG, a hand-held board
}

TEST(EurocAprilGrid, CameraFromCornerDetectionsMatchesThePublishedCalibration) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/euroc_aprilgrid_corners/cam0");
  const std::vector<TargetDetection> views =
      readCornerCsvDirectory(kReal + "/euroc_aprilgrid_corners/cam0");
  ASSERT_EQ(views.size(), 288u);
  const CameraCalibrationResult r = calibrateCamera(views, 752, 480);
  ASSERT_TRUE(r.usable) << r.error;
  // The 4 files without corners are rejected, and say so.
  int empty = 0;
  for (const ViewReport& v : r.views) empty += v.rejection.find("no target") != std::string::npos;
  EXPECT_EQ(empty, 4);
  EXPECT_LT(r.rms_px, 0.45);  // measured 0.411 px over 35,240 corners, 87 outliers removed
  // EuRoC's published cam0 calibration (Kalibr on the whole sequence with its own detector,
  // pinhole-radtan): fu 458.654, fv 457.296, cu 367.215, cv 248.375, k1 -0.2834, k2 0.0740.
  // These 288 frames of yac's detections give fx 459.69, cx 359.96, k1 -0.312 (OpenCV on the
  // same corners, measured once since it takes minutes: fx 461.14, cx 363.08, k1 -0.291): the
  // focal lengths agree within 0.5 %, the principal point within 8 px.
  EXPECT_NEAR(r.intrinsics.fx, 458.654, 0.005 * 458.654);
  EXPECT_NEAR(r.intrinsics.fy, 457.296, 0.005 * 457.296);
  EXPECT_NEAR(r.intrinsics.cx, 367.215, 8.0);
  EXPECT_NEAR(r.intrinsics.cy, 248.375, 8.0);
  EXPECT_NEAR(r.intrinsics.distortion[0], -0.2834, 0.04);
  EXPECT_NEAR(r.intrinsics.distortion[1], 0.0740, 0.04);
  // And the uncertainties say how well these views pin it down.
  EXPECT_LT(r.stddev[0], 0.5);
  EXPECT_LT(r.stddev[2], 0.3);
}

}  // namespace
}  // namespace scanner
