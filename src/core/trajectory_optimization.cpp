#include "scanner/core/trajectory_optimization.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/core/utility.hpp>

#include "scanner/core/geometry.h"
#include "scanner/core/local_plane.h"
#include "scanner/core/scan_frames.h"

namespace scanner {
namespace {

constexpr double kDeg = kPi / 180.0;
constexpr double kSameTime_s = 1e-6;  // a point's time is its frame's, to the digit
constexpr int kGlobal = 2;            // heading bias (rad), velocity scale error
// The parameters in the order of the curvature's rows: kGlobal, the time offset (s), the mount's
// rotation (3), then kKnot per knot.
constexpr int kOffsetRow = kGlobal, kMountRow = kGlobal + 1, kKnotRow = kGlobal + 4;
constexpr int kKnot = 6;              // rho (rad, vehicle frame), w (m, world frame)

// What a frame contributes, fixed during the solve.
struct Frame {
  double t = 0.0;
  Eigen::Matrix3d nav_R = Eigen::Matrix3d::Identity();  // the navigation's vehicle attitude
  Vector3 nav_x_rel = Vector3::Zero();                   // its position less the start's
  Vector3 nav_v = Vector3::Zero();      // its velocity (world) and angular velocity (vehicle),
  Vector3 nav_w = Vector3::Zero();      // for the time offset between camera and navigation
  int knot = 0;                                          // the knots around t: knot, knot + 1
  double a = 0.0;                                        // and the weight of knot + 1
  Rigid3 placed_base = Rigid3::Identity();
};

struct Model {
  Vector3 x0 = Vector3::Zero();  // the navigation's start
  Eigen::Matrix3d mount_R = Eigen::Matrix3d::Identity();
  Vector3 mount_t = Vector3::Zero();
};

// A point of the scanner's base (p) where the corrected path puts it at frame f.
template <typename T>
void placePoint(const Model& m, const Frame& f, const T* g, const T* offset, const T* theta,
                const T* k0,
                const T* k1, const double* p, T* out) {
  const T pb[3] = {T(p[0]), T(p[1]), T(p[2])};
  T q[3], r[3];
  ceres::AngleAxisRotatePoint(theta, pb, q);
  for (int i = 0; i < 3; ++i) {
    r[i] = m.mount_R(i, 0) * q[0] + m.mount_R(i, 1) * q[1] + m.mount_R(i, 2) * q[2] +
           T(m.mount_t[i]);
  }
  const T a(f.a);
  const T one_a(1.0 - f.a);
  // The navigation at the frame's time + dt, to first order: its attitude turned on by
  // its angular velocity, its position moved on by its velocity.
  const T& dt = offset[0];
  const T rho[3] = {one_a * k0[0] + a * k1[0] + T(f.nav_w[0]) * dt,
                    one_a * k0[1] + a * k1[1] + T(f.nav_w[1]) * dt,
                    one_a * k0[2] + a * k1[2] + T(f.nav_w[2]) * dt};
  ceres::AngleAxisRotatePoint(rho, r, q);
  const T scale = T(1.0) + g[1];
  T v[3];
  for (int i = 0; i < 3; ++i) {
    v[i] = f.nav_R(i, 0) * q[0] + f.nav_R(i, 1) * q[1] + f.nav_R(i, 2) * q[2] +
           (T(f.nav_x_rel[i]) + T(f.nav_v[i]) * dt) / scale;
  }
  using std::cos;
  using std::sin;
  const T c = cos(g[0]), s = sin(g[0]);
  // Rz(-b) v, then the start and the position correction.
  out[0] = c * v[0] + s * v[1] + T(m.x0[0]) + one_a * k0[3] + a * k1[3];
  out[1] = -s * v[0] + c * v[1] + T(m.x0[1]) + one_a * k0[4] + a * k1[4];
  out[2] = v[2] + T(m.x0[2]) + one_a * k0[5] + a * k1[5];
}

// n . (P_a - P_b) / sigma: a point against the surface another time measured. The heading bias
// turns the whole scan about the start, the surfaces with it, which the overlap cannot see: the
// normal turns with it (n0 is the normal before the heading's correction), so that the bias is
// held by its prior alone and not by normals fixed in the world.
struct PairCost {
  const Model* model;
  const Frame* fa;
  const Frame* fb;
  Vector3 pa, pb, n0;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* g, const T* offset, const T* theta, const T* ka0, const T* ka1,
                  const T* kb0, const T* kb1, T* residual) const {
    T qa[3], qb[3];
    placePoint(*model, *fa, g, offset, theta, ka0, ka1, pa.data(), qa);
    placePoint(*model, *fb, g, offset, theta, kb0, kb1, pb.data(), qb);
    using std::cos;
    using std::sin;
    const T c = cos(g[0]), s = sin(g[0]);
    const T n[3] = {c * n0[0] + s * n0[1], -s * n0[0] + c * n0[1], T(n0[2])};
    residual[0] = (n[0] * (qa[0] - qb[0]) + n[1] * (qa[1] - qb[1]) + n[2] * (qa[2] - qb[2])) *
                  inv_sigma;
    return true;
  }
};

// x_i / sigma_i: a parameter block's prior about zero.
template <int N>
struct PriorCost {
  double inv_sigma[N];
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int i = 0; i < N; ++i) residual[i] = x[i] * inv_sigma[i];
    return true;
  }
};

// (k1 - k0)_i / sigma_i: the random walk between neighbouring knots.
struct WalkCost {
  double inv_sigma[kKnot];
  template <typename T>
  bool operator()(const T* k0, const T* k1, T* residual) const {
    for (int i = 0; i < kKnot; ++i) residual[i] = (k1[i] - k0[i]) * inv_sigma[i];
    return true;
  }
};

struct Pair {
  uint32_t a, b;  // points
  Vector3 n;
};

// The points of a uniform grid of cells of one size, for the neighbours within that radius.
class Grid {
 public:
  Grid(const std::vector<Vector3>& points, const std::vector<uint32_t>& members, double cell)
      : points_(points), cell_(cell) {
    for (const uint32_t i : members) cells_[key(points[i])].push_back(i);
  }
  template <typename F>
  void within(const Vector3& p, double radius, F&& f) const {
    const int64_t cx = coord(p.x()), cy = coord(p.y()), cz = coord(p.z());
    const double r2 = radius * radius;
    for (int64_t dx = -1; dx <= 1; ++dx) {
      for (int64_t dy = -1; dy <= 1; ++dy) {
        for (int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(pack(cx + dx, cy + dy, cz + dz));
          if (it == cells_.end()) continue;
          for (const uint32_t j : it->second) {
            if ((points_[j] - p).squaredNorm() <= r2) f(j);
          }
        }
      }
    }
  }

 private:
  int64_t coord(double v) const { return static_cast<int64_t>(std::floor(v / cell_)); }
  static uint64_t pack(int64_t x, int64_t y, int64_t z) {
    const auto u = [](int64_t v) { return static_cast<uint64_t>(v + (1 << 20)) & 0x1fffff; };
    return (u(x) << 42) | (u(y) << 21) | u(z);
  }
  uint64_t key(const Vector3& p) const { return pack(coord(p.x()), coord(p.y()), coord(p.z())); }
  const std::vector<Vector3>& points_;
  const double cell_;
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;
};

struct Parameters {
  double g[kGlobal] = {0.0, 0.0};
  double offset[1] = {0.0};
  double theta[3] = {0.0, 0.0, 0.0};
  std::vector<double> knots;  // kKnot per knot
  double* knot(int k) { return knots.data() + static_cast<size_t>(k) * kKnot; }
  const double* knot(int k) const { return knots.data() + static_cast<size_t>(k) * kKnot; }
};

Vector3 placed(const Model& m, const Frame& f, const Parameters& x, const Vector3& p) {
  Vector3 out;
  placePoint(m, f, x.g, x.offset, x.theta, x.knot(f.knot), x.knot(f.knot + 1), p.data(),
             out.data());
  return out;
}

// The corrected base pose of a frame.
Rigid3 basePose(const Model& m, const Frame& f, const Parameters& x) {
  Rigid3 pose = Rigid3::Identity();
  pose.translation() = placed(m, f, x, Vector3::Zero());
  for (int c = 0; c < 3; ++c) {
    pose.linear().col(c) = placed(m, f, x, Vector3::Unit(c)) - pose.translation();
  }
  // Orthonormal to rounding already; the SVD removes what rounding left.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(pose.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  pose.linear() = svd.matrixU() * svd.matrixV().transpose();
  return pose;
}

// The dense Gauss-Newton curvature J^T J of some residual blocks over every parameter.
Eigen::MatrixXd curvature(ceres::Problem& problem,
                          const std::vector<ceres::ResidualBlockId>& blocks,
                          const std::vector<double*>& parameters, int size) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = parameters;
  eo.residual_blocks = blocks;
  eo.apply_loss_function = true;
  ceres::CRSMatrix j;
  problem.Evaluate(eo, nullptr, nullptr, nullptr, &j);
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(size, size);
  for (int r = 0; r < j.num_rows; ++r) {
    for (int u = j.rows[r]; u < j.rows[r + 1]; ++u) {
      for (int v = j.rows[r]; v < j.rows[r + 1]; ++v) {
        h(j.cols[u], j.cols[v]) += j.values[u] * j.values[v];
      }
    }
  }
  return h;
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

void validate(const TrajectoryOptimizationOptions& o) {
  const auto positive = [](double v, const char* name) {
    if (!(v > 0)) throw std::invalid_argument(std::string("trajectory optimisation: ") + name +
                                              " must be positive");
  };
  positive(o.knot_spacing_s, "knot_spacing_s");
  positive(o.heading_bias_sigma_deg, "heading_bias_sigma_deg");
  positive(o.scale_error_sigma, "scale_error_sigma");
  positive(o.time_offset_sigma_s, "time_offset_sigma_s");
  positive(o.attitude_sigma_deg, "attitude_sigma_deg");
  positive(o.attitude_walk_deg_per_sqrt_s, "attitude_walk_deg_per_sqrt_s");
  positive(o.heading_walk_deg_per_sqrt_s, "heading_walk_deg_per_sqrt_s");
  positive(o.position_sigma_m, "position_sigma_m");
  positive(o.position_walk_m_per_sqrt_s, "position_walk_m_per_sqrt_s");
  positive(o.mount_sigma_deg, "mount_sigma_deg");
  positive(o.point_sigma_m, "point_sigma_m");
  positive(o.robust_sigmas, "robust_sigmas");
  positive(o.stretch_m, "stretch_m");
  if (o.min_separation_s < 2.0 * o.knot_spacing_s) {
    throw std::invalid_argument("trajectory optimisation: min_separation_s must be at least twice "
                                "knot_spacing_s (a pair's two times then have knots of their own)");
  }
  if (o.radius_schedule_m.empty()) {
    throw std::invalid_argument("trajectory optimisation: radius_schedule_m is empty");
  }
  for (const double r : o.radius_schedule_m) positive(r, "every radius of radius_schedule_m");
  if (o.query_stride < 1 || o.target_stride < 1 || o.min_neighbours < 3 || o.max_iterations < 1 ||
      o.threads < 1) {
    throw std::invalid_argument("trajectory optimisation: query_stride, target_stride, "
                                "max_iterations and threads must be at least 1, min_neighbours 3");
  }
}

TrajectoryOptimizationResult optimizeTrajectory(const MobileScan& scan,
                                                const TrajectoryOptimizationOptions& o) {
  validate(o);
  if (scan.points.empty() || scan.frames.empty()) {
    throw std::invalid_argument("trajectory optimisation: the scan has no points or no frames");
  }
  // Frames in time order, each with its placed base pose.
  std::vector<PlacedFrame> placed_frames = scan.frames;
  std::sort(placed_frames.begin(), placed_frames.end(),
            [](const PlacedFrame& a, const PlacedFrame& b) { return a.time_s < b.time_s; });
  std::vector<PathPose> path = scan.path;
  std::sort(path.begin(), path.end(),
            [](const PathPose& a, const PathPose& b) { return a.time_s < b.time_s; });
  Model model;
  model.mount_R = scan.vehicle_T_base.linear();
  model.mount_t = scan.vehicle_T_base.translation();
  const Rigid3 base_T_vehicle = scan.vehicle_T_base.inverse();
  const double t0 = placed_frames.front().time_s;
  const double t_end = placed_frames.back().time_s;
  const int knots = static_cast<int>(std::floor((t_end - t0) / o.knot_spacing_s)) + 2;
  std::vector<Frame> frames(placed_frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    const double t = placed_frames[k].time_s;
    const PathPose* it = poseAtTime(path, t);
    if (!it) {
      std::ostringstream m;
      m << std::setprecision(17) << "trajectory optimisation: the trajectory has no pose at "
        << t << " s, a frame of the scan; give the trajectory file saved beside the cloud";
      throw std::invalid_argument(m.str());
    }
    const Rigid3 vehicle = it->world_T_base * base_T_vehicle;
    if (k == 0) model.x0 = vehicle.translation();
    Frame& f = frames[k];
    f.t = t;
    f.nav_R = vehicle.linear();
    f.nav_x_rel = vehicle.translation() - model.x0;
    f.placed_base = it->world_T_base;
    const double u = (t - t0) / o.knot_spacing_s;
    f.knot = std::min(static_cast<int>(std::floor(u)), knots - 2);
    f.a = u - f.knot;
  }
  // The navigation's velocities at each frame, from its neighbours (central differences).
  for (size_t k = 0; frames.size() > 1 && k < frames.size(); ++k) {
    const Frame& p = frames[k == 0 ? 0 : k - 1];
    const Frame& n = frames[k + 1 == frames.size() ? k : k + 1];
    const double span = n.t - p.t;
    if (!(span > 0.0)) continue;
    frames[k].nav_v = (n.nav_x_rel - p.nav_x_rel) / span;
    const Eigen::AngleAxisd turn(p.nav_R.transpose() * n.nav_R);
    frames[k].nav_w = turn.axis() * turn.angle() / span;
  }
  // Each point in the base's frame, with its frame.
  std::vector<Vector3> in_base(scan.points.size());
  std::vector<uint32_t> frame_of(scan.points.size());
  std::vector<std::vector<uint32_t>> members(frames.size());
  {
    size_t unmatched = 0;
    for (size_t i = 0; i < scan.points.size(); ++i) {
      const ScanPoint& p = scan.points[i];
      const auto it = std::lower_bound(frames.begin(), frames.end(), p.time - kSameTime_s,
                                       [](const Frame& f, double v) { return f.t < v; });
      if (it == frames.end() || std::abs(it->t - p.time) > kSameTime_s) {
        ++unmatched;
        continue;
      }
      const size_t k = static_cast<size_t>(it - frames.begin());
      frame_of[i] = static_cast<uint32_t>(k);
      in_base[i] = it->placed_base.inverse() * Vector3(p.x, p.y, p.z);
      members[k].push_back(static_cast<uint32_t>(i));
    }
    if (unmatched > 0) {
      throw std::invalid_argument("trajectory optimisation: " + std::to_string(unmatched) +
                                  " points have a time no frame of the frames file has; give the "
                                  "files saved with the cloud");
    }
  }
  std::vector<uint32_t> queries, targets;
  for (const std::vector<uint32_t>& m : members) {
    for (size_t j = 0; j < m.size(); ++j) {
      if (j % static_cast<size_t>(o.query_stride) == 0) queries.push_back(m[j]);
      if (j % static_cast<size_t>(o.target_stride) == 0) targets.push_back(m[j]);
    }
  }
  // Path length at each frame, for the stretches.
  std::vector<double> length(frames.size(), 0.0);
  for (size_t k = 1; k < frames.size(); ++k) {
    length[k] = length[k - 1] + (frames[k].nav_x_rel - frames[k - 1].nav_x_rel).norm();
  }

  Parameters x;
  x.knots.assign(static_cast<size_t>(knots) * kKnot, 0.0);
  TrajectoryOptimizationResult result;
  result.knots = static_cast<size_t>(knots);
  std::vector<Pair> pairs;
  std::vector<Vector3> where(scan.points.size());
  const Parameters initial = x;

  const double walk_rot = o.attitude_walk_deg_per_sqrt_s * kDeg * std::sqrt(o.knot_spacing_s);
  const double walk_yaw = o.heading_walk_deg_per_sqrt_s * kDeg * std::sqrt(o.knot_spacing_s);
  const double walk_pos = o.position_walk_m_per_sqrt_s * std::sqrt(o.knot_spacing_s);
  for (size_t round = 0; round < o.radius_schedule_m.size(); ++round) {
    const double radius = o.radius_schedule_m[round];
    // Where the points are now.
    cv::parallel_for_(cv::Range(0, static_cast<int>(frames.size())), [&](const cv::Range& r) {
      for (int k = r.start; k < r.end; ++k) {
        for (const uint32_t i : members[static_cast<size_t>(k)]) {
          where[i] = placed(model, frames[static_cast<size_t>(k)], x, in_base[i]);
        }
      }
    });
    const Grid grid(where, targets, radius);
    std::vector<std::optional<Pair>> found(queries.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(queries.size())), [&](const cv::Range& r) {
      std::vector<uint32_t> near;
      for (int q = r.start; q < r.end; ++q) {
        const uint32_t a = queries[static_cast<size_t>(q)];
        const double ta = frames[frame_of[a]].t;
        near.clear();
        grid.within(where[a], radius, [&](uint32_t j) {
          if (std::abs(frames[frame_of[j]].t - ta) >= o.min_separation_s) near.push_back(j);
        });
        if (near.size() < static_cast<size_t>(o.min_neighbours)) continue;
        const LocalPlane plane = fitLocalPlane(near, [&](uint32_t j) { return where[j]; });
        if (!plane.flat(o.max_flatness) || !plane.spread(o.min_spread)) continue;
        const Vector3 n = plane.normal;
        if (std::abs(n.dot(where[a] - plane.mean)) > 0.5 * radius) continue;
        uint32_t nearest = near.front();
        for (const uint32_t j : near) {
          if ((where[j] - where[a]).squaredNorm() < (where[nearest] - where[a]).squaredNorm()) {
            nearest = j;
          }
        }
        found[static_cast<size_t>(q)] = Pair{a, nearest, n};
      }
    });
    pairs.clear();
    for (const auto& f : found) {
      if (f) pairs.push_back(*f);
    }

    // The problem at this association.
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::CauchyLoss loss(o.robust_sigmas);  // outlives the problem, which does not own it
    auto problem = std::make_unique<ceres::Problem>(po);
    std::vector<ceres::ResidualBlockId> pair_blocks, prior_blocks;
    problem->AddParameterBlock(x.g, kGlobal);
    problem->AddParameterBlock(x.offset, 1);
    problem->AddParameterBlock(x.theta, 3);
    for (int k = 0; k < knots; ++k) problem->AddParameterBlock(x.knot(k), kKnot);
    if (!o.estimate_mount) problem->SetParameterBlockConstant(x.theta);
    if (!o.estimate_time_offset) problem->SetParameterBlockConstant(x.offset);
    for (const Pair& p : pairs) {
      const Frame& fa = frames[frame_of[p.a]];
      const Frame& fb = frames[frame_of[p.b]];
      // The normal before the heading's correction: Rz(b) n.
      const double c = std::cos(x.g[0]), sn = std::sin(x.g[0]);
      const Vector3 n0(c * p.n.x() - sn * p.n.y(), sn * p.n.x() + c * p.n.y(), p.n.z());
      auto* cost = new ceres::AutoDiffCostFunction<PairCost, 1, kGlobal, 1, 3, kKnot, kKnot, kKnot,
                                                   kKnot>(
          new PairCost{&model, &fa, &fb, in_base[p.a], in_base[p.b], n0, 1.0 / o.point_sigma_m});
      pair_blocks.push_back(problem->AddResidualBlock(cost, &loss, x.g, x.offset, x.theta,
                                                      x.knot(fa.knot), x.knot(fa.knot + 1),
                                                      x.knot(fb.knot), x.knot(fb.knot + 1)));
    }
    {
      auto* g = new PriorCost<kGlobal>{{1.0 / (o.heading_bias_sigma_deg * kDeg),
                                        1.0 / o.scale_error_sigma}};
      prior_blocks.push_back(problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost<kGlobal>, kGlobal, kGlobal>(g), nullptr, x.g));
      prior_blocks.push_back(problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost<1>, 1, 1>(
              new PriorCost<1>{{1.0 / o.time_offset_sigma_s}}),
          nullptr, x.offset));
      const double m = 1.0 / (o.mount_sigma_deg * kDeg);
      prior_blocks.push_back(problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost<3>, 3, 3>(new PriorCost<3>{{m, m, m}}),
          nullptr, x.theta));
      const double r0 = 1.0 / (o.attitude_sigma_deg * kDeg), p0 = 1.0 / o.position_sigma_m;
      prior_blocks.push_back(problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost<kKnot>, kKnot, kKnot>(
              new PriorCost<kKnot>{{r0, r0, r0, p0, p0, p0}}),
          nullptr, x.knot(0)));
      for (int k = 0; k + 1 < knots; ++k) {
        const double wr = 1.0 / walk_rot, wy = 1.0 / walk_yaw, wp = 1.0 / walk_pos;
        prior_blocks.push_back(problem->AddResidualBlock(
            new ceres::AutoDiffCostFunction<WalkCost, kKnot, kKnot, kKnot>(
                new WalkCost{{wr, wr, wy, wp, wp, wp}}),
            nullptr, x.knot(k), x.knot(k + 1)));
      }
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.max_num_iterations = o.max_iterations;
    so.num_threads = o.threads;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, problem.get(), &summary);
    std::ostringstream line;
    line << "radius " << fixed(1e3 * radius, 1) << " mm: " << pairs.size() << " pairs of "
         << queries.size() << " points, cost " << summary.initial_cost << " -> "
         << summary.final_cost << " in " << summary.iterations.size() << " iterations ("
         << (summary.termination_type == ceres::CONVERGENCE ? "converged" : "not converged")
         << "); heading bias "
         << fixed(x.g[0] / kDeg, 3) << " deg, scale error " << fixed(100.0 * x.g[1], 3)
         << " %, " << (o.estimate_time_offset ? "time offset " + fixed(1e3 * x.offset[0], 2) + " ms, " : "")
         << "mount correction [" << fixed(x.theta[0] / kDeg, 3) << ", "
         << fixed(x.theta[1] / kDeg, 3) << ", " << fixed(x.theta[2] / kDeg, 3) << "] deg";
    result.log.push_back(line.str());
    if (round + 1 == o.radius_schedule_m.size()) {
      // The problem's curvature: the overlap's alone, and the prior's.
      std::vector<double*> blocks = {x.g, x.offset, x.theta};
      for (int k = 0; k < knots; ++k) blocks.push_back(x.knot(k));
      const int size = kKnotRow + knots * kKnot;
      const Eigen::MatrixXd h_overlap = curvature(*problem, pair_blocks, blocks, size);
      Eigen::MatrixXd h_prior = curvature(*problem, prior_blocks, blocks, size);
      // A block held constant: a prior of no uncertainty, whatever its columns hold.
      if (!o.estimate_mount) h_prior.block(kMountRow, kMountRow, 3, 3) += Eigen::Matrix3d::Identity() * 1e12;
      if (!o.estimate_time_offset) h_prior(kOffsetRow, kOffsetRow) += 1e12;
      const Eigen::MatrixXd prior_cov =
          h_prior.llt().solve(Eigen::MatrixXd::Identity(size, size));
      const Eigen::MatrixXd post_cov =
          (h_prior + h_overlap).llt().solve(Eigen::MatrixXd::Identity(size, size));
      const auto obs = [&](int i, double unit) {
        return Observability{std::sqrt(std::max(0.0, prior_cov(i, i))) / unit,
                             std::sqrt(std::max(0.0, post_cov(i, i))) / unit};
      };
      result.heading_bias = obs(0, kDeg);
      result.scale = obs(1, 1.0);
      result.time_offset = obs(kOffsetRow, 1.0);
      for (int c = 0; c < 3; ++c) result.mount[c] = obs(kMountRow + c, kDeg);
      // Stretches of path.
      const double total = length.back();
      const int stretches = std::max(1, static_cast<int>(std::ceil(total / o.stretch_m - 1e-9)));
      for (int s = 0; s < stretches; ++s) {
        StretchReport rep;
        rep.from_m = s * o.stretch_m;
        rep.to_m = std::min(total, (s + 1) * o.stretch_m);
        size_t first = 0, last = 0;
        bool any = false;
        for (size_t k = 0; k < frames.size(); ++k) {
          const bool in = length[k] >= rep.from_m && (length[k] < rep.to_m || s + 1 == stretches);
          if (!in) continue;
          if (!any) first = k;
          last = k;
          any = true;
        }
        if (!any) continue;
        rep.from_s = frames[first].t - t0;
        rep.to_s = frames[last].t - t0;
        for (const Pair& p : pairs) {
          const size_t k = frame_of[p.a];
          if (k >= first && k <= last) ++rep.pairs;
        }
        for (int k = frames[first].knot; k <= frames[last].knot + 1; ++k) {
          for (int c = 0; c < 3; ++c) {
            const int base = kKnotRow + k * kKnot;
            const Observability r = obs(base + c, kDeg), t = obs(base + 3 + c, 1.0);
            if (r.posterior_sigma >= rep.attitude[c].posterior_sigma) rep.attitude[c] = r;
            if (t.posterior_sigma >= rep.position[c].posterior_sigma) rep.position[c] = t;
          }
        }
        result.stretches.push_back(rep);
      }
    }
  }

  // The residuals' distances before and after, over the final association.
  double before = 0.0, after = 0.0;
  for (const Pair& p : pairs) {
    const Frame& fa = frames[frame_of[p.a]];
    const Frame& fb = frames[frame_of[p.b]];
    before += std::pow(p.n.dot(placed(model, fa, initial, in_base[p.a]) -
                               placed(model, fb, initial, in_base[p.b])), 2);
    after += std::pow(p.n.dot(placed(model, fa, x, in_base[p.a]) -
                              placed(model, fb, x, in_base[p.b])), 2);
  }
  result.pairs = pairs.size();
  if (!pairs.empty()) {
    result.initial_rms_mm = 1e3 * std::sqrt(before / pairs.size());
    result.final_rms_mm = 1e3 * std::sqrt(after / pairs.size());
  }
  result.heading_bias_deg = x.g[0] / kDeg;
  result.scale_error = x.g[1];
  result.time_offset_s = x.offset[0];
  result.time_offset_estimated = o.estimate_time_offset;
  Rigid3 correction = Rigid3::Identity();
  Eigen::Matrix3d rotation;
  ceres::AngleAxisToRotationMatrix(x.theta, ceres::ColumnMajorAdapter3x3(rotation.data()));
  correction.linear() = rotation;
  result.mount_correction_rpy_deg = rpyDegOf(rotation);
  result.vehicle_T_base = scan.vehicle_T_base * correction;

  // The corrected path, frames and cloud.
  std::vector<Rigid3> moved(frames.size());  // new base * old base^-1
  for (size_t k = 0; k < frames.size(); ++k) {
    const Rigid3 base = basePose(model, frames[k], x);
    result.path.push_back({frames[k].t, base});
    moved[k] = base * frames[k].placed_base.inverse();
    PlacedFrame f = placed_frames[k];
    f.base_T_camera = moved[k] * f.base_T_camera;
    result.frames.push_back(f);
  }
  result.points = scan.points;
  for (size_t i = 0; i < result.points.size(); ++i) {
    ScanPoint& p = result.points[i];
    const Vector3 q = placed(model, frames[frame_of[i]], x, in_base[i]);
    p.x = static_cast<float>(q.x());
    p.y = static_cast<float>(q.y());
    p.z = static_cast<float>(q.z());
  }
  return result;
}

std::string toText(const TrajectoryOptimizationResult& r) {
  std::ostringstream s;
  for (const std::string& l : r.log) s << l << "\n";
  const auto obs = [](const Observability& o, int digits) {
    return "+-" + fixed(o.posterior_sigma, digits) + (o.observed() ? "" : " (prior holds)");
  };
  s << "\n"
    << r.pairs << " point-to-plane pairs; their distances " << fixed(r.initial_rms_mm, 2)
    << " mm RMS before, " << fixed(r.final_rms_mm, 2) << " mm after\n"
    << "heading bias " << fixed(r.heading_bias_deg, 3) << " deg " << obs(r.heading_bias, 3)
    << "; velocity scale error " << fixed(100.0 * r.scale_error, 3) << " % "
    << obs(Observability{100 * r.scale.prior_sigma, 100 * r.scale.posterior_sigma}, 3) << "\n";
  if (r.time_offset_estimated) {
    s << "time offset, camera to navigation " << fixed(1e3 * r.time_offset_s, 2) << " ms "
      << obs(Observability{1e3 * r.time_offset.prior_sigma, 1e3 * r.time_offset.posterior_sigma}, 2)
      << "\n";
  }
  s << "mount correction (roll, pitch, yaw) " << fixed(r.mount_correction_rpy_deg.x(), 3) << " "
    << obs(r.mount[0], 3) << ", " << fixed(r.mount_correction_rpy_deg.y(), 3) << " "
    << obs(r.mount[1], 3) << ", " << fixed(r.mount_correction_rpy_deg.z(), 3) << " "
    << obs(r.mount[2], 3) << " deg\n\n";
  s << "stretch m     time s         pairs  position sigma mm (x y z)        attitude sigma deg "
       "(roll pitch yaw)\n";
  for (const StretchReport& t : r.stretches) {
    s << std::left << std::setw(14) << (fixed(t.from_m, 1) + "-" + fixed(t.to_m, 1))
      << std::setw(15) << (fixed(t.from_s, 1) + "-" + fixed(t.to_s, 1)) << std::setw(7)
      << t.pairs;
    std::string pos, att;
    for (int c = 0; c < 3; ++c) {
      pos += fixed(1e3 * t.position[c].posterior_sigma, 1) + (t.position[c].observed() ? " " : "* ");
      att += fixed(t.attitude[c].posterior_sigma, 3) + (t.attitude[c].observed() ? " " : "* ");
    }
    s << std::setw(33) << pos << att << "\n";
  }
  s << "(* : the overlap does not observe it there; the navigation's prior holds)\n";
  return s.str();
}

std::string toJson(const TrajectoryOptimizationResult& r) {
  std::ostringstream s;
  s << std::setprecision(9);
  const auto obs = [&](const Observability& o) {
    std::ostringstream j;
    j << std::setprecision(9) << "{\"prior_sigma\": " << o.prior_sigma
      << ", \"posterior_sigma\": " << o.posterior_sigma
      << ", \"observed\": " << (o.observed() ? "true" : "false") << "}";
    return j.str();
  };
  s << "{\n  \"pairs\": " << r.pairs << ",\n  \"knots\": " << r.knots
    << ",\n  \"initial_rms_mm\": " << r.initial_rms_mm << ",\n  \"final_rms_mm\": "
    << r.final_rms_mm << ",\n  \"heading_bias_deg\": " << r.heading_bias_deg
    << ",\n  \"heading_bias\": " << obs(r.heading_bias) << ",\n  \"scale_error\": "
    << r.scale_error << ",\n  \"scale\": " << obs(r.scale)
    << ",\n  \"time_offset_estimated\": " << (r.time_offset_estimated ? "true" : "false")
    << ",\n  \"time_offset_s\": " << r.time_offset_s << ",\n  \"time_offset\": "
    << obs(r.time_offset)
    << ",\n  \"mount_correction_rpy_deg\": [" << r.mount_correction_rpy_deg.x() << ", "
    << r.mount_correction_rpy_deg.y() << ", " << r.mount_correction_rpy_deg.z()
    << "],\n  \"mount\": [" << obs(r.mount[0]) << ", " << obs(r.mount[1]) << ", "
    << obs(r.mount[2]) << "],\n  \"stretches\": [";
  for (size_t i = 0; i < r.stretches.size(); ++i) {
    const StretchReport& t = r.stretches[i];
    s << (i ? "," : "") << "\n    {\"from_m\": " << t.from_m << ", \"to_m\": " << t.to_m
      << ", \"from_s\": " << t.from_s << ", \"to_s\": " << t.to_s << ", \"pairs\": " << t.pairs
      << ", \"position_m\": [" << obs(t.position[0]) << ", " << obs(t.position[1]) << ", "
      << obs(t.position[2]) << "], \"attitude_deg\": [" << obs(t.attitude[0]) << ", "
      << obs(t.attitude[1]) << ", " << obs(t.attitude[2]) << "]}";
  }
  s << "\n  ],\n  \"log\": [";
  for (size_t i = 0; i < r.log.size(); ++i) {
    s << (i ? ", " : "") << "\"" << r.log[i] << "\"";
  }
  s << "]\n}\n";
  return s.str();
}

namespace {

// The true pose of each of the path's times.
std::vector<Rigid3> matchTruth(const std::vector<PathPose>& path,
                               const std::vector<PathPose>& truth) {
  std::vector<PathPose> sorted = truth;
  std::sort(sorted.begin(), sorted.end(),
            [](const PathPose& a, const PathPose& b) { return a.time_s < b.time_s; });
  std::vector<Rigid3> out;
  out.reserve(path.size());
  for (const PathPose& p : path) {
    const PathPose* match = poseAtTime(sorted, p.time_s);
    if (!match) {
      std::ostringstream m;
      m << std::setprecision(17) << "pathError: the true path has no pose at " << p.time_s << " s";
      throw std::invalid_argument(m.str());
    }
    out.push_back(match->world_T_base);
  }
  return out;
}

}  // namespace

Rigid3 alignPath(const std::vector<PathPose>& path, const std::vector<PathPose>& truth) {
  const std::vector<Rigid3> matched = matchTruth(path, truth);
  if (path.size() < 3) return Rigid3::Identity();
  // Each pose as its origin and the points 1 m along its axes: a straight path's positions alone
  // leave the turn about its line free.
  Eigen::Matrix3Xd from(3, 4 * path.size()), to(3, 4 * path.size());
  for (size_t k = 0; k < path.size(); ++k) {
    for (int c = 0; c < 4; ++c) {
      const Vector3 offset = c == 0 ? Vector3::Zero() : Vector3(Vector3::Unit(c - 1));
      from.col(static_cast<Eigen::Index>(4 * k + c)) = path[k].world_T_base * offset;
      to.col(static_cast<Eigen::Index>(4 * k + c)) = matched[k] * offset;
    }
  }
  Rigid3 t = Rigid3::Identity();
  t.matrix() = Eigen::umeyama(from, to, false);
  return t;
}

PathError pathError(const std::vector<PathPose>& path, const std::vector<PathPose>& truth,
                    bool aligned) {
  const std::vector<Rigid3> matched = matchTruth(path, truth);
  const Rigid3 fit = aligned ? alignPath(path, truth) : Rigid3::Identity();
  PathError e;
  double p2 = 0.0, a2 = 0.0;
  for (size_t k = 0; k < path.size(); ++k) {
    const Rigid3 pose = fit * path[k].world_T_base;
    const double dp = (pose.translation() - matched[k].translation()).norm();
    const double da =
        radToDeg(Eigen::AngleAxisd(pose.linear().transpose() * matched[k].linear()).angle());
    ++e.poses;
    p2 += dp * dp;
    a2 += da * da;
    e.position_max_m = std::max(e.position_max_m, dp);
    e.attitude_max_deg = std::max(e.attitude_max_deg, da);
  }
  if (e.poses > 0) {
    e.position_rms_m = std::sqrt(p2 / e.poses);
    e.attitude_rms_deg = std::sqrt(a2 / e.poses);
  }
  return e;
}

}  // namespace scanner
