// Each calibration residual on fixed parameter blocks, against numbers worked out by hand.
#include <cmath>

#include <gtest/gtest.h>

#include "calibration_residuals.h"  // internal to the core (src/core)
#include "scanner/core/camera_model.h"

namespace scanner {
namespace {

using namespace residuals;

const double kIdentityPose[6] = {0, 0, 0, 0, 0, 0};

TEST(CalibrationResiduals, ReprojectionPinholeAndRotation) {
  const double intrinsics[4] = {500, 400, 320, 240};
  const double no_distortion[5] = {0, 0, 0, 0, 0};
  double r[2];
  // (0.1, 0.2, 1) -> (320 + 50, 240 + 80) = (370, 320); observed (371, 318).
  ReprojectionError(Point3(0.1, 0.2, 1.0), Pixel(371, 318))(intrinsics, no_distortion,
                                                            kIdentityPose, r);
  EXPECT_NEAR(r[0], -1.0, 1e-12);
  EXPECT_NEAR(r[1], 2.0, 1e-12);
  // 90 degrees about z, then 1 m further: (1, 0, 1) -> (0, 1, 2) -> (320, 240 + 200).
  const double pose[6] = {0, 0, M_PI / 2, 0, 0, 1};
  ReprojectionError(Point3(1, 0, 1), Pixel(320, 440))(intrinsics, no_distortion, pose, r);
  EXPECT_NEAR(r[0], 0.0, 1e-9);
  EXPECT_NEAR(r[1], 0.0, 1e-9);
}

TEST(CalibrationResiduals, ReprojectionDistortionTerms) {
  const double intrinsics[4] = {500, 500, 320, 240};
  double r[2];
  // k1 = 0.1 at x = 0.5: r2 = 0.25, radial 1.025, u = 320 + 500 * 0.5125 = 576.25.
  const double k1[5] = {0.1, 0, 0, 0, 0};
  ReprojectionError(Point3(0.5, 0, 1), Pixel(0, 0))(intrinsics, k1, kIdentityPose, r);
  EXPECT_NEAR(r[0], 576.25, 1e-9);
  EXPECT_NEAR(r[1], 240.0, 1e-9);
  // p1 = 0.01 at (0.5, 0.2): xd = 0.5 + 2 p1 x y = 0.502, yd = 0.2 + p1 (r2 + 2 y^2) = 0.20370.
  const double p1[5] = {0, 0, 0.01, 0, 0};
  ReprojectionError(Point3(0.5, 0.2, 1), Pixel(0, 0))(intrinsics, p1, kIdentityPose, r);
  EXPECT_NEAR(r[0], 320 + 500 * 0.502, 1e-9);
  EXPECT_NEAR(r[1], 240 + 500 * 0.2037, 1e-9);
  // k3 = 1 at x = 0.5: radial 1 + 0.25^3 = 1.015625.
  const double k3[5] = {0, 0, 0, 0, 1.0};
  ReprojectionError(Point3(0.5, 0, 1), Pixel(0, 0))(intrinsics, k3, kIdentityPose, r);
  EXPECT_NEAR(r[0], 320 + 500 * 0.5 * 1.015625, 1e-9);
}

TEST(CalibrationResiduals, PortRayAtNormalIncidenceAndAgainstTheCameraModel) {
  const double normal[3] = {0, 0, 1};
  const double distance = 0.010;
  double r[3];
  // Straight through: the ray leaves the port at z = 0.022; a point 1 mm off at z = 1 misses it
  // by 1 mm at 0.978 m: 1000 * 0.001 / 0.978 px.
  PortRayError(Vector3::UnitZ(), Point3(0.001, 0, 1.0), 0.012, 1.0, 1.49, 1.333, 1000.0)(
      normal, &distance, kIdentityPose, r);
  EXPECT_NEAR(r[0], 1000.0 * 0.001 / 0.978, 1e-9);
  EXPECT_NEAR(r[1], 0.0, 1e-12);
  EXPECT_NEAR(r[2], 0.0, 1e-12);
  // A tilted port: a point the camera model projects to a pixel lies on that pixel's ray.
  Intrinsics k;
  k.width = 1920;
  k.height = 1200;
  k.fx = k.fy = 2133.0;
  k.cx = 959.5;
  k.cy = 599.5;
  FlatPort port;
  port.normal = Vector3(0.05, -0.03, 1.0).normalized();
  port.distance_m = 0.012;
  port.thickness_m = 0.010;
  const CameraModel camera(k, port);
  const double tilted[3] = {port.normal.x(), port.normal.y(), port.normal.z()};
  const Point3 point(0.4, -0.3, 1.7);
  const Pixel pixel = *camera.project(point);
  const Eigen::Vector2d m = CameraModel(k).undistortPixel(pixel);
  const Vector3 air = Vector3(m.x(), m.y(), 1.0).normalized();
  PortRayError(air, point, port.thickness_m, 1.0, 1.49, 1.333, k.fx)(tilted, &port.distance_m,
                                                                     kIdentityPose, r);
  EXPECT_LT(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1e-6);
}

TEST(CalibrationResiduals, RayPoint) {
  Ray ray;  // from the origin along z
  double r[3];
  RayPointError(ray, Point3(0.002, -0.001, 2.0), 1000.0)(kIdentityPose, r);
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_NEAR(r[1], -0.5, 1e-12);
  EXPECT_NEAR(r[2], 0.0, 1e-12);
  // The pose moves the point onto the ray.
  const double pose[6] = {0, 0, 0, -0.002, 0.001, 0};
  RayPointError(ray, Point3(0.002, -0.001, 2.0), 1000.0)(pose, r);
  EXPECT_NEAR(std::hypot(r[0], r[1]), 0.0, 1e-12);
}

TEST(CalibrationResiduals, AxisRayJointAngleAndOffset) {
  Ray ray;  // the optical axis
  const double level[2] = {0, 0};
  const double at_axis[3] = {0, 0, 0};
  const double no_offset = 0.0;
  double r[3];
  // A level camera looks along rotor x: the base point (2, -0.002, 0.001) at joint 0 is optical
  // (0.002, -0.001, 2).
  const double no_error = 0.0;
  AxisRayError(ray, Point3(2, -0.002, 0.001), 0.0, 1000.0)(level, at_axis, &no_offset,
                                                          kIdentityPose, &no_error, r);
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_NEAR(r[1], -0.5, 1e-12);
  // At an encoder reading of pi/2 the camera looks along base y.
  AxisRayError(ray, Point3(0, 2, 0), M_PI / 2, 1000.0)(level, at_axis, &no_offset, kIdentityPose,
                                                      &no_error, r);
  EXPECT_NEAR(std::hypot(r[0], r[1]), 0.0, 1e-9);
  // An offset of pi/2 takes that back: the joint is at 0 and base x is seen again.
  const double quarter = M_PI / 2;
  AxisRayError(ray, Point3(2, 0, 0), M_PI / 2, 1000.0)(level, at_axis, &quarter, kIdentityPose,
                                                      &no_error, r);
  EXPECT_NEAR(std::hypot(r[0], r[1]), 0.0, 1e-9);
  // So does an encoder error of -pi/2 for this view alone.
  const double minus_quarter = -M_PI / 2;
  AxisRayError(ray, Point3(2, 0, 0), M_PI / 2, 1000.0)(level, at_axis, &no_offset, kIdentityPose,
                                                      &minus_quarter, r);
  EXPECT_NEAR(std::hypot(r[0], r[1]), 0.0, 1e-9);
}

TEST(CalibrationResiduals, EncoderPrior) {
  // An error of one sigma weighs as much as one sigma of corner noise.
  const double error = 0.0005;
  double r;
  EncoderPriorError(0.0005, 0.2)(&error, &r);
  EXPECT_NEAR(r, 0.2, 1e-15);
}

TEST(CalibrationResiduals, RotorToCameraMatchesTheRigMountConvention) {
  // rotor_R_camera = L * Rx(-tilt) * Rz(roll), as config/sim_rig.yaml's mount is read.
  const double tilt = 15.0 * M_PI / 180, roll = 3.0 * M_PI / 180;
  Eigen::Matrix3d level;
  level.col(0) = -Vector3::UnitY();
  level.col(1) = -Vector3::UnitZ();
  level.col(2) = Vector3::UnitX();
  const Eigen::Matrix3d r = level * Eigen::AngleAxisd(-tilt, Vector3::UnitX()).toRotationMatrix() *
                            Eigen::AngleAxisd(roll, Vector3::UnitZ()).toRotationMatrix();
  const Vector3 t(0.05, 0.25, -0.01);
  const Point3 p_rotor(1.3, -0.4, 0.7);
  const Point3 expected = r.transpose() * (p_rotor - t);
  const double tilt_roll[2] = {tilt, roll};
  const double p[3] = {p_rotor.x(), p_rotor.y(), p_rotor.z()};
  double out[3];
  rotorToCamera(tilt_roll, t.data(), p, out);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(out[i], expected[i], 1e-12);
}

TEST(CalibrationResiduals, PlanePoint) {
  const double normal[3] = {0, 0, 1};
  const double d = -2.0;
  double r;
  PlanePointError(Point3(1, 1, 2.5))(normal, &d, &r);
  EXPECT_NEAR(r, 0.5, 1e-15);
}

}  // namespace
}  // namespace scanner
