#include "scanner/core/camera_calibration.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <sstream>

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "calibration_residuals.h"
#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

using residuals::kRayleighMedian;
using residuals::median;
using residuals::poseBlock;
using residuals::poseFromBlock;
using residuals::SolveKind;
using residuals::solverOptions;

using residuals::kPoseSize;




// A view's corners lie on one plane: the plane frame (origin at their centroid) when they do.
std::optional<Rigid3> planeFrame(const std::vector<Point3>& points) {
  if (points.size() < 4) return std::nullopt;
  Point3 centroid = Point3::Zero();
  for (const Point3& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Point3& p : points) scatter += (p - centroid) * (p - centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d values = eig.eigenvalues();  // ascending
  if (values(0) > 1e-10 * values(2)) return std::nullopt;
  Rigid3 target_T_plane = Rigid3::Identity();
  Eigen::Matrix3d axes;
  axes.col(0) = eig.eigenvectors().col(2);
  axes.col(1) = eig.eigenvectors().col(1);
  axes.col(2) = axes.col(0).cross(axes.col(1));
  target_T_plane.linear() = axes;
  target_T_plane.translation() = centroid;
  return target_T_plane;
}

// Pixels scaled to about [-1, 1] around the image centre, for well-conditioned linear solves.
Eigen::Matrix3d pixelNormalisation(int width, int height) {
  const double s = 2.0 / std::max(width, height);
  Eigen::Matrix3d n;
  n << s, 0, -s * (width - 1) / 2.0, 0, s, -s * (height - 1) / 2.0, 0, 0, 1;
  return n;
}

// Row v_ij of Zhang's constraint matrix for homography columns i and j.
Eigen::Matrix<double, 1, 6> zhangRow(const Eigen::Matrix3d& h, int i, int j) {
  Eigen::Matrix<double, 1, 6> v;
  v << h(0, i) * h(0, j), h(0, i) * h(1, j) + h(1, i) * h(0, j), h(1, i) * h(1, j),
      h(2, i) * h(0, j) + h(0, i) * h(2, j), h(2, i) * h(1, j) + h(1, i) * h(2, j),
      h(2, i) * h(2, j);
  return v;
}

// K (normalised pixels) from the 3x4 DLT projection of a non-planar view.
std::optional<Eigen::Matrix3d> dltIntrinsics(const TargetDetection& view,
                                             const Eigen::Matrix3d& norm) {
  const size_t n = view.size();
  if (n < 6) return std::nullopt;
  Point3 centroid = Point3::Zero();
  for (const Point3& p : view.points) centroid += p;
  centroid /= static_cast<double>(n);
  Eigen::MatrixXd a(2 * n, 12);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = view.points[i] - centroid;
    const Eigen::Vector3d uv = norm * Eigen::Vector3d(view.pixels[i].x(), view.pixels[i].y(), 1);
    Eigen::Matrix<double, 1, 4> xh(x.x(), x.y(), x.z(), 1.0);
    a.row(2 * i) << xh, Eigen::Matrix<double, 1, 4>::Zero(), -uv.x() * xh;
    a.row(2 * i + 1) << Eigen::Matrix<double, 1, 4>::Zero(), xh, -uv.y() * xh;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd p = svd.matrixV().col(11);
  cv::Matx33d m(p(0), p(1), p(2), p(4), p(5), p(6), p(8), p(9), p(10));
  cv::Matx33d k, r;
  cv::RQDecomp3x3(m, k, r);
  if (std::abs(k(2, 2)) < 1e-12) return std::nullopt;
  Eigen::Matrix3d kk;
  cv::cv2eigen(cv::Mat(k), kk);
  kk /= kk(2, 2);
  kk(0, 0) = std::abs(kk(0, 0));
  kk(1, 1) = std::abs(kk(1, 1));
  kk(0, 1) = 0.0;
  return kk;
}

std::optional<Rigid3> pnp(const TargetDetection& view, const Intrinsics& k) {
  if (view.size() < 4) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < view.size(); ++i) {
    object.emplace_back(view.points[i].x(), view.points[i].y(), view.points[i].z());
    image.emplace_back(view.pixels[i].x(), view.pixels[i].y());
  }
  const cv::Matx33d camera(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  const std::vector<double> dist(k.distortion.begin(), k.distortion.end());
  cv::Mat rvec, tvec;
  try {
    // IPPE for a flat target; SQPnP, a global solver, for a 3D one (the DLT start of the
    // iterative solver fails on nearly flat 3D point sets such as a few tags of a ring).
    const bool planar = planeFrame(view.points).has_value();
    if (!cv::solvePnP(object, image, camera, dist, rvec, tvec, false,
                      planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP)) {
      return std::nullopt;
    }
    cv::solvePnPRefineLM(object, image, camera, dist, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  const double block[6] = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                           tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  const Rigid3 pose = poseFromBlock(block);
  // The target's own origin may lie anywhere (a fixture's is often behind the camera); its
  // corners must be in front.
  for (const Point3& p : view.points) {
    if (!((pose * p).z() > 0.0)) return std::nullopt;
  }
  return pose;
}

// The robust rounds shared by the camera and port solves: solve, drop corners far beyond the
// robust sigma and views far worse than the median, solve again, until nothing changes.
// `solve` builds and solves the problem over the active corners of the used views; `error_px`
// gives a corner's current error (px).
struct RobustState {
  std::vector<std::vector<bool>> active;
};

std::string robustRounds(const std::vector<TargetDetection>& views,
                         const CameraCalibrationOptions& options,
                         std::vector<ViewReport>* reports, RobustState* state,
                         const std::function<std::string()>& solve,
                         const std::function<double(size_t, size_t)>& error_px) {
  std::string brief;
  auto view_rms = [&](size_t v) {
    double sum = 0.0;
    int count = 0;
    for (size_t i = 0; i < views[v].size(); ++i) {
      if (!state->active[v][i]) continue;
      const double e = error_px(v, i);
      sum += e * e;
      ++count;
    }
    return count > 0 ? std::sqrt(sum / count) : 0.0;
  };
  for (int round = 0; round < 6; ++round) {
    brief = solve();
    bool changed = false;
    // Whole views first: a view far worse than the others (a moved target, a wrong detection)
    // goes before its corners are judged one by one. Judged by its median corner error, so
    // that one bad corner does not condemn a good view.
    std::vector<double> medians(views.size(), 0.0), typical;
    for (size_t v = 0; v < views.size(); ++v) {
      if (!(*reports)[v].used) continue;
      std::vector<double> e;
      for (size_t i = 0; i < views[v].size(); ++i) {
        if (state->active[v][i]) e.push_back(error_px(v, i));
      }
      medians[v] = median(e);
      typical.push_back(medians[v]);
    }
    const double median_of_medians = median(typical);
    for (size_t v = 0; v < views.size(); ++v) {
      ViewReport& report = (*reports)[v];
      if (!report.used) continue;
      if (medians[v] > std::max(options.outlier_view_factor * median_of_medians,
                                options.min_outlier_px)) {
        std::ostringstream why;
        why.precision(3);
        why << "outlier view: its median corner error " << medians[v] << " px is over "
            << options.outlier_view_factor << " times the typical view's " << median_of_medians
            << " px (a moved target, motion blur or a wrong detection)";
        report.used = false;
        report.rejection = why.str();
        report.rms_px = view_rms(v);
        changed = true;
      }
    }
    std::vector<double> errors;
    for (size_t v = 0; v < views.size(); ++v) {
      if (!(*reports)[v].used) continue;
      for (size_t i = 0; i < views[v].size(); ++i) {
        if (state->active[v][i]) errors.push_back(error_px(v, i));
      }
    }
    const double sigma = median(errors) / kRayleighMedian;
    const double threshold = std::max(options.outlier_sigmas * sigma, options.min_outlier_px);
    for (size_t v = 0; v < views.size(); ++v) {
      ViewReport& report = (*reports)[v];
      if (!report.used) continue;
      int count = 0;
      for (size_t i = 0; i < views[v].size(); ++i) {
        if (!state->active[v][i]) continue;
        if (error_px(v, i) > threshold) {
          state->active[v][i] = false;
          ++report.outliers;
          changed = true;
        } else {
          ++count;
        }
      }
      report.rms_px = view_rms(v);
      if (count < options.min_corners) {
        report.used = false;
        report.rejection = "too few corners left after removing " +
                           std::to_string(report.outliers) + " outliers (" +
                           std::to_string(count) + ", need " +
                           std::to_string(options.min_corners) + ")";
        changed = true;
      }
    }
    if (!changed) break;
  }
  return brief;
}

// The poses of the used views into their reports, and the squared errors of their active
// corners summed (count in *count): the RMS and the covariance's variance both come from it.
double finishUsedViews(const std::vector<TargetDetection>& views,
                       const std::vector<std::array<double, kPoseSize>>& poses,
                       const RobustState& state,
                       const std::function<double(size_t, size_t)>& error_px,
                       std::vector<ViewReport>* reports, int* count) {
  double sum = 0.0;
  *count = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!(*reports)[v].used) continue;
    (*reports)[v].camera_T_target = poseFromBlock(poses[v].data());
    for (size_t i = 0; i < views[v].size(); ++i) {
      if (!state.active[v][i]) continue;
      const double e = error_px(v, i);
      sum += e * e;
      ++*count;
    }
  }
  return sum;
}

void finishViewStats(const std::vector<ViewReport>& reports, int* views_used) {
  *views_used = 0;
  for (const ViewReport& r : reports) *views_used += r.used ? 1 : 0;
}


}  // namespace

std::optional<Intrinsics> initialIntrinsics(const std::vector<TargetDetection>& views, int width,
                                            int height) {
  const Eigen::Matrix3d norm = pixelNormalisation(width, height);
  std::vector<Eigen::Matrix<double, 1, 6>> rows;
  std::vector<Eigen::Matrix3d> dlt;
  int planar_views = 0;
  for (const TargetDetection& view : views) {
    if (view.size() < 4) continue;
    const std::optional<Rigid3> target_T_plane = planeFrame(view.points);
    if (!target_T_plane) {
      if (auto k = dltIntrinsics(view, norm)) dlt.push_back(*k);
      continue;
    }
    std::vector<cv::Point2d> src, dst;
    for (size_t i = 0; i < view.size(); ++i) {
      const Point3 q = target_T_plane->inverse() * view.points[i];
      const Eigen::Vector3d uv =
          norm * Eigen::Vector3d(view.pixels[i].x(), view.pixels[i].y(), 1.0);
      src.emplace_back(q.x(), q.y());
      dst.emplace_back(uv.x(), uv.y());
    }
    const cv::Mat h_cv = cv::findHomography(src, dst, 0);
    if (h_cv.empty()) continue;
    Eigen::Matrix3d h;
    cv::cv2eigen(h_cv, h);
    rows.push_back(zhangRow(h, 0, 1));
    rows.push_back(zhangRow(h, 0, 0) - zhangRow(h, 1, 1));
    ++planar_views;
  }
  Eigen::Matrix3d k_norm;
  if (planar_views > 0) {
    // Zero skew always; with fewer than 3 views also the principal point at the image centre
    // (which is 0 in normalised pixels: B13 = B23 = 0).
    Eigen::Matrix<double, 1, 6> skew, u0, v0;
    skew << 0, 1, 0, 0, 0, 0;
    u0 << 0, 0, 0, 1, 0, 0;
    v0 << 0, 0, 0, 0, 1, 0;
    rows.push_back(10.0 * skew);
    if (planar_views < 3) {
      rows.push_back(10.0 * u0);
      rows.push_back(10.0 * v0);
    }
    Eigen::MatrixXd v(rows.size(), 6);
    for (size_t i = 0; i < rows.size(); ++i) v.row(i) = rows[i];
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(v, Eigen::ComputeFullV);
    Eigen::VectorXd b = svd.matrixV().col(5);
    if (b(0) < 0) b = -b;
    const double b11 = b(0), b12 = b(1), b22 = b(2), b13 = b(3), b23 = b(4), b33 = b(5);
    const double den = b11 * b22 - b12 * b12;
    if (den <= 0 || b11 <= 0) return std::nullopt;
    const double cy = (b12 * b13 - b11 * b23) / den;
    const double lambda = b33 - (b13 * b13 + cy * (b12 * b13 - b11 * b23)) / b11;
    if (lambda / b11 <= 0) return std::nullopt;
    const double fx = std::sqrt(lambda / b11);
    const double fy = std::sqrt(lambda * b11 / den);
    const double cx = -b13 * fx * fx / lambda;
    k_norm << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  } else if (!dlt.empty()) {
    std::vector<double> e[4];
    for (const Eigen::Matrix3d& k : dlt) {
      e[0].push_back(k(0, 0));
      e[1].push_back(k(1, 1));
      e[2].push_back(k(0, 2));
      e[3].push_back(k(1, 2));
    }
    k_norm << median(e[0]), 0, median(e[2]), 0, median(e[1]), median(e[3]), 0, 0, 1;
  } else {
    return std::nullopt;
  }
  const Eigen::Matrix3d k = norm.inverse() * k_norm;
  Intrinsics intrinsics;
  intrinsics.width = width;
  intrinsics.height = height;
  intrinsics.fx = k(0, 0);
  intrinsics.fy = k(1, 1);
  intrinsics.cx = k(0, 2);
  intrinsics.cy = k(1, 2);
  if (!(intrinsics.fx > 0 && intrinsics.fy > 0) || !std::isfinite(intrinsics.cx) ||
      !std::isfinite(intrinsics.cy)) {
    return std::nullopt;
  }
  return intrinsics;
}

CameraCalibrationResult calibrateCamera(const std::vector<TargetDetection>& views, int width,
                                        int height, const CameraCalibrationOptions& options) {
  CameraCalibrationResult result;
  result.views.resize(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    ViewReport& report = result.views[v];
    report.source = views[v].source;
    report.corners = static_cast<int>(views[v].size());
    report.used = report.corners >= options.min_corners && views[v].rejection.empty();
    if (!views[v].rejection.empty()) {
      report.rejection = views[v].rejection;  // the detector's reason
    } else if (!report.used) {
      report.rejection = views[v].empty()
          ? "no target corners"
          : "too few corners (" + std::to_string(report.corners) + ", need " +
                std::to_string(options.min_corners) + ")";
    } else if (views[v].image_width > 0 &&
               (views[v].image_width != width || views[v].image_height != height)) {
      report.used = false;
      report.rejection = "image size " + std::to_string(views[v].image_width) + "x" +
                         std::to_string(views[v].image_height) + " differs from the " +
                         std::to_string(width) + "x" + std::to_string(height) + " calibrated";
    }
  }
  std::vector<TargetDetection> usable;
  for (size_t v = 0; v < views.size(); ++v) {
    if (result.views[v].used) usable.push_back(views[v]);
  }
  const std::optional<Intrinsics> start = initialIntrinsics(usable, width, height);
  if (!start) {
    result.error = "the views do not determine the intrinsics (Zhang's closed form failed): show "
                   "the target tilted in several directions, not only face-on";
    return result;
  }
  std::array<double, 4> intrinsics = {start->fx, start->fy, start->cx, start->cy};
  std::array<double, 5> distortion{};
  std::vector<std::array<double, kPoseSize>> poses(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    if (!result.views[v].used) continue;
    const std::optional<Rigid3> pose = pnp(views[v], *start);
    if (!pose) {
      result.views[v].used = false;
      result.views[v].rejection = "no pose from the closed-form intrinsics (PnP failed)";
      continue;
    }
    poses[v] = poseBlock(*pose);
  }

  RobustState state;
  for (const TargetDetection& view : views) state.active.emplace_back(view.size(), true);
  std::vector<int> held;
  for (int k = options.radial_coefficients; k < 3; ++k) held.push_back(k == 2 ? 4 : k);
  if (options.fix_tangential) {
    held.push_back(2);
    held.push_back(3);
  }
  std::sort(held.begin(), held.end());
  for (int index : held) distortion[index] = 0.0;

  std::unique_ptr<ceres::Problem> problem;
  auto solve = [&]() {
    problem = std::make_unique<ceres::Problem>();
    for (size_t v = 0; v < views.size(); ++v) {
      if (!result.views[v].used) continue;
      for (size_t i = 0; i < views[v].size(); ++i) {
        if (!state.active[v][i]) continue;
        problem->AddResidualBlock(
            residuals::ReprojectionError::Create(views[v].points[i], views[v].pixels[i]),
            new ceres::HuberLoss(options.huber_px), intrinsics.data(), distortion.data(),
            poses[v].data());
      }
    }
    if (!held.empty()) {
      problem->SetManifold(distortion.data(), new ceres::SubsetManifold(5, held));
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solverOptions(SolveKind::kBundle), problem.get(), &summary);
    return summary.IsSolutionUsable() ? summary.BriefReport() : "FAILED: " + summary.BriefReport();
  };
  auto error_px = [&](size_t v, size_t i) {
    double r[2];
    residuals::ReprojectionError(views[v].points[i], views[v].pixels[i])(
        intrinsics.data(), distortion.data(), poses[v].data(), r);
    return std::hypot(r[0], r[1]);
  };
  result.solver_report = robustRounds(views, options, &result.views, &state, solve, error_px);
  // The last round changed nothing, so `problem` holds exactly the corners reported.
  finishViewStats(result.views, &result.views_used);
  if (result.solver_report.rfind("FAILED", 0) == 0) {
    result.error = "the Ceres solve failed: " + result.solver_report;
    return result;
  }

  int count = 0;
  const double sum = finishUsedViews(views, poses, state, error_px, &result.views, &count);
  result.corners_used = count;
  result.rms_px = count > 0 ? std::sqrt(sum / count) : 0.0;
  result.intrinsics.width = width;
  result.intrinsics.height = height;
  result.intrinsics.fx = intrinsics[0];
  result.intrinsics.fy = intrinsics[1];
  result.intrinsics.cx = intrinsics[2];
  result.intrinsics.cy = intrinsics[3];
  std::copy(distortion.begin(), distortion.end(), result.intrinsics.distortion.begin());

  if (result.views_used < options.min_views) {
    result.error = "only " + std::to_string(result.views_used) + " usable views (need " +
                   std::to_string(options.min_views) +
                   "): capture more views of the whole target at different tilts";
    return result;
  }
  // Uncertainties: the covariance at the solution, scaled by the residual variance per degree of
  // freedom (2 per corner less the free parameters).
  const int free_params = 4 + 5 - static_cast<int>(held.size()) + kPoseSize * result.views_used;
  const int dof = 2 * count - free_params;
  if (dof > 0) {
    const double variance = sum / dof;
    ceres::Covariance covariance(residuals::covarianceOptions(true));
    std::vector<std::pair<const double*, const double*>> blocks = {
        {intrinsics.data(), intrinsics.data()}, {distortion.data(), distortion.data()}};
    if (covariance.Compute(blocks, problem.get())) {
      double ci[16], cd[25];
      covariance.GetCovarianceBlock(intrinsics.data(), intrinsics.data(), ci);
      covariance.GetCovarianceBlock(distortion.data(), distortion.data(), cd);
      for (int i = 0; i < 4; ++i) result.stddev[i] = std::sqrt(std::max(0.0, ci[5 * i] * variance));
      for (int i = 0; i < 5; ++i) {
        result.stddev[4 + i] = std::sqrt(std::max(0.0, cd[6 * i] * variance));
      }
    }
  }
  result.usable = true;
  return result;
}

PortCalibrationResult calibratePort(const Intrinsics& in_air, const FlatPort& initial,
                                    const std::vector<TargetDetection>& views,
                                    const CameraCalibrationOptions& options) {
  PortCalibrationResult result;
  result.views.resize(views.size());
  const CameraModel air_camera(in_air);
  // Start the poses from the seed's in-water pinhole, which is close to the port's view.
  Intrinsics pinhole = inWaterPinhole(in_air, initial.n_air, initial.n_water);
  std::vector<std::array<double, kPoseSize>> poses(views.size());
  std::vector<std::vector<Vector3>> air_rays(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    ViewReport& report = result.views[v];
    report.source = views[v].source;
    report.corners = static_cast<int>(views[v].size());
    report.used = report.corners >= options.min_corners && views[v].rejection.empty();
    if (!report.used) {
      report.rejection = !views[v].rejection.empty()
          ? views[v].rejection
          : "too few corners (" + std::to_string(report.corners) + ", need " +
                std::to_string(options.min_corners) + ")";
      continue;
    }
    const std::optional<Rigid3> pose = pnp(views[v], pinhole);
    if (!pose) {
      report.used = false;
      report.rejection = "no pose from the in-water pinhole (PnP failed)";
      continue;
    }
    poses[v] = poseBlock(*pose);
    for (const Pixel& pixel : views[v].pixels) {
      const Eigen::Vector2d m = air_camera.undistortPixel(pixel);
      air_rays[v].push_back(Vector3(m.x(), m.y(), 1.0).normalized());
    }
  }
  std::array<double, 3> normal = {initial.normal.x(), initial.normal.y(), initial.normal.z()};
  double distance = initial.distance_m;
  // Ray misses are angles in water; n_water / n_air turns them back into about image pixels.
  const double focal = in_air.fx * initial.n_water / initial.n_air;
  RobustState state;
  for (const TargetDetection& view : views) state.active.emplace_back(view.size(), true);
  std::unique_ptr<ceres::Problem> problem;
  auto cost = [&](size_t v, size_t i) {
    return residuals::PortRayError::Create(air_rays[v][i], views[v].points[i],
                                           initial.thickness_m, initial.n_air, initial.n_port,
                                           initial.n_water, focal);
  };
  auto solve = [&]() {
    problem = std::make_unique<ceres::Problem>();
    for (size_t v = 0; v < views.size(); ++v) {
      if (!result.views[v].used) continue;
      for (size_t i = 0; i < views[v].size(); ++i) {
        if (!state.active[v][i]) continue;
        problem->AddResidualBlock(cost(v, i), new ceres::HuberLoss(options.huber_px),
                                  normal.data(), &distance, poses[v].data());
      }
    }
    problem->SetManifold(normal.data(), new ceres::SphereManifold<3>());
    problem->SetParameterLowerBound(&distance, 0, 0.0);
    problem->SetParameterUpperBound(&distance, 0, 0.5);
    ceres::Solver::Summary summary;
    ceres::Solve(solverOptions(SolveKind::kBundle), problem.get(), &summary);
    return summary.IsSolutionUsable() ? summary.BriefReport() : "FAILED: " + summary.BriefReport();
  };
  auto error_px = [&](size_t v, size_t i) {
    double r[3];
    residuals::PortRayError(air_rays[v][i], views[v].points[i], initial.thickness_m,
                            initial.n_air, initial.n_port, initial.n_water,
                            focal)(normal.data(), &distance, poses[v].data(), r);
    return std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  };
  result.solver_report = robustRounds(views, options, &result.views, &state, solve, error_px);
  int views_used = 0;
  finishViewStats(result.views, &views_used);
  if (result.solver_report.rfind("FAILED", 0) == 0) {
    result.error = "the Ceres solve failed: " + result.solver_report;
    return result;
  }
  int count = 0;
  const double sum = finishUsedViews(views, poses, state, error_px, &result.views, &count);
  result.corners_used = count;
  result.rms_px = count > 0 ? std::sqrt(sum / count) : 0.0;
  result.port = initial;
  result.port.normal = Vector3(normal[0], normal[1], normal[2]).normalized();
  result.port.distance_m = distance;
  result.normal_tilt_deg =
      radToDeg(std::acos(std::min(1.0, std::abs(result.port.normal.z()))));
  if (views_used < options.min_views) {
    result.error = "only " + std::to_string(views_used) + " usable in-water views (need " +
                   std::to_string(options.min_views) + ")";
    return result;
  }
  const int dof = 2 * count - (3 + kPoseSize * views_used);
  if (dof > 0) {
    const double variance = sum / dof;
    ceres::Covariance covariance(residuals::covarianceOptions(true));
    std::vector<std::pair<const double*, const double*>> blocks = {
        {normal.data(), normal.data()}, {&distance, &distance}};
    if (covariance.Compute(blocks, problem.get())) {
      double cn[9], cd;
      covariance.GetCovarianceBlock(normal.data(), normal.data(), cn);
      covariance.GetCovarianceBlock(&distance, &distance, &cd);
      const std::array<double, 2> normal_sigma = residuals::normalSigmasRad(cn, variance);
      result.stddev[0] = radToDeg(normal_sigma[0]);
      result.stddev[1] = radToDeg(normal_sigma[1]);
      result.stddev[2] = std::sqrt(std::max(0.0, cd * variance));
    }
  }
  result.usable = true;
  return result;
}

std::optional<Rigid3> estimateTargetPose(const CameraModel& camera,
                                         const TargetDetection& detection, double* rms_px) {
  const Intrinsics& k = camera.intrinsics();
  const Intrinsics pinhole =
      camera.port() ? inWaterPinhole(k, camera.port()->n_air, camera.port()->n_water) : k;
  const std::optional<Rigid3> start = pnp(detection, pinhole);
  if (!start) return std::nullopt;
  std::array<double, kPoseSize> pose = poseBlock(*start);
  const double focal =
      k.fx * (camera.port() ? camera.port()->n_water / camera.port()->n_air : 1.0);
  ceres::Problem problem;
  std::vector<Ray> rays;
  for (size_t i = 0; i < detection.size(); ++i) {
    rays.push_back(camera.pixelToRay(detection.pixels[i]));
    problem.AddResidualBlock(residuals::RayPointError::Create(rays[i], detection.points[i], focal),
                             new ceres::HuberLoss(1.0), pose.data());
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solverOptions(SolveKind::kPose), &problem, &summary);
  if (!summary.IsSolutionUsable()) return std::nullopt;
  if (rms_px) {
    double sum = 0.0;
    for (size_t i = 0; i < detection.size(); ++i) {
      double r[3];
      residuals::RayPointError(rays[i], detection.points[i], focal)(pose.data(), r);
      sum += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    }
    *rms_px = std::sqrt(sum / std::max<size_t>(1, detection.size()));
  }
  return poseFromBlock(pose.data());
}

OpenCvCalibration openCvCalibration(const std::vector<TargetDetection>& views,
                                    const CameraCalibrationResult& ours, int width, int height,
                                    const CameraCalibrationOptions& options) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  bool planar = true;
  for (size_t v = 0; v < views.size() && v < ours.views.size(); ++v) {
    if (!ours.views[v].used) continue;
    object.emplace_back();
    image.emplace_back();
    for (size_t i = 0; i < views[v].size(); ++i) {
      const Point3& p = views[v].points[i];
      object.back().emplace_back(p.x(), p.y(), p.z());
      image.back().emplace_back(views[v].pixels[i].x(), views[v].pixels[i].y());
      planar = planar && p.z() == 0.0;
    }
  }
  int flags = options.radial_coefficients < 3 ? cv::CALIB_FIX_K3 : 0;
  if (options.fix_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  cv::Mat k, d;
  if (!planar) {
    // OpenCV needs a start for a 3D target: ours.
    flags |= cv::CALIB_USE_INTRINSIC_GUESS;
    const Intrinsics& o = ours.intrinsics;
    k = (cv::Mat_<double>(3, 3) << o.fx, 0, o.cx, 0, o.fy, o.cy, 0, 0, 1);
  }
  std::vector<cv::Mat> rvecs, tvecs;
  OpenCvCalibration out;
  out.rms_px = cv::calibrateCamera(object, image, cv::Size(width, height), k, d, rvecs, tvecs,
                                   flags);
  out.intrinsics.width = width;
  out.intrinsics.height = height;
  out.intrinsics.fx = k.at<double>(0, 0);
  out.intrinsics.fy = k.at<double>(1, 1);
  out.intrinsics.cx = k.at<double>(0, 2);
  out.intrinsics.cy = k.at<double>(1, 2);
  for (int i = 0; i < 5 && i < d.cols * d.rows; ++i) out.intrinsics.distortion[i] = d.at<double>(i);
  return out;
}

std::string viewReportTable(const std::vector<ViewReport>& views) {
  std::ostringstream out;
  out.precision(3);
  out << std::fixed;
  int used = 0;
  for (const ViewReport& v : views) {
    out << "  " << (v.used ? "used    " : "REJECTED") << "  " << v.source << ": " << v.corners
        << " corners";
    if (v.used) {
      ++used;
      out << ", rms " << v.rms_px << " px";
      if (v.outliers) out << ", " << v.outliers << " outlier corners removed";
    } else {
      out << " -- " << v.rejection;
    }
    out << "\n";
  }
  out << "  " << used << " of " << views.size() << " views used\n";
  return out.str();
}

std::string cameraCalibrationReport(const CameraCalibrationResult& result) {
  std::ostringstream out;
  out.precision(4);
  out << std::fixed << viewReportTable(result.views);
  if (!result.usable) {
    out << "FAILED: " << result.error << "\n";
    return out.str();
  }
  const Intrinsics& k = result.intrinsics;
  const auto& s = result.stddev;
  out << "reprojection RMS " << result.rms_px << " px over " << result.corners_used
      << " corners in " << result.views_used << " views\n"
      << "  fx " << k.fx << " +- " << s[0] << "   fy " << k.fy << " +- " << s[1] << " px\n"
      << "  cx " << k.cx << " +- " << s[2] << "   cy " << k.cy << " +- " << s[3] << " px\n";
  out.precision(6);
  out << "  k1 " << k.distortion[0] << " +- " << s[4] << "   k2 " << k.distortion[1] << " +- "
      << s[5] << "   k3 " << k.distortion[4] << " +- " << s[8] << "\n"
      << "  p1 " << k.distortion[2] << " +- " << s[6] << "   p2 " << k.distortion[3] << " +- "
      << s[7] << "\n"
      << "  solver: " << result.solver_report << "\n";
  return out.str();
}

std::string cameraInfoYaml(const Intrinsics& k, const std::string& camera_name) {
  std::ostringstream out;
  out.precision(17);
  const auto& d = k.distortion;
  out << "image_width: " << k.width << "\n"
      << "image_height: " << k.height << "\n"
      << "camera_name: " << camera_name << "\n"
      << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << k.fx << ", 0, " << k.cx << ", 0, "
      << k.fy << ", " << k.cy << ", 0, 0, 1]\n"
      << "distortion_model: plumb_bob\n"
      << "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [" << d[0] << ", " << d[1]
      << ", " << d[2] << ", " << d[3] << ", " << d[4] << "]\n"
      << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
      << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << k.fx << ", 0, " << k.cx
      << ", 0, 0, " << k.fy << ", " << k.cy << ", 0, 0, 0, 1, 0]\n";
  return out.str();
}

namespace {

std::vector<double> matrixData(StrictMap& parent, const std::string& key, int rows, int cols) {
  StrictMap m = parent.map(key);
  if (m.integer("rows") != rows || m.integer("cols") != cols) {
    m.fail("rows", "must be " + std::to_string(rows) + " x " + std::to_string(cols));
  }
  std::vector<double> data = m.numbers("data", static_cast<size_t>(rows * cols));
  m.finish();
  return data;
}

}  // namespace

Intrinsics parseCameraInfoYaml(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  Intrinsics k;
  k.width = root.integer("image_width");
  k.height = root.integer("image_height");
  if (k.width <= 0 || k.height <= 0) root.fail("image_width", "the image size must be positive");
  root.text("camera_name", "");
  const std::vector<double> m = matrixData(root, "camera_matrix", 3, 3);
  k.fx = m[0];
  k.cx = m[2];
  k.fy = m[4];
  k.cy = m[5];
  if (!(k.fx > 0 && k.fy > 0)) root.fail("camera_matrix", "fx and fy must be positive");
  if (std::abs(m[1]) > 1e-9) {
    root.fail("camera_matrix", "a skewed camera matrix is not supported (data[1] must be 0)");
  }
  root.choice("distortion_model", {"plumb_bob"});
  StrictMap d = root.map("distortion_coefficients");
  const int cols = d.integer("cols");
  d.integer("rows");
  if (cols != 5 && cols != 4) d.fail("cols", "plumb_bob has 5 coefficients (k1 k2 p1 p2 k3)");
  const std::vector<double> dist = d.numbers("data", static_cast<size_t>(cols));
  d.finish();
  for (int i = 0; i < cols; ++i) k.distortion[i] = dist[i];
  if (root.defined("rectification_matrix")) matrixData(root, "rectification_matrix", 3, 3);
  if (root.defined("projection_matrix")) matrixData(root, "projection_matrix", 3, 4);
  root.finish();
  return k;
}

Intrinsics loadCameraInfoYaml(const std::string& path) {
  return parseCameraInfoYaml(readTextFile(path, "camera_info YAML"), path);
}

}  // namespace scanner
