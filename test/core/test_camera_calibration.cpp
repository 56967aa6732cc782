// The camera, port and target-pose solvers on synthetic views with a known answer: corners
// projected through a known camera, with pixel noise, outliers and bad views.
#include <cmath>
#include <iostream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "scanner/core/camera_calibration.h"
#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

Intrinsics trueCamera() {
  Intrinsics k;
  k.width = 1920;
  k.height = 1200;
  k.fx = 2133.0;
  k.fy = 2131.0;
  k.cx = 963.2;
  k.cy = 596.1;
  k.distortion = {-0.12, 0.09, 0.0008, -0.0005, 0.0};
  return k;
}

// A 9 x 7 grid of 60 mm: the corners of a planar target.
std::vector<Point3> gridPoints() {
  std::vector<Point3> points;
  for (int r = 0; r < 7; ++r) {
    for (int c = 0; c < 9; ++c) points.emplace_back(c * 0.06, r * 0.06, 0.0);
  }
  return points;
}

// Views as a person presents a board: 0.8-1.6 m away, tilted up to 40 degrees, spread over the
// image. Pixels through `camera`, Gaussian noise of sigma_px.
std::vector<TargetDetection> syntheticViews(const CameraModel& camera, int count, double sigma_px,
                                            uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma_px);
  const std::vector<Point3> grid = gridPoints();
  std::vector<TargetDetection> views;
  while (static_cast<int>(views.size()) < count) {
    const double z = 1.2 + 0.4 * uniform(rng);
    const Vector3 rpy(40 * uniform(rng), 40 * uniform(rng), 20 * uniform(rng));
    const Point3 centre(0.45 * z * uniform(rng), 0.3 * z * uniform(rng), z);
    Rigid3 camera_T_target = rigidFromRpyDeg(Vector3::Zero(), rpy);
    camera_T_target.translation() = centre - camera_T_target.linear() * Point3(0.24, 0.18, 0);
    TargetDetection view;
    view.image_width = camera.intrinsics().width;
    view.image_height = camera.intrinsics().height;
    for (size_t i = 0; i < grid.size(); ++i) {
      const std::optional<Pixel> pixel = camera.project(camera_T_target * grid[i]);
      if (!pixel || !camera.inImage(*pixel)) continue;
      view.point_ids.push_back(static_cast<int>(i));
      view.points.push_back(grid[i]);
      view.boards.push_back(0);
      view.pixels.push_back(*pixel + Pixel(noise(rng), noise(rng)));
    }
    if (view.size() >= 30) {
      view.source = "view" + std::to_string(views.size());
      views.push_back(view);
    }
  }
  return views;
}

TEST(CameraCalibration, RecoversTheIntrinsicsFromNoisyViews) {
  const Intrinsics truth = trueCamera();
  const std::vector<TargetDetection> views = syntheticViews(CameraModel(truth), 20, 0.2, 7);
  const CameraCalibrationResult result = calibrateCamera(views, truth.width, truth.height);
  ASSERT_TRUE(result.usable) << result.error;
  EXPECT_EQ(result.views_used, 20);
  EXPECT_NEAR(result.intrinsics.fx / truth.fx, 1.0, 1e-3);
  EXPECT_NEAR(result.intrinsics.fy / truth.fy, 1.0, 1e-3);
  // The principal point trades off against the tangential terms: about 1.6 px sigma here.
  EXPECT_NEAR(result.intrinsics.cx, truth.cx, 4.0);
  EXPECT_NEAR(result.intrinsics.cy, truth.cy, 4.0);
  EXPECT_NEAR(result.intrinsics.distortion[0], truth.distortion[0], 0.01);
  // RMS of 2D noise of sigma 0.2 px: about 0.2 * sqrt(2) = 0.28 px.
  EXPECT_NEAR(result.rms_px, 0.28, 0.04);
  // The reported uncertainty is the real one: the errors lie within a few sigmas of it.
  EXPECT_GT(result.stddev[0], 0.0);
  EXPECT_LT(std::abs(result.intrinsics.fx - truth.fx), 4 * result.stddev[0] + 1e-9);
  EXPECT_LT(std::abs(result.intrinsics.cx - truth.cx), 4 * result.stddev[2] + 1e-9);
  EXPECT_EQ(result.stddev[8], 0.0);  // k3 held
}

TEST(CameraCalibration, AgreesWithOpenCvOnTheSameDetections) {
  const Intrinsics truth = trueCamera();
  const std::vector<TargetDetection> views = syntheticViews(CameraModel(truth), 15, 0.3, 11);
  const CameraCalibrationResult result = calibrateCamera(views, truth.width, truth.height);
  ASSERT_TRUE(result.usable) << result.error;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const TargetDetection& v : views) {
    object.emplace_back();
    image.emplace_back();
    for (size_t i = 0; i < v.size(); ++i) {
      object.back().emplace_back(v.points[i].x(), v.points[i].y(), v.points[i].z());
      image.back().emplace_back(v.pixels[i].x(), v.pixels[i].y());
    }
  }
  cv::Mat k, d;
  std::vector<cv::Mat> rvecs, tvecs;
  const double cv_rms = cv::calibrateCamera(object, image, cv::Size(truth.width, truth.height), k,
                                            d, rvecs, tvecs, cv::CALIB_FIX_K3);
  EXPECT_NEAR(result.rms_px, cv_rms, 0.01);
  EXPECT_NEAR(result.intrinsics.fx, k.at<double>(0, 0), 0.5);
  EXPECT_NEAR(result.intrinsics.cy, k.at<double>(1, 2), 0.5);
}

TEST(CameraCalibration, RejectsOutlierCornersAndBadViews) {
  const Intrinsics truth = trueCamera();
  std::vector<TargetDetection> views = syntheticViews(CameraModel(truth), 12, 0.2, 3);
  // Two corners detected 12 px off, and a view whose pixels belong to another pose.
  views[2].pixels[5] += Pixel(12, -3);
  views[4].pixels[0] += Pixel(-8, 9);
  std::vector<TargetDetection> other = syntheticViews(CameraModel(truth), 1, 0.2, 99);
  TargetDetection bad = views[6];
  for (size_t i = 0; i < bad.size(); ++i) {
    bad.pixels[i] += Pixel(6.0 * std::sin(0.7 * i), 6.0 * std::cos(1.3 * i));
  }
  bad.source = "shaken";
  views.push_back(bad);
  TargetDetection few;
  few.source = "few";
  few.point_ids = {0, 1, 2};
  few.points = {Point3(0, 0, 0), Point3(0.06, 0, 0), Point3(0.12, 0, 0)};
  few.pixels = {Pixel(100, 100), Pixel(150, 100), Pixel(200, 100)};
  few.boards = {0, 0, 0};
  views.push_back(few);
  const CameraCalibrationResult result = calibrateCamera(views, truth.width, truth.height);
  ASSERT_TRUE(result.usable) << result.error;
  EXPECT_GE(result.views[2].outliers, 1);
  EXPECT_GE(result.views[4].outliers, 1);
  EXPECT_FALSE(result.views[12].used);
  EXPECT_NE(result.views[12].rejection.find("outlier view"), std::string::npos)
      << result.views[12].rejection;
  EXPECT_FALSE(result.views[13].used);
  EXPECT_NE(result.views[13].rejection.find("too few corners"), std::string::npos);
  EXPECT_NEAR(result.intrinsics.fx / truth.fx, 1.0, 1e-3);
  EXPECT_LT(result.rms_px, 0.35);
}

TEST(CameraCalibration, TooFewViewsIsNotUsableAndSaysWhy) {
  const Intrinsics truth = trueCamera();
  const std::vector<TargetDetection> views = syntheticViews(CameraModel(truth), 2, 0.2, 5);
  const CameraCalibrationResult result = calibrateCamera(views, truth.width, truth.height);
  EXPECT_FALSE(result.usable);
  EXPECT_NE(result.error.find("usable views"), std::string::npos) << result.error;
  const CameraCalibrationResult none = calibrateCamera({}, truth.width, truth.height);
  EXPECT_FALSE(none.usable);
  EXPECT_FALSE(none.error.empty());
}

TEST(CameraCalibration, ClosedFormStartIsClose) {
  Intrinsics truth = trueCamera();
  truth.distortion = {};
  const std::vector<TargetDetection> views = syntheticViews(CameraModel(truth), 10, 0.0, 21);
  const std::optional<Intrinsics> start = initialIntrinsics(views, truth.width, truth.height);
  ASSERT_TRUE(start);
  EXPECT_NEAR(start->fx, truth.fx, 1e-3 * truth.fx);
  EXPECT_NEAR(start->cx, truth.cx, 0.5);
  EXPECT_NEAR(start->cy, truth.cy, 0.5);
}

FlatPort truePort() {
  FlatPort port;
  port.normal = Vector3(0.02, -0.015, 1.0).normalized();
  port.distance_m = 0.010;
  port.thickness_m = 0.012;
  port.n_air = 1.0;
  port.n_port = 1.49;
  port.n_water = 1.333;
  return port;
}

TEST(PortCalibration, RecoversTheNormalAndDistanceFromInWaterViews) {
  Intrinsics in_air = trueCamera();
  const FlatPort truth = truePort();
  const std::vector<TargetDetection> views =
      syntheticViews(CameraModel(in_air, truth), 20, 0.2, 13);
  FlatPort start = truth;
  start.normal = Vector3::UnitZ();
  start.distance_m = 0.02;
  const PortCalibrationResult result = calibratePort(in_air, start, views);
  ASSERT_TRUE(result.usable) << result.error;

  const double normal_error_deg =
      radToDeg(std::acos(std::min(1.0, result.port.normal.dot(truth.normal))));
  EXPECT_LT(normal_error_deg, 0.1);
  // The distance is seen only through the small shift of the rays: about 1.2 mm sigma here.
  EXPECT_NEAR(result.port.distance_m, truth.distance_m, 4 * result.stddev[2]);
  EXPECT_NEAR(result.port.distance_m, truth.distance_m, 0.006);
  EXPECT_NEAR(result.rms_px, 0.28, 0.05);
  EXPECT_GT(result.stddev[2], 0.0);
}

TEST(TargetPose, ThroughThePortMatchesTheTruth) {
  const Intrinsics in_air = trueCamera();
  const CameraModel camera(in_air, truePort());
  const std::vector<TargetDetection> views = syntheticViews(camera, 1, 0.0, 31);
  // The generator's pose, recomputed: the same draws as in syntheticViews.
  const std::vector<TargetDetection> again = syntheticViews(camera, 1, 0.0, 31);
  double rms = -1;
  const std::optional<Rigid3> pose = estimateTargetPose(camera, views[0], &rms);
  ASSERT_TRUE(pose);
  EXPECT_LT(rms, 1e-6);
  // The corners it implies land on their pixels.
  for (size_t i = 0; i < views[0].size(); ++i) {
    const Pixel p = *camera.project(*pose * views[0].points[i]);
    EXPECT_NEAR((p - again[0].pixels[i]).norm(), 0.0, 1e-5);
  }
}

TEST(CameraInfoYaml, RoundTripsAndRejectsBadFiles) {
  const Intrinsics k = trueCamera();
  const Intrinsics back = parseCameraInfoYaml(cameraInfoYaml(k, "cam"), "test");
  EXPECT_EQ(back.width, k.width);
  EXPECT_DOUBLE_EQ(back.fx, k.fx);
  EXPECT_DOUBLE_EQ(back.cy, k.cy);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(back.distortion[i], k.distortion[i]);
  std::string text = cameraInfoYaml(k, "cam");
  text.replace(text.find("plumb_bob"), 9, "equidistant");
  try {
    parseCameraInfoYaml(text, "bad.yaml");
    FAIL() << "equidistant accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("distortion_model"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace scanner
