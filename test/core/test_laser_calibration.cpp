// Laser plane and rotation-axis solvers on synthetic views with a known answer.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "scanner/core/laser_calibration.h"

namespace scanner {
namespace {

CameraModel testCamera() {
  Intrinsics k;
  k.width = 1920;
  k.height = 1200;
  k.fx = k.fy = 2133.0;
  k.cx = 959.5;
  k.cy = 599.5;
  FlatPort port;
  port.distance_m = 0.010;
  port.thickness_m = 0.012;
  return CameraModel(k, port);
}

CalibrationTarget aprilGrid(int cols, int rows, double tag_m) {
  CalibrationTarget target;
  target.type = CalibrationTarget::Type::kAprilGrid;
  TargetBoard board;
  board.pattern = TargetBoard::Pattern::kAprilGrid;
  board.cols = cols;
  board.rows = rows;
  board.tag_size_m = tag_m;
  board.tag_spacing = 0.3;
  target.boards.push_back(board);
  return target;
}

// The laser line on each board: points of plane-board intersection inside the board, projected
// with noise. The truth the solver must find.
std::vector<Pixel> laserCentres(const CameraModel& camera, const CalibrationTarget& target,
                                const Rigid3& camera_T_target, const Plane& sheet,
                                double sigma_px, std::mt19937* rng) {
  std::normal_distribution<double> noise(0.0, sigma_px);
  std::vector<Pixel> centres;
  for (const TargetBoard& board : target.boards) {
    const Rigid3 c_T_b = camera_T_target * board.target_T_board;
    const double pitch = board.tag_size_m * (1 + board.tag_spacing);
    const double w = (board.cols - 1) * pitch + board.tag_size_m;
    const double h = (board.rows - 1) * pitch + board.tag_size_m;
    // Walk the board in fine steps along x; solve for y where the sheet crosses.
    for (double x = 0.0; x <= w; x += 0.002) {
      const Point3 p0 = c_T_b * Point3(x, 0, 0), p1 = c_T_b * Point3(x, h, 0);
      const double s0 = sheet.signedDistance(p0), s1 = sheet.signedDistance(p1);
      if (s0 * s1 > 0) continue;
      const Point3 p = p0 + (p1 - p0) * (s0 / (s0 - s1));
      const std::optional<Pixel> pixel = camera.project(p);
      if (!pixel || !camera.inImage(*pixel)) continue;
      centres.push_back(*pixel + Pixel(noise(*rng), noise(*rng)));
    }
  }
  return centres;
}

Plane trueSheet() {
  return Plane::throughPoint(Vector3(-0.6963, 0.6963, -0.1741).normalized(), Point3(0.5, 0, 0));
}

TEST(LaserCalibration, PlaneFromABoardInSeveralPoses) {
  const CameraModel camera = testCamera();
  const CalibrationTarget target = aprilGrid(7, 5, 0.09);
  const Plane truth = trueSheet();
  std::mt19937 rng(4);
  std::vector<LaserViewPoints> views;
  for (int i = 0; i < 6; ++i) {
    Rigid3 pose = Rigid3::Identity();
    pose.linear() = (Eigen::AngleAxisd(0.3 * std::sin(i), Vector3::UnitX()) *
                     Eigen::AngleAxisd(0.4 * std::cos(1.7 * i), Vector3::UnitY()))
                        .toRotationMatrix();
    pose.translation() = Vector3(-0.4 + 0.05 * i, -0.3, 1.2 + 0.15 * i);
    const std::vector<Pixel> centres = laserCentres(camera, target, pose, truth, 0.1, &rng);
    views.push_back(laserPointsOnTarget(camera, target, pose, centres));
    EXPECT_GT(views.back().points.size(), 100u) << i;
  }
  const LaserPlaneResult result = fitLaserPlane(views);
  ASSERT_TRUE(result.usable) << result.error;
  Plane expected = truth;
  if (expected.d < 0) {
    expected.normal = -expected.normal;
    expected.d = -expected.d;
  }
  EXPECT_LT(radToDeg(std::acos(std::min(1.0, result.plane.normal.dot(expected.normal)))), 0.02);
  EXPECT_NEAR(result.plane.d, expected.d, 2e-4);
  EXPECT_LT(result.rms_m, 2e-4);
  EXPECT_GT(result.stddev[0], 0.0);
  EXPECT_EQ(result.views_used, 6);
}

TEST(LaserCalibration, OneFlatViewIsALineAndIsRefused) {
  const CameraModel camera = testCamera();
  const CalibrationTarget target = aprilGrid(7, 5, 0.09);
  std::mt19937 rng(5);
  Rigid3 pose = Rigid3::Identity();
  pose.translation() = Vector3(-0.4, -0.3, 1.3);
  const std::vector<Pixel> centres = laserCentres(camera, target, pose, trueSheet(), 0.1, &rng);
  const LaserPlaneResult result = fitLaserPlane({laserPointsOnTarget(camera, target, pose, centres)});
  EXPECT_FALSE(result.usable);
  EXPECT_NE(result.error.find("lie on a line"), std::string::npos) << result.error;
}

TEST(LaserCalibration, OneViewOfTheLTargetGivesThePlane) {
  const CameraModel camera = testCamera();
  CalibrationTarget target = aprilGrid(5, 4, 0.08);
  target.type = CalibrationTarget::Type::kAprilTagLTarget;
  TargetBoard floor = target.boards[0];
  floor.first_tag_id = 20;
  // The second board is the floor: from the first's lower edge (y = h) towards the camera (-z).
  const double h = 3 * 0.08 * 1.3 + 0.08;
  floor.target_T_board.linear() =
      Eigen::AngleAxisd(-M_PI / 2, Vector3::UnitX()).toRotationMatrix();
  floor.target_T_board.translation() = Vector3(0, h, 0);
  target.boards.push_back(floor);
  Rigid3 pose = Rigid3::Identity();
  pose.linear() = Eigen::AngleAxisd(0.5, Vector3::UnitX()).toRotationMatrix();
  pose.translation() = Vector3(-0.25, -0.3, 1.3);
  std::mt19937 rng(6);
  const Plane truth = trueSheet();
  const std::vector<Pixel> centres = laserCentres(camera, target, pose, truth, 0.1, &rng);
  const LaserViewPoints points = laserPointsOnTarget(camera, target, pose, centres);
  int on_second = 0;
  for (int b : points.boards) on_second += b;
  EXPECT_GT(on_second, 25);
  EXPECT_GT(static_cast<int>(points.boards.size()) - on_second, 50);
  const LaserPlaneResult result = fitLaserPlane({points});
  ASSERT_TRUE(result.usable) << result.error;
  EXPECT_LT(std::abs(std::abs(result.plane.normal.dot(truth.normal)) - 1.0), 1e-6);
  EXPECT_NEAR(std::abs(result.plane.d), std::abs(truth.d), 5e-4);
}

TEST(LaserCalibration, TwoLasersThatDisagreeInScaleShowIt) {
  const CameraModel camera = testCamera();
  const Plane wall = Plane::throughPoint(Vector3(0, 0, -1), Point3(0, 0, 2.0));
  const Plane a = trueSheet();
  const Plane b = Plane::throughPoint(Vector3(-0.6963, -0.6963, -0.1741).normalized(),
                                      Point3(0.5, 0, 0));
  // The centres each sheet makes on the wall.
  auto centresOf = [&](const Plane& sheet) {
    std::vector<Pixel> centres;
    const Vector3 dir = sheet.normal.cross(wall.normal).normalized();
    Point3 p0 = Point3(0, 0, 2.0);
    // A point on both planes near the optical axis.
    for (int it = 0; it < 50; ++it) {
      p0 -= sheet.normal * sheet.signedDistance(p0);
      p0 -= wall.normal * wall.signedDistance(p0);
    }
    for (double s = -0.5; s <= 0.5; s += 0.01) {
      if (auto px = camera.project(p0 + s * dir)) centres.push_back(*px);
    }
    return centres;
  };
  const std::vector<Pixel> ca = centresOf(a), cb = centresOf(b);
  const LaserAgreement same = laserAgreement(camera, wall, a, ca, b, cb);
  EXPECT_LT(std::abs(same.disagreement_m()), 1e-6);
  EXPECT_GT(same.points_a, 50);
  Plane b_off = b;
  b_off.d += 0.002;  // laser b's plane 2 mm off
  const LaserAgreement off = laserAgreement(camera, wall, a, ca, b_off, cb);
  EXPECT_GT(std::abs(off.disagreement_m()), 0.003);
}

// ---- Rotation axis --------------------------------------------------------------------------

// A ring of tags on the inside of a cylinder of radius 1.3 m around the axis, two rows.
CalibrationTarget ringFixture() {
  CalibrationTarget target;
  target.type = CalibrationTarget::Type::kAprilTagFixture;
  const double size = 0.12;
  int id = 0;
  for (int row = 0; row < 2; ++row) {
    for (int k = 0; k < 24; ++k) {
      const double a = 2 * M_PI * k / 24;
      const Vector3 inward(-std::cos(a), -std::sin(a), 0);
      const Vector3 right = Vector3::UnitZ().cross(inward);  // seen from the axis
      const Point3 centre = 1.3 * Vector3(std::cos(a), std::sin(a), 0) +
                            Vector3(0, 0, row == 0 ? -0.25 : -0.55);
      FixtureTag tag;
      tag.id = id++;
      const Vector3 up = Vector3::UnitZ();
      tag.corners = {centre - 0.5 * size * right - 0.5 * size * up,
                     centre + 0.5 * size * right - 0.5 * size * up,
                     centre + 0.5 * size * right + 0.5 * size * up,
                     centre - 0.5 * size * right + 0.5 * size * up};
      target.fixture_tags.push_back(tag);
    }
  }
  return target;
}

struct AxisTruth {
  double tilt_rad = degToRad(15.0), roll_rad = degToRad(1.0);
  Vector3 position{0.05, 0.25, 0.0};
  double offset_rad = 0.3;
};

std::vector<AxisView> axisViews(const CameraModel& camera, const AxisTruth& truth,
                                const Rigid3& base_T_fixture, double sigma_px, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_px);
  const std::vector<TargetPoint> points = targetPoints(ringFixture());
  Rigid3 rotor_T_camera = Rigid3::Identity();
  rotor_T_camera.linear() = mountRotation(truth.tilt_rad, truth.roll_rad);
  rotor_T_camera.translation() = truth.position;
  std::vector<AxisView> views;
  for (int k = 0; k < 24; ++k) {
    const double joint = 2 * M_PI * k / 24 + 0.01;
    // A 12-bit encoder.
    const double counts = 4096.0;
    double encoder = std::remainder(joint + truth.offset_rad, 2 * M_PI);
    encoder = std::round(encoder / (2 * M_PI) * counts) * 2 * M_PI / counts;
    const Rigid3 camera_T_fixture =
        (rotationAboutZ(joint) * rotor_T_camera).inverse() * base_T_fixture;
    AxisView view;
    view.encoder_rad = encoder;
    view.detection.source = "angle" + std::to_string(k);
    for (const TargetPoint& p : points) {
      const Point3 c = camera_T_fixture * p.position;
      if (c.z() < 0.2) continue;
      const std::optional<Pixel> px = camera.project(c);
      if (!px || !camera.inImage(*px)) continue;
      view.detection.point_ids.push_back(p.id);
      view.detection.points.push_back(p.position);
      view.detection.boards.push_back(0);
      view.detection.pixels.push_back(*px + Pixel(noise(rng), noise(rng)));
    }
    views.push_back(view);
  }
  return views;
}

TEST(AxisCalibration, SurveyedFixtureGivesTheMountAndTheEncoderOffset) {
  const CameraModel camera = testCamera();
  const AxisTruth truth;
  const Rigid3 base_T_fixture = Rigid3::Identity();
  const std::vector<AxisView> views = axisViews(camera, truth, base_T_fixture, 0.2, 8);
  for (const AxisView& v : views) ASSERT_GE(v.detection.size(), 16u) << v.detection.source;
  AxisCalibrationOptions options;
  options.base_T_fixture = base_T_fixture;
  const AxisCalibrationResult result = calibrateAxis(camera, views, options);
  ASSERT_TRUE(result.usable) << result.error;
  EXPECT_EQ(result.views_used, 24);
  EXPECT_NEAR(result.tilt_deg, 15.0, 0.02);
  EXPECT_NEAR(result.roll_deg, 1.0, 0.02);
  EXPECT_NEAR((result.rotor_T_camera.translation() - truth.position).norm(), 0.0, 5e-4);
  EXPECT_NEAR(result.encoder_offset_rad, truth.offset_rad, degToRad(0.02));
  // Each view turns by what its corners show: the residual is the pixel noise (0.28 px), not the
  // 1.2 px that the 12-bit encoder's steps (1.53 mrad, sigma 0.44 mrad) would leave, and the
  // fitted encoder errors are those steps.
  EXPECT_NEAR(result.rms_px, 0.28, 0.05);
  EXPECT_NEAR(result.encoder_error_rms_rad, 2 * M_PI / 4096 / std::sqrt(12.0), 0.00015);
  EXPECT_GT(result.stddev[5], 0.0);
}

TEST(AxisCalibration, UnsurveyedFixtureGivesTheMountWithTheGaugeHeld) {
  const CameraModel camera = testCamera();
  const AxisTruth truth;
  // The fixture somewhere around the scanner, turned and shifted.
  Rigid3 base_T_fixture = Rigid3::Identity();
  base_T_fixture.linear() = Eigen::AngleAxisd(0.7, Vector3::UnitZ()).toRotationMatrix() *
                            Eigen::AngleAxisd(0.03, Vector3::UnitX()).toRotationMatrix();
  base_T_fixture.translation() = Vector3(0.05, -0.04, 0.1);
  const std::vector<AxisView> views = axisViews(camera, truth, base_T_fixture, 0.2, 9);
  AxisCalibrationOptions options;
  options.initial_encoder_offset_rad = 0.3;  // held: the base frame's x is the user's choice
  const AxisCalibrationResult result = calibrateAxis(camera, views, options);
  ASSERT_TRUE(result.usable) << result.error;
  EXPECT_NEAR(result.tilt_deg, 15.0, 0.02);
  EXPECT_NEAR(result.roll_deg, 1.0, 0.02);
  EXPECT_NEAR(result.rotor_T_camera.translation().x(), truth.position.x(), 5e-4);
  EXPECT_NEAR(result.rotor_T_camera.translation().y(), truth.position.y(), 5e-4);
  EXPECT_EQ(result.rotor_T_camera.translation().z(), 0.0);
  EXPECT_DOUBLE_EQ(result.encoder_offset_rad, 0.3);
  EXPECT_NEAR((result.base_T_fixture.translation() - base_T_fixture.translation()).norm(), 0.0,
              2e-3);
}

TEST(AxisCalibration, TooFewViewsSaysWhatToDo) {
  const CameraModel camera = testCamera();
  std::vector<AxisView> views = axisViews(camera, AxisTruth(), Rigid3::Identity(), 0.2, 10);
  views.resize(3);
  const AxisCalibrationResult result = calibrateAxis(camera, views);
  EXPECT_FALSE(result.usable);
  EXPECT_NE(result.error.find("full revolution"), std::string::npos) << result.error;
}

TEST(AxisCalibration, MountAnglesInvertMountRotation) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.4, Vector3::UnitZ()).toRotationMatrix() *
                            mountRotation(degToRad(12.0), degToRad(-2.0));
  const MountAngles a = mountAngles(r);
  EXPECT_NEAR(a.yaw_rad, 0.4, 1e-12);
  EXPECT_NEAR(radToDeg(a.tilt_rad), 12.0, 1e-10);
  EXPECT_NEAR(radToDeg(a.roll_rad), -2.0, 1e-10);
}

}  // namespace
}  // namespace scanner
