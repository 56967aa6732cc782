#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "scanner/core/camera_model.h"
#include "scanner/core/geometry.h"

namespace scanner {
namespace {

// The reference unit of docs/design.md: 1920x1200, 5.86 um pixels, 12.5 mm lens, with a mild lens
// distortion of the size a real calibration gives.
Intrinsics referenceIntrinsics() {
  Intrinsics c;
  c.width = 1920;
  c.height = 1200;
  c.fx = 12.5e-3 / 5.86e-6;
  c.fy = c.fx * 1.0003;
  c.cx = 962.3;
  c.cy = 597.8;
  c.distortion = {-0.12, 0.08, 4e-4, -3e-4, -0.01};
  return c;
}

FlatPort referencePort() {
  FlatPort p;
  p.normal = Vector3(0.01, -0.02, 1.0).normalized();  // slightly tilted, as a real mount is
  p.distance_m = 0.012;
  p.thickness_m = 0.010;
  p.n_air = 1.0;
  p.n_port = 1.49;
  p.n_water = 1.333;
  return p;
}

class CameraModelTest : public ::testing::Test {
 protected:
  CameraModelTest() : rng_(42) {}
  Point3 randomPointInView(const CameraModel& camera, double range_m) {
    std::uniform_real_distribution<double> u(0.0, camera.intrinsics().width - 1.0);
    std::uniform_real_distribution<double> v(0.0, camera.intrinsics().height - 1.0);
    const Ray ray = camera.pixelToRay(Pixel(u(rng_), v(rng_)));
    return ray.at(range_m);
  }
  std::mt19937 rng_;
};

TEST_F(CameraModelTest, ProjectionWithoutPortMatchesOpenCv) {
  const Intrinsics in = referenceIntrinsics();
  const CameraModel camera(in);
  std::vector<cv::Point3d> object;
  std::uniform_real_distribution<double> xy(-0.6, 0.6), z(0.8, 4.0);
  for (int i = 0; i < 500; ++i) object.emplace_back(xy(rng_), 0.7 * xy(rng_), z(rng_));
  const cv::Matx33d k(in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  const std::vector<double> dist(in.distortion.begin(), in.distortion.end());
  std::vector<cv::Point2d> expected;
  cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist, expected);
  double worst = 0.0;
  for (size_t i = 0; i < object.size(); ++i) {
    const auto px = camera.project(Point3(object[i].x, object[i].y, object[i].z));
    ASSERT_TRUE(px.has_value());
    worst = std::max(worst, (*px - Pixel(expected[i].x, expected[i].y)).norm());
  }
  std::cout << "[ measure  ] projection vs cv::projectPoints: worst " << worst << " px\n";
  EXPECT_LT(worst, 1e-9) << "worst difference from cv::projectPoints, px";
}

TEST_F(CameraModelTest, UndistortInvertsDistortionToMachinePrecision) {
  const CameraModel camera(referenceIntrinsics());
  double worst = 0.0;
  for (double u = 0; u < 1920; u += 97.3) {
    for (double v = 0; v < 1200; v += 61.7) {
      const Eigen::Vector2d m = camera.undistortPixel(Pixel(u, v));
      worst = std::max(worst, (camera.distortNormalized(m) - Pixel(u, v)).norm());
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST_F(CameraModelTest, PortRoundTripPixelRayPointPixel) {
  const CameraModel camera(referenceIntrinsics(), referencePort());
  double worst = 0.0;
  std::uniform_real_distribution<double> u(0.0, 1919.0), v(0.0, 1199.0);
  for (int i = 0; i < 2000; ++i) {
    const Pixel pixel(u(rng_), v(rng_));
    for (double range : {0.3, 1.0, 2.5, 4.0}) {
      const Point3 point = camera.pixelToRay(pixel).at(range);
      const auto back = camera.project(point);
      ASSERT_TRUE(back.has_value());
      worst = std::max(worst, (*back - pixel).norm());
    }
  }
  std::cout << "[ measure  ] pixel -> ray -> point -> pixel through the port: worst " << worst
            << " px\n";
  EXPECT_LT(worst, 1e-6) << "worst round-trip error, px";
}

TEST_F(CameraModelTest, PortRaysObeySnellsLawAtBothSurfaces) {
  const FlatPort port = referencePort();
  const CameraModel camera(referenceIntrinsics(), port);
  double worst_snell = 0.0;
  for (const Pixel& pixel : {Pixel(0, 0), Pixel(1919, 1199), Pixel(960, 600), Pixel(100, 1000)}) {
    const Eigen::Vector2d m = camera.undistortPixel(pixel);
    const Vector3 air = Vector3(m.x(), m.y(), 1.0).normalized();
    const Ray ray = camera.pixelToRay(pixel);
    // The ray leaves from the outer surface of the port.
    EXPECT_NEAR(port.normal.dot(ray.origin), port.distance_m + port.thickness_m, 1e-15);
    // n_air sin(air) = n_water sin(water) across the whole port, and the ray stays in the plane of
    // incidence.
    const double sin_air = air.cross(port.normal).norm();
    const double sin_water = ray.direction.cross(port.normal).norm();
    EXPECT_NEAR(port.n_air * sin_air, port.n_water * sin_water, 1e-12);
    worst_snell = std::max(worst_snell, std::abs(port.n_air * sin_air - port.n_water * sin_water));
    EXPECT_NEAR(ray.direction.dot(air.cross(port.normal)), 0.0, 1e-12);
  }
  std::cout << "[ measure  ] |n_air sin(air) - n_water sin(water)|: worst " << worst_snell << "\n";
}

TEST_F(CameraModelTest, PortProjectionIsConsistentWithTheTracedRay) {
  // The point a ray reaches projects back onto the ray's pixel, and points behind the port do not
  // project at all.
  const CameraModel camera(referenceIntrinsics(), referencePort());
  EXPECT_FALSE(camera.project(Point3(0.0, 0.0, 0.015)).has_value());  // inside the port
  EXPECT_FALSE(camera.project(Point3(0.0, 0.0, -1.0)).has_value());
  const auto centre = camera.project(camera.pixelToRay(Pixel(962.3, 597.8)).at(2.0));
  ASSERT_TRUE(centre.has_value());
  EXPECT_NEAR(centre->x(), 962.3, 1e-6);
}

TEST(InWaterPinhole, ScalesFocalLengthBySnellsViewAngle) {
  Intrinsics air = referenceIntrinsics();
  const Intrinsics water = inWaterPinhole(air, 1.0, 1.333);
  // The view angle across half the image obeys Snell's law.
  const double half_w = 0.5 * air.width;
  const double view_air = std::atan(half_w / air.fx);
  const double view_water = std::atan(half_w / water.fx);
  EXPECT_NEAR(std::sin(view_air), 1.333 * std::sin(view_water), 1e-12);
  // Near the paraxial value 1.333 f, slightly above it at this field of view.
  EXPECT_GT(water.fx / air.fx, 1.333);
  EXPECT_LT(water.fx / air.fx, 1.333 * 1.05);
  EXPECT_EQ(water.cx, air.cx);
  EXPECT_EQ(water.distortion, air.distortion);
}

}  // namespace
}  // namespace scanner
