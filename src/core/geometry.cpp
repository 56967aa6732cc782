#include "scanner/core/geometry.h"

#include <algorithm>
#include <cmath>

namespace scanner {

Plane Plane::throughPoint(const Vector3& normal, const Point3& point) {
  const Vector3 n = normal.normalized();
  return Plane{n, -n.dot(point)};
}

Plane Plane::transformed(const Rigid3& a_T_b) const {
  const Vector3 n_a = a_T_b.linear() * normal;
  // A point on the plane in b is -d * n; move it and re-derive d.
  const Point3 p_a = a_T_b * Point3(-d * normal);
  return Plane{n_a, -n_a.dot(p_a)};
}

std::optional<double> intersect(const Ray& ray, const Plane& plane, double min_t) {
  const double denom = plane.normal.dot(ray.direction);
  if (std::abs(denom) < 1e-12) return std::nullopt;
  const double t = -plane.signedDistance(ray.origin) / denom;
  if (t < min_t) return std::nullopt;
  return t;
}

std::optional<Vector3> refract(const Vector3& incident, const Vector3& normal, double n1,
                               double n2) {
  // Orient the normal against the incident direction so that cos_i > 0.
  Vector3 n = normal;
  double cos_i = -n.dot(incident);
  if (cos_i < 0.0) {
    n = -n;
    cos_i = -cos_i;
  }
  const double eta = n1 / n2;
  const double sin2_t = eta * eta * std::max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t > 1.0) return std::nullopt;
  const double cos_t = std::sqrt(1.0 - sin2_t);
  return Vector3(eta * incident + (eta * cos_i - cos_t) * n).normalized();
}

Rigid3 rigidFromRpyDeg(const Vector3& translation_m, const Vector3& rpy_deg) {
  Rigid3 t = Rigid3::Identity();
  t.linear() = (Eigen::AngleAxisd(degToRad(rpy_deg.z()), Vector3::UnitZ()) *
                Eigen::AngleAxisd(degToRad(rpy_deg.y()), Vector3::UnitY()) *
                Eigen::AngleAxisd(degToRad(rpy_deg.x()), Vector3::UnitX()))
                   .toRotationMatrix();
  t.translation() = translation_m;
  return t;
}

Vector3 rpyDegOf(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return Vector3(roll, pitch, yaw) * 180.0 / kPi;
}

Rigid3 rotationAboutZ(double angle_rad) {
  Rigid3 t = Rigid3::Identity();
  t.linear() = Eigen::AngleAxisd(angle_rad, Vector3::UnitZ()).toRotationMatrix();
  return t;
}

}  // namespace scanner
