// The residuals of the calibration solvers, one Ceres functor each (../shared/STYLE.md, "Ceres"): a static
// Create(), a templated operator(), const members, block sizes at the AutoDiffCostFunction
// arguments. Each has a test on fixed numbers (test/core/test_calibration_residuals.cpp). And the
// solvers' options, in one place. Internal to the core library: it pulls in Ceres, which nothing
// outside the calibration code needs to compile.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include <ceres/autodiff_cost_function.h>
#include <ceres/covariance.h>
#include <ceres/rotation.h>
#include <ceres/solver.h>

#include "scanner/core/types.h"

namespace scanner {
namespace residuals {

// A pose block of 6 doubles: angle-axis rotation (rad) then translation (m) of a_T_b.
constexpr int kPoseSize = 6;
// Intrinsics block: fx, fy, cx, cy (px). Distortion block: k1, k2, p1, p2, k3 (plumb_bob).
constexpr int kIntrinsicsSize = 4;
constexpr int kDistortionSize = 5;

// A rigid transform as a pose block, and back.
inline std::array<double, kPoseSize> poseBlock(const Rigid3& a_T_b) {
  const Eigen::AngleAxisd aa(a_T_b.linear());
  const Vector3 r = aa.angle() * aa.axis();
  const Vector3& t = a_T_b.translation();
  return {r.x(), r.y(), r.z(), t.x(), t.y(), t.z()};
}

inline Rigid3 poseFromBlock(const double* block) {
  const Vector3 r(block[0], block[1], block[2]);
  Rigid3 pose = Rigid3::Identity();
  const double angle = r.norm();
  if (angle > 0) pose.linear() = Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
  pose.translation() = Vector3(block[3], block[4], block[5]);
  return pose;
}

// The median of the solvers' residual statistics (0 for none).
inline double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  return values[mid];
}

// Covariance options for the solvers: sparse QR where every view has its own pose block (hundreds
// of views make a dense SVD slow), a dense SVD for the small problems.
inline ceres::Covariance::Options covarianceOptions(bool sparse) {
  ceres::Covariance::Options options;
  if (sparse) {
    options.algorithm_type = ceres::SPARSE_QR;
  } else {
    options.algorithm_type = ceres::DENSE_SVD;
    options.null_space_rank = -1;
  }
  return options;
}

// The standard deviations (rad) of a unit normal's direction, largest first: the square roots of
// its covariance's two eigenvalues across it (3x3 block in the ambient space, scaled by variance).
inline std::array<double, 2> normalSigmasRad(const double covariance[9], double variance) {
  const Eigen::Map<const Eigen::Matrix3d> c(covariance);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c * variance);
  return {std::sqrt(std::max(0.0, eig.eigenvalues()(2))),
          std::sqrt(std::max(0.0, eig.eigenvalues()(1)))};
}

// The median of a 2D error's norm over its sigma for a 2D Gaussian (Rayleigh median).
constexpr double kRayleighMedian = 1.1774100225154747;

// a_T_b applied to a point of frame b: the pose block's rotation, then its translation.
template <typename T, typename P>
void transformPoint(const T* pose, const P point_b[3], T point_a[3]) {
  const T p[3] = {T(point_b[0]), T(point_b[1]), T(point_b[2])};
  ceres::AngleAxisRotatePoint(pose, p, point_a);
  point_a[0] += pose[3];
  point_a[1] += pose[4];
  point_a[2] += pose[5];
}

// The plumb_bob model of cv::projectPoints: a point in camera_optical to its pixel.
template <typename T>
void projectPlumbBob(const T* intrinsics, const T* distortion, const T point[3], T pixel[2]) {
  const T x = point[0] / point[2];
  const T y = point[1] / point[2];
  const T r2 = x * x + y * y;
  const T radial =
      T(1) + r2 * (distortion[0] + r2 * (distortion[1] + r2 * distortion[4]));
  const T xd = x * radial + T(2) * distortion[2] * x * y + distortion[3] * (r2 + T(2) * x * x);
  const T yd = y * radial + distortion[2] * (r2 + T(2) * y * y) + T(2) * distortion[3] * x * y;
  pixel[0] = intrinsics[0] * xd + intrinsics[2];
  pixel[1] = intrinsics[1] * yd + intrinsics[3];
}

// Snell's law for a unit direction d crossing an interface whose unit normal n points the way the
// ray travels (n . d > 0), from index n1 into n2 (eta = n1 / n2). No total internal reflection
// occurs for the air -> port -> water sequence within a camera's field of view.
template <typename T>
void refractAlong(const T d[3], const T n[3], const T& eta, T out[3]) {
  const T c = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
  const T k = T(1) - eta * eta * (T(1) - c * c);
  const T s = (k > T(0) ? ceres::sqrt(k) : T(0)) - eta * c;
  for (int i = 0; i < 3; ++i) out[i] = eta * d[i] + s * n[i];
}

// How far a point misses a ray, as the angle seen from the ray's origin scaled by a focal length:
// roughly pixels. Three components of which two are independent (the one along the ray is 0).
template <typename T, typename O>
void rayMissPixels(const O origin[3], const O direction[3], const T point[3], double focal_px,
                   T residual[3]) {
  const T w[3] = {point[0] - T(origin[0]), point[1] - T(origin[1]), point[2] - T(origin[2])};
  const T along = w[0] * T(direction[0]) + w[1] * T(direction[1]) + w[2] * T(direction[2]);
  for (int i = 0; i < 3; ++i) {
    residual[i] = T(focal_px) * (w[i] - along * T(direction[i])) / along;
  }
}

// Reprojection of one target corner in one view, pixels: the camera calibration.
struct ReprojectionError {
  ReprojectionError(const Point3& point_target, const Pixel& observed)
      : point{point_target.x(), point_target.y(), point_target.z()},
        observed_u(observed.x()), observed_v(observed.y()) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* camera_T_target,
                  T* residual) const {
    T p[3];
    transformPoint(camera_T_target, point, p);
    T pixel[2];
    projectPlumbBob(intrinsics, distortion, p, pixel);
    residual[0] = pixel[0] - T(observed_u);
    residual[1] = pixel[1] - T(observed_v);
    return true;
  }

  static ceres::CostFunction* Create(const Point3& point_target, const Pixel& observed) {
    return new ceres::AutoDiffCostFunction<ReprojectionError,
                                           2,   // pixel residual (u, v)
                                           4,   // fx, fy, cx, cy
                                           5,   // k1, k2, p1, p2, k3
                                           6>(  // camera_T_target
        new ReprojectionError(point_target, observed));
  }

  const double point[3];
  const double observed_u, observed_v;
};

// A target corner against the ray its pixel sees through a flat port whose normal and distance
// are unknown; the in-air intrinsics are fixed, so the ray inside the housing is a constant.
struct PortRayError {
  PortRayError(const Vector3& air_direction, const Point3& point_target, double thickness_m,
               double n_air, double n_port, double n_water, double focal_px)
      : air{air_direction.x(), air_direction.y(), air_direction.z()},
        point{point_target.x(), point_target.y(), point_target.z()},
        thickness_m(thickness_m), n_air(n_air), n_port(n_port), n_water(n_water),
        focal_px(focal_px) {}

  template <typename T>
  bool operator()(const T* normal, const T* distance_m, const T* camera_T_target,
                  T* residual) const {
    const T d_air[3] = {T(air[0]), T(air[1]), T(air[2])};
    const T cos_air = normal[0] * d_air[0] + normal[1] * d_air[1] + normal[2] * d_air[2];
    T inner[3], d_port[3], outer[3], d_water[3];
    for (int i = 0; i < 3; ++i) inner[i] = d_air[i] * (distance_m[0] / cos_air);
    refractAlong(d_air, normal, T(n_air / n_port), d_port);
    const T cos_port = normal[0] * d_port[0] + normal[1] * d_port[1] + normal[2] * d_port[2];
    for (int i = 0; i < 3; ++i) outer[i] = inner[i] + d_port[i] * (T(thickness_m) / cos_port);
    refractAlong(d_port, normal, T(n_port / n_water), d_water);
    T p[3];
    transformPoint(camera_T_target, point, p);
    rayMissPixels(outer, d_water, p, focal_px, residual);
    return true;
  }

  static ceres::CostFunction* Create(const Vector3& air_direction, const Point3& point_target,
                                     double thickness_m, double n_air, double n_port,
                                     double n_water, double focal_px) {
    return new ceres::AutoDiffCostFunction<PortRayError,
                                           3,   // miss across the ray, ~px (rank 2)
                                           3,   // port normal (unit, on a sphere manifold)
                                           1,   // camera centre to inner surface, m
                                           6>(  // camera_T_target
        new PortRayError(air_direction, point_target, thickness_m, n_air, n_port, n_water,
                         focal_px));
  }

  const double air[3];
  const double point[3];
  const double thickness_m, n_air, n_port, n_water, focal_px;
};

// A target corner against the fixed ray its pixel sees (any camera model, port included): the
// pose of a target for a calibrated camera.
struct RayPointError {
  RayPointError(const Ray& ray_camera, const Point3& point_target, double focal_px)
      : origin{ray_camera.origin.x(), ray_camera.origin.y(), ray_camera.origin.z()},
        direction{ray_camera.direction.x(), ray_camera.direction.y(), ray_camera.direction.z()},
        point{point_target.x(), point_target.y(), point_target.z()}, focal_px(focal_px) {}

  template <typename T>
  bool operator()(const T* camera_T_target, T* residual) const {
    T p[3];
    transformPoint(camera_T_target, point, p);
    rayMissPixels(origin, direction, p, focal_px, residual);
    return true;
  }

  static ceres::CostFunction* Create(const Ray& ray_camera, const Point3& point_target,
                                     double focal_px) {
    return new ceres::AutoDiffCostFunction<RayPointError,
                                           3,   // miss across the ray, ~px (rank 2)
                                           6>(  // camera_T_target
        new RayPointError(ray_camera, point_target, focal_px));
  }

  const double origin[3];
  const double direction[3];
  const double point[3];
  const double focal_px;
};

// The camera's mount on the rotor with yaw 0 by the frame convention (scanner_rotor x is the
// optical axis's direction across the joint axis): rotor_R_camera = L * Rx(-tilt) * Rz(roll),
// L the level camera (optical z = rotor x, optical x = -rotor y, optical y = -rotor z). A point of
// scanner_rotor into camera_optical: R^T (p - t).
template <typename T>
void rotorToCamera(const T* tilt_roll, const T* translation, const T p_rotor[3], T p_camera[3]) {
  const T q[3] = {p_rotor[0] - translation[0], p_rotor[1] - translation[1],
                  p_rotor[2] - translation[2]};
  // L^T q: optical (x, y, z) = (-q_y, -q_z, q_x).
  const T l[3] = {-q[1], -q[2], q[0]};
  // Rx(-tilt)^T = Rx(tilt).
  const T ct = ceres::cos(tilt_roll[0]), st = ceres::sin(tilt_roll[0]);
  const T a[3] = {l[0], ct * l[1] - st * l[2], st * l[1] + ct * l[2]};
  // Rz(roll)^T = Rz(-roll).
  const T cr = ceres::cos(tilt_roll[1]), sr = ceres::sin(tilt_roll[1]);
  p_camera[0] = cr * a[0] + sr * a[1];
  p_camera[1] = -sr * a[0] + cr * a[1];
  p_camera[2] = a[2];
}

// A fixture corner seen at one encoder reading against its pixel's fixed ray: the rotation-axis
// calibration. The fixture's pose in scanner_base is a block (constant when surveyed).
struct AxisRayError {
  AxisRayError(const Ray& ray_camera, const Point3& point_fixture, double encoder_rad,
               double focal_px)
      : origin{ray_camera.origin.x(), ray_camera.origin.y(), ray_camera.origin.z()},
        direction{ray_camera.direction.x(), ray_camera.direction.y(), ray_camera.direction.z()},
        point{point_fixture.x(), point_fixture.y(), point_fixture.z()},
        encoder_rad(encoder_rad), focal_px(focal_px) {}

  template <typename T>
  bool operator()(const T* tilt_roll, const T* translation, const T* encoder_offset,
                  const T* base_T_fixture, const T* encoder_error, T* residual) const {
    T p_base[3];
    transformPoint(base_T_fixture, point, p_base);
    // scanner_rotor = Rz(joint)^T scanner_base, joint = encoder - offset + this view's error.
    const T joint = T(encoder_rad) - encoder_offset[0] + encoder_error[0];
    const T c = ceres::cos(joint), s = ceres::sin(joint);
    const T p_rotor[3] = {c * p_base[0] + s * p_base[1], -s * p_base[0] + c * p_base[1],
                          p_base[2]};
    T p_camera[3];
    rotorToCamera(tilt_roll, translation, p_rotor, p_camera);
    rayMissPixels(origin, direction, p_camera, focal_px, residual);
    return true;
  }

  static ceres::CostFunction* Create(const Ray& ray_camera, const Point3& point_fixture,
                                     double encoder_rad, double focal_px) {
    return new ceres::AutoDiffCostFunction<AxisRayError,
                                           3,   // miss across the ray, ~px (rank 2)
                                           2,   // camera tilt, roll on the rotor, rad
                                           3,   // camera position in scanner_rotor, m
                                           1,   // encoder offset, rad
                                           6,   // base_T_fixture
                                           1>(  // this view's encoder error, rad
        new AxisRayError(ray_camera, point_fixture, encoder_rad, focal_px));
  }

  const double origin[3];
  const double direction[3];
  const double point[3];
  const double encoder_rad, focal_px;
};

// A view's encoder error against the encoder's own uncertainty (quantisation and noise), scaled
// to the pixel residuals: error / sigma_rad * sigma_px. It lets each view turn by what its
// fixture corners show while the encoder readings still fix the offset on average.
struct EncoderPriorError {
  EncoderPriorError(double sigma_rad, double sigma_px) : scale(sigma_px / sigma_rad) {}

  template <typename T>
  bool operator()(const T* encoder_error, T* residual) const {
    residual[0] = T(scale) * encoder_error[0];
    return true;
  }

  static ceres::CostFunction* Create(double sigma_rad, double sigma_px) {
    return new ceres::AutoDiffCostFunction<EncoderPriorError,
                                           1,   // scaled error, ~px
                                           1>(  // this view's encoder error, rad
        new EncoderPriorError(sigma_rad, sigma_px));
  }

  const double scale;
};

// Signed distance of a laser point from its sheet n . X + d = 0, metres: the laser-plane fit.
struct PlanePointError {
  explicit PlanePointError(const Point3& point_camera)
      : point{point_camera.x(), point_camera.y(), point_camera.z()} {}

  template <typename T>
  bool operator()(const T* normal, const T* d, T* residual) const {
    residual[0] = normal[0] * T(point[0]) + normal[1] * T(point[1]) + normal[2] * T(point[2]) +
                  d[0];
    return true;
  }

  static ceres::CostFunction* Create(const Point3& point_camera) {
    return new ceres::AutoDiffCostFunction<PlanePointError,
                                           1,   // signed distance, m
                                           3,   // unit normal (sphere manifold)
                                           1>(  // d, m
        new PlanePointError(point_camera));
  }

  const double point[3];
};

// The kinds of problem the calibrations solve, and the Ceres options each is solved with.
enum class SolveKind {
  // The camera's and the port's adjustments: many views, six pose parameters each, around a few
  // shared ones. The Schur complement eliminates the poses (DENSE_SCHUR). Residuals are pixels.
  kBundle,
  // One view's pose alone: six parameters, nothing to eliminate (DENSE_QR). Pixels.
  kPose,
  // The laser planes and the rotation axis: planes, poses and a few shared parameters, a small
  // dense problem (DENSE_QR). Residuals are metres, so costs and gradients are some 1e-6 of a
  // pixel problem's: the gradient tolerance, which is absolute, is two orders tighter, and the
  // others with it.
  kMetric,
};

// Every solve: at most 200 iterations, one thread (the tools run one solve at a time, and a
// run repeats exactly).
inline ceres::Solver::Options solverOptions(SolveKind kind) {
  ceres::Solver::Options options;
  options.linear_solver_type = kind == SolveKind::kBundle ? ceres::DENSE_SCHUR : ceres::DENSE_QR;
  options.max_num_iterations = 200;
  const double tolerance = kind == SolveKind::kMetric ? 1e-14 : 1e-12;
  options.function_tolerance = tolerance;
  options.gradient_tolerance = tolerance;
  options.parameter_tolerance = tolerance;
  options.num_threads = 1;
  return options;
}

}  // namespace residuals
}  // namespace scanner
