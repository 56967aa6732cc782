// Planes, rigid transforms and refraction: the small geometric toolkit of the core.
#pragma once

#include <algorithm>
#include <optional>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {

// The plane n . X + d = 0; n is unit length, d in metres. Laser sheets are planes in
// camera_optical (docs/design.md, "Geometry").
struct Plane {
  Vector3 normal = Vector3::UnitZ();
  double d = 0.0;

  // Signed distance of p from the plane, metres; positive on the side the normal points to.
  double signedDistance(const Point3& p) const { return normal.dot(p) + d; }

  // The plane through `point` with unit `normal`.
  static Plane throughPoint(const Vector3& normal, const Point3& point);

  // The same plane expressed in frame a, given a_T_b and this plane in frame b.
  Plane transformed(const Rigid3& a_T_b) const;
};

// Ray parameter t >= min_t at which the ray meets the plane; nullopt when it is parallel to the
// plane (|n . direction| < 1e-12) or the intersection lies behind min_t.
std::optional<double> intersect(const Ray& ray, const Plane& plane, double min_t = 0.0);

// Snell's law in vector form: the unit direction of `incident` (unit) after crossing an interface
// with unit `normal` from index n1 into index n2. The normal may point either way. nullopt on total
// internal reflection.
std::optional<Vector3> refract(const Vector3& incident, const Vector3& normal, double n1,
                               double n2);

// Rigid transform from a translation (metres) and roll, pitch, yaw (degrees, applied as
// R = Rz(yaw) * Ry(pitch) * Rx(roll), the URDF / REP 103 convention).
Rigid3 rigidFromRpyDeg(const Vector3& translation_m, const Vector3& rpy_deg);
// The roll, pitch and yaw (degrees, Rz * Ry * Rx) of a rotation; pitch within +-90.
Vector3 rpyDegOf(const Eigen::Matrix3d& rotation);

// Rotation by angle_rad about the z axis: scanner_base_T_scanner_rotor for a joint angle.
Rigid3 rotationAboutZ(double angle_rad);

constexpr double kPi = 3.14159265358979323846;
inline double degToRad(double deg) { return deg * kPi / 180.0; }

// The median of the values, the mean of the middle two for an even count; `if_empty` for none.
template <typename T>
double medianOf(std::vector<T> values, double if_empty) {
  if (values.empty()) return if_empty;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + mid));
  }
  return m;
}
inline double radToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace scanner
