#include <gtest/gtest.h>

#include <cmath>

#include "scanner/core/geometry.h"

namespace scanner {
namespace {

TEST(Plane, SignedDistanceAndIntersection) {
  const Plane plane = Plane::throughPoint(Vector3(0, 0, 2), Point3(0, 0, 1.5));
  EXPECT_NEAR(plane.normal.norm(), 1.0, 1e-15);
  EXPECT_NEAR(plane.signedDistance(Point3(3, -1, 2.0)), 0.5, 1e-15);
  const Ray ray{Point3(0.1, 0.2, 0.0), Vector3(0.0, 0.6, 0.8)};
  const auto t = intersect(ray, plane);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(ray.at(*t).z(), 1.5, 1e-14);
  EXPECT_NEAR(*t, 1.5 / 0.8, 1e-14);
  // Behind the origin, and parallel.
  EXPECT_FALSE(intersect(Ray{Point3(0, 0, 2), Vector3(0, 0, 1)}, plane).has_value());
  EXPECT_FALSE(intersect(Ray{Point3(0, 0, 0), Vector3(1, 0, 0)}, plane).has_value());
}

TEST(Plane, TransformKeepsPointsOnThePlane) {
  const Plane plane_b = Plane::throughPoint(Vector3(0.3, -0.2, 0.9), Point3(0.5, 0.1, 2.0));
  const Rigid3 a_T_b = rigidFromRpyDeg(Vector3(0.1, -0.4, 0.25), Vector3(10, -20, 35));
  const Plane plane_a = plane_b.transformed(a_T_b);
  for (const Point3& p_b : {Point3(0.5, 0.1, 2.0), Point3(1.0, 1.0, 0.0), Point3(-1, 2, 3)}) {
    EXPECT_NEAR(plane_a.signedDistance(a_T_b * p_b), plane_b.signedDistance(p_b), 1e-13);
  }
}

TEST(Refract, SnellsLawAndCoplanarity) {
  const Vector3 normal = Vector3(0.1, -0.05, 1.0).normalized();
  for (double angle_deg : {0.0, 10.0, 35.0, 60.0, 85.0}) {
    const Vector3 tangent = normal.cross(Vector3::UnitX()).normalized();
    const Vector3 incident = (std::cos(degToRad(angle_deg)) * normal +
                              std::sin(degToRad(angle_deg)) * tangent).normalized();
    const auto out = refract(incident, normal, 1.0, 1.333);
    ASSERT_TRUE(out.has_value());
    EXPECT_NEAR(out->norm(), 1.0, 1e-15);
    const double sin_in = incident.cross(normal).norm();
    const double sin_out = out->cross(normal).norm();
    EXPECT_NEAR(1.0 * sin_in, 1.333 * sin_out, 1e-12);
    EXPECT_NEAR(out->dot(incident.cross(normal)), 0.0, 1e-12);  // stays in the incidence plane
    EXPECT_GT(out->dot(normal), 0.0);                           // keeps going forward
  }
  // Total internal reflection from water into air beyond the critical angle.
  const Vector3 steep = (normal + 2.0 * normal.cross(Vector3::UnitY()).normalized()).normalized();
  EXPECT_FALSE(refract(steep, normal, 1.333, 1.0).has_value());
}

TEST(Rigid, RpyConventionAndRotationAboutZ) {
  const Rigid3 yaw = rigidFromRpyDeg(Vector3::Zero(), Vector3(0, 0, 90));
  EXPECT_TRUE((yaw * Point3(1, 0, 0)).isApprox(Point3(0, 1, 0), 1e-12));
  const Rigid3 r = rotationAboutZ(kPi / 2);
  EXPECT_TRUE((r * Point3(1, 0, 0)).isApprox(Point3(0, 1, 0), 1e-12));
  const Rigid3 pitch = rigidFromRpyDeg(Vector3(1, 2, 3), Vector3(0, 90, 0));
  EXPECT_TRUE((pitch * Point3(0, 0, 0)).isApprox(Point3(1, 2, 3), 1e-12));
  EXPECT_TRUE((pitch * Point3(1, 0, 0) - Point3(1, 2, 3)).isApprox(Point3(0, 0, -1), 1e-12));
}

}  // namespace
}  // namespace scanner
