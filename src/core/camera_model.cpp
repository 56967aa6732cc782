#include "scanner/core/camera_model.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "scanner/core/geometry.h"

namespace scanner {
namespace {

// tan(asin(k * s)) and its derivative in s: the slope of a ray whose sine is k * s.
struct Slope {
  double value;
  double derivative;
};
Slope slopeOf(double k, double s) {
  const double ks = k * s;
  const double c2 = 1.0 - ks * ks;
  const double c = std::sqrt(c2);
  return {ks / c, k / (c2 * c)};
}

}  // namespace

CameraModel::CameraModel(const Intrinsics& intrinsics, std::optional<FlatPort> port)
    : intrinsics_(intrinsics), port_(std::move(port)) {
  if (intrinsics_.fx <= 0.0 || intrinsics_.fy <= 0.0) {
    throw std::invalid_argument("CameraModel: focal lengths must be positive");
  }
  if (port_) port_->normal.normalize();
}

Pixel CameraModel::distortNormalized(const Eigen::Vector2d& m) const {
  const auto& k = intrinsics_.distortion;
  const double x = m.x(), y = m.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  const double xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
  const double yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
  return Pixel(intrinsics_.fx * xd + intrinsics_.cx, intrinsics_.fy * yd + intrinsics_.cy);
}

Eigen::Vector2d CameraModel::undistortPixel(const Pixel& pixel) const {
  const auto& k = intrinsics_.distortion;
  const Eigen::Vector2d target((pixel.x() - intrinsics_.cx) / intrinsics_.fx,
                               (pixel.y() - intrinsics_.cy) / intrinsics_.fy);
  Eigen::Vector2d m = target;
  // Newton on D(m) = target with the analytic Jacobian; converges in a few steps for any
  // distortion a real lens has, and to machine precision (cv::undistortPoints stops far earlier).
  for (int iter = 0; iter < 50; ++iter) {
    const double x = m.x(), y = m.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    const double dradial_dr2 = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[4]);
    const double xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
    const double yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
    Eigen::Matrix2d j;
    j(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * k[2] * y + 6.0 * k[3] * x;
    j(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * k[2] * x + 2.0 * k[3] * y;
    j(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * k[2] * x + 2.0 * k[3] * y;
    j(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * k[2] * y + 2.0 * k[3] * x;
    const Eigen::Vector2d step = j.inverse() * (Eigen::Vector2d(xd, yd) - target);
    m -= step;
    if (step.lpNorm<Eigen::Infinity>() < 1e-16 * (1.0 + m.lpNorm<Eigen::Infinity>())) break;
  }
  return m;
}

bool CameraModel::inImage(const Pixel& p) const {
  return p.x() >= -0.5 && p.y() >= -0.5 && p.x() < intrinsics_.width - 0.5 &&
         p.y() < intrinsics_.height - 0.5;
}

Ray CameraModel::pixelToRay(const Pixel& pixel) const {
  const Eigen::Vector2d m = undistortPixel(pixel);
  const Vector3 dir_air = Vector3(m.x(), m.y(), 1.0).normalized();
  if (!port_) return Ray{Point3::Zero(), dir_air};

  const FlatPort& port = *port_;
  const double cos_air = port.normal.dot(dir_air);
  if (cos_air <= 0.0) {
    throw std::invalid_argument("CameraModel::pixelToRay: pixel looks away from the port");
  }
  const Point3 inner = dir_air * (port.distance_m / cos_air);
  // Refraction into a denser medium never fails; the port and water are both denser than air.
  const auto dir_port = refract(dir_air, port.normal, port.n_air, port.n_port);
  if (!dir_port) throw std::invalid_argument("CameraModel::pixelToRay: no ray enters the port");
  const Point3 outer = inner + *dir_port * (port.thickness_m / port.normal.dot(*dir_port));
  const auto dir_water = refract(*dir_port, port.normal, port.n_port, port.n_water);
  if (!dir_water) throw std::invalid_argument("CameraModel::pixelToRay: no ray leaves the port");
  return Ray{outer, *dir_water};
}

std::optional<Vector3> CameraModel::airDirectionTo(const Point3& p) const {
  if (!port_) {
    if (p.z() <= 0.0) return std::nullopt;
    return p.normalized();
  }
  const FlatPort& port = *port_;
  const Vector3& n = port.normal;
  const double axial = n.dot(p);
  const double water_depth = axial - port.distance_m - port.thickness_m;
  if (water_depth <= 0.0) return std::nullopt;
  const Vector3 radial_vec = p - axial * n;
  const double rho = radial_vec.norm();
  if (rho < 1e-300) return n;

  // The radial offset reached at the point's depth by the ray whose sine in air is s:
  //   r(s) = d tan(a) + t tan(g) + w tan(w'),  sin g = s na/ng, sin w' = s na/nw.
  // r is strictly increasing in s, so a safeguarded Newton iteration finds the unique root.
  const double k_port = port.n_air / port.n_port;
  const double k_water = port.n_air / port.n_water;
  const double s_max = std::min({1.0, 1.0 / k_port, 1.0 / k_water});
  auto residual = [&](double s, double* derivative) {
    const Slope a = slopeOf(1.0, s), g = slopeOf(k_port, s), w = slopeOf(k_water, s);
    *derivative = port.distance_m * a.derivative + port.thickness_m * g.derivative +
                  water_depth * w.derivative;
    return port.distance_m * a.value + port.thickness_m * g.value + water_depth * w.value - rho;
  };
  double lo = 0.0, hi = s_max * (1.0 - 1e-15);
  // Paraxial start: tan ~ sin, so r ~ s (d + t k_port + w k_water).
  double s = std::min(rho / (port.distance_m + port.thickness_m * k_port + water_depth * k_water),
                      0.5 * (lo + hi));
  for (int iter = 0; iter < 100; ++iter) {
    double dr = 0.0;
    const double r = residual(s, &dr);
    if (r > 0.0) hi = s; else lo = s;
    double next = s - r / dr;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    const double step = std::abs(next - s);
    s = next;
    if (step <= 4.0 * std::numeric_limits<double>::epsilon() * s) break;
  }
  const Vector3 e = radial_vec / rho;
  return Vector3(s * e + std::sqrt(1.0 - s * s) * n);
}

std::optional<Pixel> CameraModel::project(const Point3& point_camera) const {
  const auto dir = airDirectionTo(point_camera);
  if (!dir || dir->z() <= 0.0) return std::nullopt;
  return distortNormalized(Eigen::Vector2d(dir->x() / dir->z(), dir->y() / dir->z()));
}

Intrinsics inWaterPinhole(const Intrinsics& in_air, double n_air, double n_water) {
  auto scaled = [&](double f, double half_size) {
    const double view_air = std::atan(half_size / f);
    const double view_water = std::asin(n_air / n_water * std::sin(view_air));
    return half_size / std::tan(view_water);
  };
  Intrinsics out = in_air;
  out.fx = scaled(in_air.fx, 0.5 * in_air.width);
  out.fy = scaled(in_air.fy, 0.5 * in_air.height);
  return out;
}

}  // namespace scanner
