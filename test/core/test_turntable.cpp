// The turntable reconstruction: the axis and angles files, placing points by angle on fixed
// numbers, the agreement metric on synthetic stripes with a known answer, the top's height and
// texture, and the real turntable_vase set reconstructed with our own calibration of
// stripe_on_checkerboard.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/camera_calibration.h"
#include "scanner/core/geometry.h"
#include "scanner/core/laser_calibration.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/target_detection.h"
#include "scanner/core/turntable.h"
#include "scanner/core/yaml_strict.h"
#include "../support/image_files.h"
#include "../support/real_data.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;
const std::string kReal = std::string(SCANNER_SHARED_DATA) + "/real";
const std::string kVase = kReal + "/turntable_vase";

// The ConfigError text of parsing `yaml`, or "" when it parses.
std::string axisError(const std::string& yaml) {
  try {
    parseTurntableAxis(yaml, "axis.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(TurntableAxisFile, TheAuthorsFileGivesAnOrthonormalFrameOnTheirAxis) {
  SCANNER_NEEDS_REAL_DATA(kVase);
  const TurntableAxis axis = loadTurntableAxis(kVase + "/turntable_axis.yaml");
  EXPECT_NEAR(axis.point_m.x(), -0.022423177, 1e-12);
  EXPECT_NEAR(axis.point_m.y(), 0.058515176, 1e-12);
  EXPECT_NEAR(axis.point_m.z(), 0.387462296, 1e-12);
  // The file's direction has norm 0.99981: normalised.
  EXPECT_NEAR(axis.direction.norm(), 1.0, 1e-12);
  EXPECT_NEAR(axis.direction.y(), -0.837516887 / 0.9998135682, 1e-9);
  const Eigen::Matrix3d& r = axis.camera_R_turntable;
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LT((r.col(2) - axis.direction).norm(), 1e-12);
  // x is the board's x (its first column, 0.994 long) made unit and perpendicular.
  EXPECT_GT(r.col(0).dot(Vector3(-0.707622635, -0.456474539, 0.528883197).normalized()), 0.9999);
}

TEST(TurntableAxisFile, ABadFileNamesTheKeyAndTheFix) {
  const std::string point = "axis_point_mm: [1, 2, 300]\n";
  EXPECT_EQ(axisError(point + "axis_direction: [0, -1, 0]\n"), "");
  std::string e = axisError(point);
  EXPECT_NE(e.find("'axis_direction'"), std::string::npos) << e;
  EXPECT_NE(e.find("is missing: give the axis direction"), std::string::npos) << e;
  e = axisError("axis_direction: [0, -1, 0]\n");
  EXPECT_NE(e.find("axis_point_mm"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -2, 0]\n");
  EXPECT_NE(e.find("'axis_direction'"), std::string::npos) << e;
  EXPECT_NE(e.find("norm is 2"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1]\n");
  EXPECT_NE(e.find("'axis_direction'"), std::string::npos) << e;
  EXPECT_NE(e.find("list of 3 numbers"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1, 0]\naxis_drection: [0, 1, 0]\n");
  EXPECT_NE(e.find("axis_drection"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1, 0]\n"
                        "board_rotation_image001_to_camera: [[1, 0, 0], [0, 0, -1], [0, 1, 0]]\n");
  EXPECT_EQ(e, "");
  e = axisError(point + "axis_direction: [0, -1, 0]\n"
                        "board_rotation_image001_to_camera: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n");
  EXPECT_NE(e.find("board_rotation_image001_to_camera"), std::string::npos) << e;
  EXPECT_NE(e.find("90 degrees from axis_direction"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1, 0]\n"
                        "board_rotation_image001_to_camera: [[1, 0], [0, 0, -1], [0, 1, 0]]\n");
  EXPECT_NE(e.find("3 rows of 3"), std::string::npos) << e;
  EXPECT_THROW(loadTurntableAxis("/nonexistent/axis.yaml"), ConfigError);
}

TEST(TurntableAnglesFile, RowsAndErrors) {
  const auto rows = parseTurntableAngles("image,angle_rad\na.png,0\nb.png, -0.25\n\n", "a.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].image, "b.png");
  EXPECT_DOUBLE_EQ(rows[1].angle_rad, -0.25);
  EXPECT_DOUBLE_EQ(turntableAngleOf(rows, "/some/folder/b.png"), -0.25);
  EXPECT_THROW(turntableAngleOf(rows, "c.png"), ConfigError);
  try {
    parseTurntableAngles("image,angle_rad\na.png,0\nb.png,zero\n", "a.csv");
    ADD_FAILURE() << "a bad number parsed";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3: 'angle_rad' is 'zero'"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(parseTurntableAngles("image,angle_deg\na.png,0\n", "a.csv"), ConfigError);
  EXPECT_THROW(parseTurntableAngles("image,angle_rad\na.png,0\na.png,1\n", "a.csv"), ConfigError);
  SCANNER_NEEDS_REAL_DATA(kVase);  // the rest reads the real set's file
  const auto real = loadTurntableAngles(kVase + "/turntable_angles.csv");
  ASSERT_EQ(real.size(), 72u);
  EXPECT_NEAR(real.back().angle_rad, -6.256182580, 1e-12);
}

// Axis 400 mm ahead of the camera, pointing up (camera -y): the turntable frame's x is the
// camera's x, its y = z x x the camera's z (away from the camera).
TurntableAxis uprightAxis() {
  return parseTurntableAxis("axis_point_mm: [10, 20, 400]\naxis_direction: [0, -1, 0]\n", "t");
}

TEST(TurntablePlacement, APointTurnsWithTheTableOnFixedNumbers) {
  const TurntableAxis axis = uprightAxis();
  EXPECT_LT((axis.camera_R_turntable.col(1) - Vector3::UnitZ()).norm(), 1e-12);
  // The turntable point (50, 0, 100) mm: at angle 0 the camera sees it at (60, -80, 400) mm.
  const Point3 q(0.05, 0.0, 0.1);
  EXPECT_LT((turntableTCamera(axis, 0.0) * Point3(0.06, -0.08, 0.4) - q).norm(), 1e-12);
  // Turned +90 degrees about up (counter-clockwise seen from above), turntable x goes to where
  // turntable y was: 50 mm further from the camera.
  EXPECT_LT((turntableTCamera(axis, kPi / 2) * Point3(0.01, -0.08, 0.45) - q).norm(), 1e-12);
  // And -90 degrees: 50 mm nearer.
  EXPECT_LT((turntableTCamera(axis, -kPi / 2) * Point3(0.01, -0.08, 0.35) - q).norm(), 1e-12);

  TurntableView a, b;
  a.angle_rad = 0.0;
  b.angle_rad = kPi / 2;
  auto point = [](double x, double y, double z) {
    ScanPoint p;
    p.x = static_cast<float>(x), p.y = static_cast<float>(y), p.z = static_cast<float>(z);
    return p;
  };
  a.points = {point(0.06, -0.08, 0.4), point(0.01, 0.021, 0.4)};  // the second: 1 mm below
  b.points = {point(0.01, -0.08, 0.45), point(0.31, -0.08, 0.4)};  // the second: 300 mm out
  TurntableVolume volume{0.25, 0.0, 0.3};
  std::vector<int> view_of_point;
  const std::vector<ScanPoint> placed = placeTurntableViews(axis, {a, b}, 1.0, volume,
                                                            &view_of_point);
  ASSERT_EQ(placed.size(), 2u);
  EXPECT_EQ(view_of_point, (std::vector<int>{0, 1}));
  for (const ScanPoint& p : placed) {
    EXPECT_NEAR(p.x, 0.05, 1e-7);
    EXPECT_NEAR(p.y, 0.0, 1e-7);
    EXPECT_NEAR(p.z, 0.1, 1e-7);
  }
  // The reversed sign puts b's point on the other side of the axis.
  const std::vector<ScanPoint> reversed = placeTurntableViews(axis, {a, b}, -1.0, volume);
  ASSERT_EQ(reversed.size(), 2u);
  EXPECT_NEAR(reversed[1].x, -0.05, 1e-7);
  EXPECT_NEAR(reversed[1].y, 0.0, 1e-7);

  // A perturbed axis: shifted 1 mm along camera x, the same point lands 1 mm less far along x.
  const TurntableAxis moved = perturbedAxis(axis, Vector3(0.001, 0, 0), Vector3::Zero());
  EXPECT_NEAR((turntableTCamera(moved, 0.0) * Point3(0.06, -0.08, 0.4)).x(), 0.049, 1e-12);
  // Tilted 90 degrees about camera z: the axis then points along camera +x.
  const TurntableAxis tilted = perturbedAxis(axis, Vector3::Zero(), Vector3(0, 0, kPi / 2));
  EXPECT_LT((tilted.direction - Vector3::UnitX()).norm(), 1e-12);
}

// Parallel straight stripes 2 mm apart on the plane z = 0, one per view, with every odd view
// lifted by `lift_m`, and a little noise.
void stripes(int views, double lift_m, double noise_m, std::vector<ScanPoint>* points,
             std::vector<int>* view_of_point) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, noise_m);
  for (int v = 0; v < views; ++v) {
    for (double y = -0.02; y <= 0.02 + 1e-9; y += 0.0002) {
      ScanPoint p;
      p.x = static_cast<float>(0.002 * v);
      p.y = static_cast<float>(y);
      p.z = static_cast<float>((v % 2) * lift_m + noise(rng));
      points->push_back(p);
      view_of_point->push_back(v);
    }
  }
}

TEST(TurntableAgreement, NoiseOnAPlane) {
  std::vector<ScanPoint> points;
  std::vector<int> views;
  stripes(20, 0.0, 0.0001, &points, &views);
  const ViewAgreement a = viewAgreement(points, views);
  EXPECT_EQ(a.points, points.size());
  // Every point but those near the stripes' ends and the outer stripes has neighbours.
  EXPECT_GT(a.evaluated, points.size() * 8 / 10);
  // The distance of a point with noise sigma from a plane through many: |N(0, sigma)|, median
  // 0.674 sigma, RMS sigma, 95th percentile 1.96 sigma.
  EXPECT_NEAR(a.median_m, 0.0000674, 0.000008);
  EXPECT_NEAR(a.rms_m, 0.0001, 0.00001);
  EXPECT_NEAR(a.p95_m, 0.000196, 0.00002);
}

TEST(TurntableAgreement, AnOffsetBetweenViewsIsMeasured) {
  std::vector<ScanPoint> points;
  std::vector<int> views;
  stripes(20, 0.001, 0.00001, &points, &views);
  const ViewAgreement a = viewAgreement(points, views);
  // Within 5 mm of a point: the neighbour stripes 2 mm away (the other parity) over 2 sqrt(21)
  // mm each, the stripes 4 mm away (its own parity) over 2 sqrt(9) mm each. The fitted plane is
  // level at their mean height, which lies 1 mm * sqrt(21) / (sqrt(21) + 3) = 0.604 mm from the
  // point's own stripe.
  const double expected = 0.001 * std::sqrt(21.0) / (std::sqrt(21.0) + 3.0);
  EXPECT_NEAR(a.median_m, expected, 0.00002);
  // Only one other view within reach: no surface to compare with.
  std::vector<ScanPoint> two;
  std::vector<int> two_views;
  stripes(2, 0.0, 0.00001, &two, &two_views);
  EXPECT_EQ(viewAgreement(two, two_views).evaluated, 0u);
  EXPECT_THROW(viewAgreement(two, {0}), std::invalid_argument);
}

TEST(TurntableObjectSize, ACylinder) {
  std::vector<ScanPoint> points;
  for (int i = 0; i < 20000; ++i) {
    ScanPoint p;
    const double a = 2 * kPi * i / 997.0;
    p.x = static_cast<float>(0.01 + 0.04 * std::cos(a));  // off the axis: widths do not care
    p.y = static_cast<float>(0.04 * std::sin(a));
    p.z = static_cast<float>(0.1 * i / 19999.0);
    points.push_back(p);
  }
  // A handle: a bar 30 mm beyond the cylinder on one side, from 40 to 60 mm up.
  for (int i = 0; i < 2000; ++i) {
    ScanPoint p;
    p.x = static_cast<float>(0.01 + 0.04 + 0.03 * (i % 100) / 99.0);
    p.z = static_cast<float>(0.04 + 0.02 * (i / 100) / 19.0);
    points.push_back(p);
  }
  const TurntableObjectSize size = turntableObjectSize(points);
  EXPECT_NEAR(size.height_m, 0.1, 0.0002);
  // Handle in: from the cylinder's far side (-40 mm from its centre) to the bar's end (+70 mm);
  // the 99.5th percentile of the slice's points lies a little short of the end.
  EXPECT_NEAR(size.max_width_m, 0.11, 0.001);
  EXPECT_GT(size.max_width_at_m, 0.04);
  EXPECT_LT(size.max_width_at_m, 0.06);
  EXPECT_NEAR(size.body_width_m, 0.08, 0.0003);
}

// A camera-frame point of the view at angle 0 from a turntable-frame point.
ScanPoint cameraPoint(const TurntableAxis& axis, const Point3& q) {
  const Point3 p = turntableTCamera(axis, 0.0).inverse() * q;
  ScanPoint s;
  s.x = static_cast<float>(p.x()), s.y = static_cast<float>(p.y()), s.z = static_cast<float>(p.z());
  return s;
}

TEST(TurntableTop, TheDensestLayerNearTheAxisPointIsTheTop) {
  const TurntableAxis axis = uprightAxis();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> across(-0.07, 0.07), up(0.008, 0.1);
  std::normal_distribution<double> noise(0.0, 0.0003);
  TurntableView view;
  // 600 points of a top 5 mm below the axis point, 400 of an object standing on it, 300 of a
  // wall 300 mm out (outside the radius searched).
  for (int i = 0; i < 600; ++i) {
    view.points.push_back(cameraPoint(axis, Point3(across(rng), across(rng), -0.005 + noise(rng))));
  }
  for (int i = 0; i < 400; ++i) {
    view.points.push_back(cameraPoint(axis, Point3(0.03, across(rng) / 3, up(rng))));
  }
  for (int i = 0; i < 300; ++i) {
    view.points.push_back(cameraPoint(axis, Point3(0.3, across(rng), 0.01 + noise(rng))));
  }
  const std::optional<double> top = laserTopHeight(axis, {view}, 0.15);
  ASSERT_TRUE(top.has_value());
  EXPECT_NEAR(*top, -0.005, 0.0001);
  // Too few points in the layer: not seen.
  EXPECT_FALSE(laserTopHeight(axis, {view}, 0.15, 0.02, 1000).has_value());
  EXPECT_FALSE(laserTopHeight(axis, {}, 0.15).has_value());

  // The axis point (10, 20, 400) mm, 20 mm up along the axis (camera -y) from the camera centre:
  // onto a top 5 mm lower it moves along its ray by the scale 1 + 5 / 20 = 1.25.
  const TurntableAxis moved = axisOntoTop(axis, -0.005);
  EXPECT_LT((moved.point_m - Point3(0.0125, 0.025, 0.5)).norm(), 1e-12);
  EXPECT_LT((moved.direction - axis.direction).norm(), 1e-15);
  // The top's points now lie at height 0.
  EXPECT_NEAR((turntableTCamera(moved, 0.0) * (axis.point_m - 0.005 * axis.direction)).z(), 0.0,
              1e-12);
  TurntableAxis across_ray = axis;
  across_ray.point_m = Point3(0.0, 0.0, 0.4);  // the camera ray runs across the axis
  EXPECT_THROW(axisOntoTop(across_ray, -0.005), std::invalid_argument);
}

// Photos of a checkered top rendered through a plain pinhole: mapped through the top with the
// right sign they agree, with the wrong one they do not.
TEST(TurntableTop, TheTexturedTopChecksTheSign) {
  Intrinsics k;
  k.width = 320;
  k.height = 240;
  k.fx = k.fy = 300;
  k.cx = 159.5;
  k.cy = 119.5;
  const CameraModel camera(k);
  // Looking down at a top 400 mm away, the axis tilted 30 degrees towards the camera.
  TurntableAxis axis;
  axis.direction = Vector3(0, -std::cos(kPi / 6), -std::sin(kPi / 6));
  axis.point_m = Point3(0.01, 0.02, 0.4);
  axis.camera_R_turntable.col(2) = axis.direction;
  axis.camera_R_turntable.col(0) = Vector3::UnitX();
  axis.camera_R_turntable.col(1) = axis.direction.cross(Vector3::UnitX());
  const Plane top = Plane::throughPoint(axis.direction, axis.point_m);
  auto render = [&](double angle) {
    cv::Mat grey(k.height, k.width, CV_8UC1, cv::Scalar(0));
    const Rigid3 t_T_c = turntableTCamera(axis, angle);
    for (int v = 0; v < k.height; ++v) {
      for (int u = 0; u < k.width; ++u) {
        const Ray ray = camera.pixelToRay(Pixel(u, v));
        const std::optional<double> t = intersect(ray, top);
        if (!t) continue;
        const Point3 q = t_T_c * ray.at(*t);
        // 25 mm squares, and a ramp so that the pattern has no symmetry a wrong turn could hit.
        const bool dark = (static_cast<int>(std::floor(q.x() / 0.025)) +
                           static_cast<int>(std::floor(q.y() / 0.025))) % 2;
        grey.at<uchar>(v, u) = static_cast<uchar>((dark ? 40 : 200) + 200 * (q.x() + 0.15) / 6);
      }
    }
    return grey;
  };
  const cv::Mat a = render(0.0), b = render(-0.1);
  const TextureAgreement right = topTextureAgreement(camera, axis, 0.0, a, 0.0, b, -0.1, 1.0,
                                                     0.02, 0.15);
  const TextureAgreement wrong = topTextureAgreement(camera, axis, 0.0, a, 0.0, b, -0.1, -1.0,
                                                     0.02, 0.15);
  std::printf("[ figures  ] rendered top: correlation %.3f with the right sign, %.3f with the "
              "wrong one, over %zu pixels\n", right.ncc, wrong.ncc, right.pixels);
  EXPECT_GT(right.pixels, 5000u);
  // Measured 0.966: the squares' edges fall between the pixels differently in the two renders.
  EXPECT_GT(right.ncc, 0.93);
  EXPECT_LT(wrong.ncc, 0.6);
  EXPECT_THROW(topTextureAgreement(camera, axis, 0.0, a, 0.0, cv::Mat(10, 10, CV_8UC1), 0.0, 1.0,
                                   0.02, 0.15),
               std::invalid_argument);
}

// A surface of revolution seen as 72 meridians, 5 degrees apart, with 0.03 mm of radial noise:
// the plain plane through the neighbouring meridians lies inside the curved surface, the
// unrolled surface with the profile's curvature does not.
TEST(TurntableAgreement, UnrolledAboutTheAxisTheCurvatureBiasGoes) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.00003);
  std::vector<ScanPoint> points;
  std::vector<int> views;
  for (int v = 0; v < 72; ++v) {
    const double phi = 2 * kPi * v / 72;
    for (double z = 0.01; z <= 0.1; z += 0.0003) {
      const double r = 0.045 + 0.01 * std::sin(z / 0.02) + noise(rng);
      ScanPoint p;
      p.x = static_cast<float>(r * std::cos(phi));
      p.y = static_cast<float>(r * std::sin(phi));
      p.z = static_cast<float>(z);
      points.push_back(p);
      views.push_back(v);
    }
  }
  ViewAgreementOptions plain;
  plain.radius_m = 0.008;
  ViewAgreementOptions unrolled = plain;
  unrolled.unroll_about_axis = true;
  ViewAgreementOptions curved = unrolled;
  curved.fit_profile_curvature = true;
  const ViewAgreement a = viewAgreement(points, views, plain);
  const ViewAgreement b = viewAgreement(points, views, unrolled);
  const ViewAgreement c = viewAgreement(points, views, curved);
  std::printf("[ figures  ] surface of revolution, median plain %.4f unrolled %.4f with the "
              "profile %.4f mm\n", a.median_m * 1e3, b.median_m * 1e3, c.median_m * 1e3);
  // Neighbours 5 degrees either side at r = 35..55 mm lie s = 3..4.8 mm away: the plane through
  // them passes s^2 / 2r = 0.13..0.21 mm inside; the profile's own curvature adds to it.
  EXPECT_GT(a.median_m, 0.00012);
  // Unrolled the meridians lie flat across, but the plane still cuts the profile's curve.
  EXPECT_LT(b.median_m, a.median_m);
  // With the profile's curvature: the noise alone, 0.674 sigma = 0.020 mm, and a little more
  // from the fit's own noise.
  EXPECT_NEAR(c.median_m, 0.0000202, 0.000004);
  EXPECT_GT(c.evaluated, points.size() * 9 / 10);
  curved.unroll_about_axis = false;
  EXPECT_THROW(viewAgreement(points, views, curved), std::invalid_argument);
}

// --- the real turntable_vase set ------------------------------------------------------------

using test_support::imagesIn;

// Our calibration of the camera and the laser from stripe_on_checkerboard, with the core
// functions that calibrate_camera and calibrate_lasers run, and the vase's photos triangulated
// with it: made once for the tests below.
class TurntableVase : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::string> boards = imagesIn(kReal + "/stripe_on_checkerboard/images");
    const std::vector<std::string> photos = imagesIn(kVase + "/images");
    if (boards.size() != 14 || photos.size() != 72) return;  // no data: the tests skip
    data_ = true;
    const std::string config = std::string(SCANNER_SOURCE_DIR) + "/config/";
    const CalibrationTarget target = loadTarget(config + "targets/checkerboard_stripe.yaml");
    const TargetDetector detector(target);
    const LineExtractor extractor(
        loadLineExtractorOptions(config + "line_extractor_red_turntable.yaml"));
    std::vector<cv::Mat> images;
    std::vector<TargetDetection> detections;
    for (const std::string& path : boards) {
      images.push_back(cv::imread(path, cv::IMREAD_UNCHANGED));
      detections.push_back(detector.detect(images.back(), path));
    }
    const CameraCalibrationResult camera_fit =
        calibrateCamera(detections, images[0].cols, images[0].rows);
    if (!camera_fit.usable) {
      error_ = "the camera calibration failed: " + camera_fit.error;
      return;
    }
    camera_rms_px_ = camera_fit.rms_px;
    const CameraModel camera(camera_fit.intrinsics);
    std::vector<LaserViewPoints> laser_views;
    for (size_t i = 0; i < boards.size(); ++i) {
      if (!detections[i].usable()) continue;
      const std::optional<Rigid3> pose = estimateTargetPose(camera, detections[i]);
      if (!pose) continue;
      std::vector<Pixel> centres;
      for (const LinePolyline& line : extractor.extract(images[i], "bgr8").lines) {
        for (const LinePoint& p : line.points) centres.emplace_back(p.u, p.v);
      }
      laser_views.push_back(laserPointsOnTarget(camera, target, *pose, centres));
    }
    const LaserPlaneResult plane_fit = fitLaserPlane(laser_views);
    if (!plane_fit.usable) {
      error_ = "the laser plane fit failed: " + plane_fit.error;
      return;
    }
    plane_rms_m_ = plane_fit.rms_m;
    Calibration calibration;
    calibration.camera = camera_fit.intrinsics;
    Laser laser;
    laser.plane = plane_fit.plane;
    calibration.lasers.push_back(laser);
    TriangulationOptions options;
    options.min_range_m = 0.05;
    options.max_range_m = 3.0;
    const Triangulator triangulator(calibration, options);
    const std::vector<TurntableAngle> angles = loadTurntableAngles(kVase + "/turntable_angles.csv");
    views_ = new std::vector<TurntableView>;
    greys_ = new std::vector<cv::Mat>;
    camera_ = new CameraModel(camera);
    for (size_t i = 0; i < photos.size(); ++i) {
      const cv::Mat image = cv::imread(photos[i], cv::IMREAD_UNCHANGED);
      TurntableView view = turntableViewFromImage(image, "bgr8", extractor, triangulator, 0,
                                                  static_cast<double>(i));
      view.angle_rad = turntableAngleOf(angles, photos[i]);
      views_->push_back(std::move(view));
      greys_->emplace_back();
      cv::cvtColor(image, greys_->back(), cv::COLOR_BGR2GRAY);
    }
    std::printf("[ figures  ] calibration and triangulation of 72 photos took %.1f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  static void TearDownTestSuite() {
    delete views_;
    delete greys_;
    delete camera_;
    views_ = nullptr;
    greys_ = nullptr;
    camera_ = nullptr;
  }
  void SetUp() override {
    SCANNER_NEEDS_REAL_DATA(kVase + "/images");
    SCANNER_NEEDS_REAL_DATA(kReal + "/stripe_on_checkerboard/images");
    ASSERT_TRUE(views_ != nullptr) << error_;
  }

  // The working volume of reconstruct_turntable's defaults, with the axis point on the top.
  static TurntableVolume volume() { return TurntableVolume{0.150, 0.003, 0.250}; }

  static bool data_;
  static std::string error_;  // why the calibration failed
  static double camera_rms_px_, plane_rms_m_;
  static std::vector<TurntableView>* views_;  // all 72 photos, camera frame
  static std::vector<cv::Mat>* greys_;
  static CameraModel* camera_;
};
bool TurntableVase::data_ = false;
std::string TurntableVase::error_;
double TurntableVase::camera_rms_px_ = 0, TurntableVase::plane_rms_m_ = 0;
std::vector<TurntableView>* TurntableVase::views_ = nullptr;
std::vector<cv::Mat>* TurntableVase::greys_ = nullptr;
CameraModel* TurntableVase::camera_ = nullptr;

// reconstruct_turntable's figure: point to local surface, unrolled, with the profile, 8 mm.
ViewAgreementOptions surfaceAgreement() {
  ViewAgreementOptions o;
  o.radius_m = 0.008;
  o.unroll_about_axis = true;
  o.fit_profile_curvature = true;
  return o;
}

ViewAgreement agreementOf(const TurntableAxis& axis, const std::vector<TurntableView>& views,
                          double sign, const TurntableVolume& volume,
                          std::vector<ScanPoint>* cloud = nullptr) {
  std::vector<int> view_of_point;
  const std::vector<ScanPoint> c = placeTurntableViews(axis, views, sign, volume, &view_of_point);
  if (cloud) *cloud = c;
  return viewAgreement(c, view_of_point, surfaceAgreement());
}

std::string figures(const ViewAgreement& a) {
  char text[160];
  std::snprintf(text, sizeof(text), "median %.3f RMS %.3f p95 %.3f mm over %zu of %zu",
                a.median_m * 1e3, a.rms_m * 1e3, a.p95_m * 1e3, a.evaluated, a.points);
  return text;
}

// All 72 photos (the whole set takes about 3 s to triangulate, the calibration about 15 s).
TEST_F(TurntableVase, OverlappingViewsAgreeAndOnlyWithTheRightSign) {
  // The calibration as calibrate_camera and calibrate_lasers report it: 0.188 px, 0.114 mm.
  EXPECT_LT(camera_rms_px_, 0.25);
  EXPECT_LT(plane_rms_m_, 0.0002);
  const TurntableAxis given = loadTurntableAxis(kVase + "/turntable_axis.yaml");
  // Our laser sees the top 5.1 mm below the authors' axis point (measured -5.12 mm): their
  // board pose and our calibration differ in scale by 2 %.
  const std::optional<double> top = laserTopHeight(given, *views_, 0.15);
  ASSERT_TRUE(top.has_value());
  EXPECT_GT(*top, -0.0065);
  EXPECT_LT(*top, -0.0035);
  const TurntableAxis axis = axisOntoTop(given, *top);
  EXPECT_NEAR(axis.point_m.norm() / given.point_m.norm(), 1.020, 0.005);

  std::vector<ScanPoint> cloud;
  const ViewAgreement right = agreementOf(axis, *views_, 1.0, volume(), &cloud);
  const ViewAgreement wrong = agreementOf(axis, *views_, -1.0, volume());
  TurntableVolume given_volume = volume();
  given_volume.min_height_m += *top;
  const ViewAgreement as_given = agreementOf(given, *views_, 1.0, given_volume);
  std::printf("[ figures  ] camera RMS %.3f px, plane RMS %.3f mm, top %.2f mm; %zu points\n"
              "[ figures  ] sign +1: %s\n[ figures  ] sign -1: %s\n"
              "[ figures  ] authors' axis point as given, sign +1: %s\n",
              camera_rms_px_, plane_rms_m_ * 1e3, *top * 1e3, cloud.size(), figures(right).c_str(),
              figures(wrong).c_str(), figures(as_given).c_str());
  // Measured 23379 points, 22242 of them evaluated.
  EXPECT_GT(cloud.size(), 20000u);
  EXPECT_GT(right.evaluated, cloud.size() * 9 / 10);
  // Measured median 0.131, RMS 0.303, p95 0.502 mm.
  EXPECT_LT(right.median_m, 0.00018);
  EXPECT_LT(right.rms_m, 0.0004);
  EXPECT_LT(right.p95_m, 0.0007);
  // Reversed: median 0.156, RMS 0.754, p95 1.945 mm. With one laser sheet 5 mm from the axis a
  // reversed turn makes a mirrored, slightly twisted vase whose neighbouring lines still agree
  // with each other; only what is seen from two sides (the rim, the handles, the inside) tells,
  // so the median hardly moves and the tail grows.
  EXPECT_GT(wrong.median_m, right.median_m);
  EXPECT_GT(wrong.rms_m, 2.0 * right.rms_m);
  EXPECT_GT(wrong.p95_m, 2.5 * right.p95_m);
  // The authors' axis point as given: median 0.252, RMS 1.219, p95 2.824 mm.
  EXPECT_GT(as_given.rms_m, 2.5 * right.rms_m);

  // The photos alone: the top's texture mapped from photo to photo agrees only with sign +1
  // (measured median 0.981 against 0.254 over 12 pairs).
  std::vector<double> ncc_right, ncc_wrong;
  for (size_t v = 0; v + 1 < views_->size(); v += 6) {
    for (const double sign : {1.0, -1.0}) {
      const TextureAgreement t = topTextureAgreement(
          *camera_, axis, 0.0, (*greys_)[v], (*views_)[v].angle_rad, (*greys_)[v + 1],
          (*views_)[v + 1].angle_rad, sign, 0.08, 0.15);
      (sign > 0 ? ncc_right : ncc_wrong).push_back(t.ncc);
    }
  }
  EXPECT_GT(*std::min_element(ncc_right.begin(), ncc_right.end()), 0.9);
  EXPECT_LT(*std::max_element(ncc_wrong.begin(), ncc_wrong.end()), 0.5);

  // The vase: measured 122.4 mm high, body 111.4 mm across (its narrowest direction at the
  // belly), 141.1 mm with the handles. Projected into the photos the cloud covers the vase's
  // outline (reconstruct_turntable --overlays).
  const TurntableObjectSize size = turntableObjectSize(cloud);
  EXPECT_NEAR(size.height_m, 0.1224, 0.003);
  EXPECT_NEAR(size.body_width_m, 0.1114, 0.003);
  EXPECT_NEAR(size.max_width_m, 0.1411, 0.004);
}

}  // namespace
}  // namespace scanner
