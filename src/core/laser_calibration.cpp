#include "scanner/core/laser_calibration.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <sstream>

#include <ceres/ceres.h>
#include <ceres/manifold.h>

#include "calibration_residuals.h"

namespace scanner {
namespace {

using residuals::kRayleighMedian;
using residuals::median;
using residuals::poseBlock;
using residuals::poseFromBlock;
using residuals::SolveKind;
using residuals::solverOptions;

// Beyond this from the surface a triangulated centre is not on the laser line at all.
constexpr double kAgreementOutlierM = 0.02;


// The printed area of a board in its own coordinates: [x0, x1] x [y0, y1].
struct BoardExtent {
  double x0, x1, y0, y1;
};

BoardExtent boardExtent(const TargetBoard& board, double margin_m) {
  if (board.pattern == TargetBoard::Pattern::kCheckerboard) {
    // The inner corners run from 0 to (cols - 1) squares; the squares reach one further.
    return {-board.col_spacing_m - margin_m, board.cols * board.col_spacing_m + margin_m,
            -board.row_spacing_m - margin_m, board.rows * board.row_spacing_m + margin_m};
  }
  const double pitch = board.tag_size_m * (1.0 + board.tag_spacing);
  return {-margin_m, (board.cols - 1) * pitch + board.tag_size_m + margin_m, -margin_m,
          (board.rows - 1) * pitch + board.tag_size_m + margin_m};
}

// Least-squares plane through points (their centroid and the scatter's weakest direction);
// `spread` receives the scatter's eigenvalues (ascending) divided by the count.
Plane planeThrough(const std::vector<Point3>& points, Eigen::Vector3d* spread) {
  Point3 centroid = Point3::Zero();
  for (const Point3& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Point3& p : points) scatter += (p - centroid) * (p - centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  if (spread) *spread = eig.eigenvalues() / static_cast<double>(points.size());
  return Plane::throughPoint(eig.eigenvectors().col(0), centroid);
}

Plane cameraSidePositive(Plane plane) {
  if (plane.d < 0) {
    plane.normal = -plane.normal;
    plane.d = -plane.d;
  }
  return plane;
}


}  // namespace

LaserViewPoints laserPointsOnTarget(const CameraModel& camera, const CalibrationTarget& target,
                                    const Rigid3& camera_T_target,
                                    const std::vector<Pixel>& centres, double margin_m) {
  LaserViewPoints out;
  out.camera_T_target = camera_T_target;
  out.centres = static_cast<int>(centres.size());
  std::vector<Rigid3> camera_T_board;
  std::vector<Plane> planes;
  std::vector<BoardExtent> extents;
  for (const TargetBoard& board : target.boards) {
    camera_T_board.push_back(camera_T_target * board.target_T_board);
    planes.push_back(Plane::throughPoint(camera_T_board.back().linear().col(2),
                                         camera_T_board.back().translation()));
    extents.push_back(boardExtent(board, margin_m));
  }
  if (planes.empty()) {
    out.rejection = "the target has no flat boards for the laser to fall on (use a checkerboard, "
                    "an aprilgrid or the apriltag_l_target)";
    return out;
  }
  for (const Pixel& centre : centres) {
    const Ray ray = camera.pixelToRay(centre);
    double best_t = std::numeric_limits<double>::infinity();
    int best = -1;
    for (size_t b = 0; b < planes.size(); ++b) {
      const std::optional<double> t = intersect(ray, planes[b]);
      if (!t || *t >= best_t) continue;
      const Point3 local = camera_T_board[b].inverse() * ray.at(*t);
      const BoardExtent& e = extents[b];
      if (local.x() < e.x0 || local.x() > e.x1 || local.y() < e.y0 || local.y() > e.y1) continue;
      best_t = *t;
      best = static_cast<int>(b);
    }
    if (best < 0) continue;
    out.points.push_back(ray.at(best_t));
    out.boards.push_back(best);
    out.pixels.push_back(centre);
  }
  if (out.points.empty()) {
    out.rejection = centres.empty() ? "no laser line found in the image"
                                    : "none of the " + std::to_string(centres.size()) +
                                          " line centres falls on the target";
  }
  return out;
}

LaserPlaneResult fitLaserPlane(const std::vector<LaserViewPoints>& views,
                               const LaserPlaneOptions& options) {
  LaserPlaneResult result;
  std::vector<Point3> points;
  for (const LaserViewPoints& view : views) {
    points.insert(points.end(), view.points.begin(), view.points.end());
    result.views_used += view.points.empty() ? 0 : 1;
  }
  result.points = static_cast<int>(points.size());
  if (result.points < options.min_points) {
    result.error = "only " + std::to_string(result.points) + " laser points on the target (need " +
                   std::to_string(options.min_points) +
                   "): check the laser colour and that the line crosses the board";
    return result;
  }
  // RANSAC start: the plane through three points that most points agree with.
  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
  Plane best;
  int best_count = -1;
  for (int it = 0; it < options.ransac_iterations; ++it) {
    const Point3 &a = points[pick(rng)], &b = points[pick(rng)], &c = points[pick(rng)];
    const Vector3 n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    const Plane candidate = Plane::throughPoint(n.normalized(), a);
    int count = 0;
    for (const Point3& p : points) {
      count += std::abs(candidate.signedDistance(p)) < options.ransac_threshold_m ? 1 : 0;
    }
    if (count > best_count) {
      best_count = count;
      best = candidate;
    }
  }
  std::vector<Point3> inliers;
  for (const Point3& p : points) {
    if (std::abs(best.signedDistance(p)) < options.ransac_threshold_m) inliers.push_back(p);
  }
  if (static_cast<int>(inliers.size()) < options.min_points) {
    result.error = "no plane agrees with enough of the laser points (" +
                   std::to_string(inliers.size()) + " within " +
                   std::to_string(options.ransac_threshold_m * 1e3) + " mm)";
    return result;
  }
  Eigen::Vector3d spread;
  Plane plane = planeThrough(inliers, &spread);
  // A sheet is fixed only by points spread both ways across it: a single line is not enough.
  if (std::sqrt(spread(1)) < 0.005) {
    result.error = "the laser points lie on a line (" + std::to_string(result.views_used) +
                   " view(s)): add views of the board at other distances or tilts, or use the "
                   "apriltag_l_target, so that the line sweeps a surface";
    return result;
  }
  // Ceres refinement, robust loss, over the points near the start.
  std::array<double, 3> normal = {plane.normal.x(), plane.normal.y(), plane.normal.z()};
  double d = plane.d;
  ceres::Problem problem;
  std::vector<Point3> used;
  for (const Point3& p : points) {
    if (std::abs(plane.signedDistance(p)) > 3 * options.ransac_threshold_m) continue;
    used.push_back(p);
    problem.AddResidualBlock(residuals::PlanePointError::Create(p),
                             new ceres::HuberLoss(options.huber_m), normal.data(), &d);
  }
  problem.SetManifold(normal.data(), new ceres::SphereManifold<3>());
  ceres::Solver::Summary summary;
  ceres::Solve(solverOptions(SolveKind::kMetric), &problem, &summary);
  result.solver_report = summary.BriefReport();
  // With the start already at the least-squares optimum (many clean points), the tight
  // tolerances can end in steps that are numerically invalid: Ceres then reports FAILURE with the
  // parameters left at its best iterate, which is as good as the numbers allow.
  const bool stalled_at_optimum = summary.termination_type == ceres::FAILURE &&
                                  summary.iterations.size() > 1 &&
                                  summary.final_cost <= summary.initial_cost;
  if (!summary.IsSolutionUsable() && !stalled_at_optimum) {
    result.error = "the Ceres refinement failed: " + result.solver_report;
    return result;
  }
  plane.normal = Vector3(normal[0], normal[1], normal[2]).normalized();
  plane.d = d;
  // Inliers of the refined plane: within 5 robust sigmas.
  std::vector<double> distances;
  for (const Point3& p : used) distances.push_back(std::abs(plane.signedDistance(p)));
  const double sigma = 1.4826 * median(distances);
  double sum = 0.0;
  for (double e : distances) {
    if (e > std::max(5 * sigma, 1e-6)) continue;
    sum += e * e;
    result.max_abs_m = std::max(result.max_abs_m, e);
    ++result.inliers;
  }
  result.rms_m = std::sqrt(sum / std::max(1, result.inliers));
  result.plane = cameraSidePositive(plane);

  const int dof = result.inliers - 3;
  if (dof > 0) {
    ceres::Covariance covariance(residuals::covarianceOptions(false));
    std::vector<std::pair<const double*, const double*>> blocks = {
        {normal.data(), normal.data()}, {&d, &d}};
    if (covariance.Compute(blocks, &problem)) {
      double cn[9], cd;
      covariance.GetCovarianceBlock(normal.data(), normal.data(), cn);
      covariance.GetCovarianceBlock(&d, &d, &cd);
      const double variance = sum / dof;
      result.stddev[0] = radToDeg(residuals::normalSigmasRad(cn, variance)[0]);
      result.stddev[1] = std::sqrt(std::max(0.0, cd * variance));
    }
  }
  result.usable = true;
  return result;
}

LaserAgreement laserAgreement(const CameraModel& camera, const Plane& surface,
                              const Plane& plane_a, const std::vector<Pixel>& centres_a,
                              const Plane& plane_b, const std::vector<Pixel>& centres_b) {
  LaserAgreement out;
  auto measure = [&](const Plane& sheet, const std::vector<Pixel>& centres, double* mean,
                     double* rms, int* count) {
    double sum = 0.0, sum2 = 0.0;
    for (const Pixel& c : centres) {
      const Ray ray = camera.pixelToRay(c);
      const std::optional<double> t = intersect(ray, sheet);
      if (!t) continue;
      const double e = surface.signedDistance(ray.at(*t));
      // A centre that is not on the laser line (an edge of the print) lands far off.
      if (std::abs(e) > kAgreementOutlierM) continue;
      sum += e;
      sum2 += e * e;
      ++*count;
    }
    *mean = *count > 0 ? sum / *count : 0.0;
    *rms = *count > 0 ? std::sqrt(sum2 / *count) : 0.0;
  };
  measure(plane_a, centres_a, &out.mean_a_m, &out.rms_a_m, &out.points_a);
  measure(plane_b, centres_b, &out.mean_b_m, &out.rms_b_m, &out.points_b);
  return out;
}

// ---- Rotation axis --------------------------------------------------------------------------

namespace {

Eigen::Matrix3d levelCamera() {
  Eigen::Matrix3d level;
  level.col(0) = -Vector3::UnitY();
  level.col(1) = -Vector3::UnitZ();
  level.col(2) = Vector3::UnitX();
  return level;
}

// The rotation nearest (chordal) to the mean of some rotations.
Eigen::Matrix3d meanRotation(const std::vector<Eigen::Matrix3d>& rotations) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& r : rotations) sum += r;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) = -u.col(2);
    r = u * svd.matrixV().transpose();
  }
  return r;
}


}  // namespace

Eigen::Matrix3d mountRotation(double tilt_rad, double roll_rad) {
  return levelCamera() * Eigen::AngleAxisd(-tilt_rad, Vector3::UnitX()).toRotationMatrix() *
         Eigen::AngleAxisd(roll_rad, Vector3::UnitZ()).toRotationMatrix();
}

MountAngles mountAngles(const Eigen::Matrix3d& rotor_R_camera) {
  // The optical axis in the rotor is Rz(yaw) (cos tilt, 0, -sin tilt).
  const Vector3 axis = rotor_R_camera.col(2);
  MountAngles a;
  a.yaw_rad = std::atan2(axis.y(), axis.x());
  a.tilt_rad = std::asin(std::clamp(-axis.z(), -1.0, 1.0));
  const Eigen::Matrix3d rest =
      (levelCamera() * Eigen::AngleAxisd(-a.tilt_rad, Vector3::UnitX()).toRotationMatrix())
          .transpose() *
      Eigen::AngleAxisd(-a.yaw_rad, Vector3::UnitZ()).toRotationMatrix() * rotor_R_camera;
  a.roll_rad = std::atan2(rest(1, 0), rest(0, 0));
  return a;
}

AxisCalibrationResult calibrateAxis(const CameraModel& camera, const std::vector<AxisView>& views,
                                    const AxisCalibrationOptions& options) {
  AxisCalibrationResult result;
  result.views.resize(views.size());
  const bool surveyed = options.base_T_fixture.has_value();
  const double focal = camera.intrinsics().fx *
                       (camera.port() ? camera.port()->n_water / camera.port()->n_air : 1.0);
  // Each view's fixture pose on its own first.
  std::vector<Rigid3> camera_T_fixture(views.size());
  std::vector<size_t> good;
  for (size_t v = 0; v < views.size(); ++v) {
    ViewReport& report = result.views[v];
    report.source = views[v].detection.source;
    report.corners = static_cast<int>(views[v].detection.size());
    if (report.corners < options.min_corners) {
      report.rejection = "too few fixture corners (" + std::to_string(report.corners) +
                         ", need " + std::to_string(options.min_corners) + ")";
      continue;
    }
    double rms = 0.0;
    const std::optional<Rigid3> pose = estimateTargetPose(camera, views[v].detection, &rms);
    if (!pose) {
      report.rejection = "no fixture pose from its corners";
      continue;
    }
    camera_T_fixture[v] = *pose;
    report.camera_T_target = *pose;
    report.used = true;
    good.push_back(v);
  }
  if (static_cast<int>(good.size()) < options.min_views) {
    result.error = "only " + std::to_string(good.size()) + " views show the fixture well (need " +
                   std::to_string(options.min_views) +
                   "): turn the joint through a full revolution with the fixture in view";
    return result;
  }

  // The start. Surveyed: every view gives rotor_T_camera directly. Otherwise the axis is the
  // common axis of the views' relative rotations, in the fixture frame.
  Rigid3 base_T_fixture = options.base_T_fixture.value_or(Rigid3::Identity());
  double offset = options.initial_encoder_offset_rad;
  if (!surveyed) {
    // fixture_R_camera_i = fixture_R_base Rz(joint_i) rotor_R_camera: relative rotations turn
    // about fixture_R_base z.
    Eigen::Matrix3d axes = Eigen::Matrix3d::Zero();
    const Rigid3 f_T_c0 = camera_T_fixture[good[0]].inverse();
    for (size_t k = 1; k < good.size(); ++k) {
      const Rigid3 f_T_ck = camera_T_fixture[good[k]].inverse();
      const Eigen::AngleAxisd rel(f_T_ck.linear() * f_T_c0.linear().transpose());
      // Small turns say little about their axis.
      if (std::abs(rel.angle()) < degToRad(5.0)) continue;
      axes += rel.axis() * rel.axis().transpose();
    }
    // The dominant direction; its sign from the encoder's sense of turning.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(axes);
    Vector3 axis_f = eig.eigenvectors().col(2);
    {
      double votes = 0.0;
      for (size_t k = 1; k < good.size(); ++k) {
        const Rigid3 f_T_ck = camera_T_fixture[good[k]].inverse();
        const Eigen::AngleAxisd rel(f_T_ck.linear() * f_T_c0.linear().transpose());
        const double turn =
            std::remainder(views[good[k]].encoder_rad - views[good[0]].encoder_rad, 2 * kPi);
        votes += rel.axis().dot(axis_f) * std::sin(rel.angle()) * std::sin(turn);
      }
      if (votes < 0) axis_f = -axis_f;
    }
    // A point on the axis: the camera centres circle it. Least squares for the centre c in the
    // plane across the axis: |p_i - c|^2 equal for all i.
    std::vector<Point3> centres;
    for (size_t v : good) centres.push_back(camera_T_fixture[v].inverse().translation());
    const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - axis_f * axis_f.transpose();
    Eigen::MatrixXd a(centres.size() - 1, 3);
    Eigen::VectorXd b(centres.size() - 1);
    for (size_t i = 1; i < centres.size(); ++i) {
      const Vector3 pi = across * centres[i], p0 = across * centres[0];
      a.row(i - 1) = 2.0 * (pi - p0).transpose();
      b(i - 1) = pi.squaredNorm() - p0.squaredNorm();
    }
    Vector3 c = a.colPivHouseholderQr().solve(b);
    c = across * c;
    // The base frame: z the axis, origin at the camera centres' height (the gauge), x from the
    // axis towards the first camera centre turned back by its joint angle.
    double height = 0.0;
    for (const Point3& p : centres) height += axis_f.dot(p);
    height = height / centres.size() - options.camera_height_m;
    const Point3 origin = c + height * axis_f;
    Vector3 x0 = across * (centres[0] - origin);
    x0.normalize();
    const Vector3 y0 = axis_f.cross(x0);
    Eigen::Matrix3d f_R_b0;  // a base frame whose x points at the first camera centre
    f_R_b0.col(0) = x0;
    f_R_b0.col(1) = y0;
    f_R_b0.col(2) = axis_f;
    const double joint0 = views[good[0]].encoder_rad - offset;
    Rigid3 fixture_T_base = Rigid3::Identity();
    fixture_T_base.linear() =
        f_R_b0 * Eigen::AngleAxisd(-joint0, Vector3::UnitZ()).toRotationMatrix();
    fixture_T_base.translation() = origin;
    base_T_fixture = fixture_T_base.inverse();
  }
  std::vector<Eigen::Matrix3d> rotations;
  Vector3 position = Vector3::Zero();
  for (size_t v : good) {
    const Rigid3 rotor_T_cam = rotationAboutZ(views[v].encoder_rad - offset).inverse() *
                               base_T_fixture * camera_T_fixture[v].inverse();
    rotations.push_back(rotor_T_cam.linear());
    position += rotor_T_cam.translation();
  }
  position /= static_cast<double>(good.size());
  MountAngles mount = mountAngles(meanRotation(rotations));
  if (surveyed) {
    // The yaw belongs to the encoder offset by the frame convention.
    offset -= mount.yaw_rad;
    position = Eigen::AngleAxisd(-mount.yaw_rad, Vector3::UnitZ()) * position;
  }
  std::array<double, 2> tilt_roll = {mount.tilt_rad, mount.roll_rad};
  std::array<double, 3> translation = {position.x(), position.y(), position.z()};
  if (!surveyed) translation[2] = options.camera_height_m;
  std::array<double, residuals::kPoseSize> fixture_block = poseBlock(base_T_fixture);

  std::vector<std::vector<Ray>> rays(views.size());
  for (size_t v : good) {
    for (const Pixel& p : views[v].detection.pixels) rays[v].push_back(camera.pixelToRay(p));
  }
  std::vector<std::vector<bool>> active(views.size());
  for (size_t v = 0; v < views.size(); ++v) active[v].assign(views[v].detection.size(), true);
  std::vector<double> encoder_error(views.size(), 0.0);
  auto error_px = [&](size_t v, size_t i) {
    double r[3];
    residuals::AxisRayError(rays[v][i], views[v].detection.points[i], views[v].encoder_rad,
                            focal)(tilt_roll.data(), translation.data(), &offset,
                                   fixture_block.data(), &encoder_error[v], r);
    return std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  };
  std::unique_ptr<ceres::Problem> problem;
  for (int round = 0; round < 5; ++round) {
    problem = std::make_unique<ceres::Problem>();
    for (size_t v : good) {
      if (!result.views[v].used) continue;
      for (size_t i = 0; i < rays[v].size(); ++i) {
        if (!active[v][i]) continue;
        problem->AddResidualBlock(
            residuals::AxisRayError::Create(rays[v][i], views[v].detection.points[i],
                                            views[v].encoder_rad, focal),
            new ceres::HuberLoss(options.huber_px), tilt_roll.data(), translation.data(), &offset,
            fixture_block.data(), &encoder_error[v]);
      }
      if (options.encoder_sigma_rad > 0) {
        problem->AddResidualBlock(
            residuals::EncoderPriorError::Create(options.encoder_sigma_rad,
                                                 options.corner_sigma_px),
            nullptr, &encoder_error[v]);
      } else {
        problem->SetParameterBlockConstant(&encoder_error[v]);
      }
    }
    if (surveyed) {
      problem->SetParameterBlockConstant(fixture_block.data());
    } else {
      problem->SetParameterBlockConstant(&offset);
      problem->SetManifold(translation.data(), new ceres::SubsetManifold(3, {2}));
    }
    ceres::Solver::Options solver = solverOptions(SolveKind::kMetric);
    ceres::Solver::Summary summary;
    ceres::Solve(solver, problem.get(), &summary);
    result.solver_report = summary.BriefReport();
    if (!summary.IsSolutionUsable()) {
      result.error = "the Ceres solve failed: " + result.solver_report;
      return result;
    }
    std::vector<double> errors;
    for (size_t v : good) {
      for (size_t i = 0; i < rays[v].size(); ++i) {
        if (active[v][i]) errors.push_back(error_px(v, i));
      }
    }
    const double threshold = std::max(options.outlier_sigmas * median(errors) / kRayleighMedian,
                                      options.min_outlier_px);
    bool changed = false;
    for (size_t v : good) {
      for (size_t i = 0; i < rays[v].size(); ++i) {
        if (active[v][i] && error_px(v, i) > threshold) {
          active[v][i] = false;
          ++result.views[v].outliers;
          changed = true;
        }
      }
    }
    if (!changed) break;
  }
  double sum = 0.0;
  int count = 0;
  for (size_t v : good) {
    double view_sum = 0.0;
    int view_count = 0;
    for (size_t i = 0; i < rays[v].size(); ++i) {
      if (!active[v][i]) continue;
      const double e = error_px(v, i);
      view_sum += e * e;
      ++view_count;
    }
    result.views[v].rms_px = view_count ? std::sqrt(view_sum / view_count) : 0.0;
    sum += view_sum;
    count += view_count;
    ++result.views_used;
  }
  result.corners_used = count;
  result.rms_px = count ? std::sqrt(sum / count) : 0.0;
  double encoder_sum = 0.0;
  for (size_t v : good) encoder_sum += encoder_error[v] * encoder_error[v];
  result.encoder_error_rms_rad = std::sqrt(encoder_sum / good.size());
  result.tilt_deg = radToDeg(tilt_roll[0]);
  result.roll_deg = radToDeg(tilt_roll[1]);
  result.rotor_T_camera.linear() = mountRotation(tilt_roll[0], tilt_roll[1]);
  result.rotor_T_camera.translation() = Vector3(translation[0], translation[1], translation[2]);
  result.encoder_offset_rad = std::remainder(offset, 2 * kPi);
  result.base_T_fixture = poseFromBlock(fixture_block.data());

  const int free = 2 + (surveyed ? 3 + 1 : 2 + residuals::kPoseSize);
  const int dof = 2 * count - free;
  if (dof > 0) {
    ceres::Covariance covariance(residuals::covarianceOptions(false));
    std::vector<std::pair<const double*, const double*>> blocks = {
        {tilt_roll.data(), tilt_roll.data()}, {translation.data(), translation.data()}};
    if (surveyed) blocks.push_back({&offset, &offset});
    if (covariance.Compute(blocks, problem.get())) {
      const double variance = sum / dof;
      double ca[4], ct[9], co = 0.0;
      covariance.GetCovarianceBlock(tilt_roll.data(), tilt_roll.data(), ca);
      covariance.GetCovarianceBlock(translation.data(), translation.data(), ct);
      if (surveyed) covariance.GetCovarianceBlock(&offset, &offset, &co);
      result.stddev[0] = radToDeg(std::sqrt(std::max(0.0, ca[0] * variance)));
      result.stddev[1] = radToDeg(std::sqrt(std::max(0.0, ca[3] * variance)));
      for (int i = 0; i < 3; ++i) result.stddev[2 + i] = std::sqrt(std::max(0.0, ct[4 * i] * variance));
      result.stddev[5] = radToDeg(std::sqrt(std::max(0.0, co * variance)));
    }
  }
  result.usable = true;
  return result;
}

}  // namespace scanner
