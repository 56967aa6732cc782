// The scans' pose graph and their joint refinement (core/scan_registration.h): each pose a
// quaternion and a translation, the fixed scan held. A graph edge's error is the left perturbation
// log(T_est * T_meas^-1) in a's frame, whitened by the square root of its information; a surface
// match's the distance of b's point from a's tangent plane.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <stdexcept>
#include <thread>

#include "scanner/core/scan_registration.h"

namespace scanner {
namespace {

// a_T_b from the two poses' blocks (world_T_a and world_T_b: a quaternion and a translation each).
template <typename T>
void relativePose(const T* qa, const T* ta, const T* qb, const T* tb, Eigen::Quaternion<T>* q_ab,
                  Eigen::Matrix<T, 3, 1>* t_ab) {
  const Eigen::Map<const Eigen::Quaternion<T>> Qa(qa), Qb(qb);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> Ta(ta), Tb(tb);
  const Eigen::Quaternion<T> qa_inv = Qa.conjugate();
  *q_ab = qa_inv * Qb;
  *t_ab = qa_inv * (Tb - Ta);
}

struct EdgeCost {
  Eigen::Quaterniond q_meas;
  Eigen::Vector3d t_meas;
  Eigen::Matrix<double, 6, 6> sqrt_information;  // upper: r = U e with U^T U = information

  template <typename T>
  bool operator()(const T* qa, const T* ta, const T* qb, const T* tb, T* residual) const {
    Eigen::Quaternion<T> q_est;
    Eigen::Matrix<T, 3, 1> t_est;
    relativePose(qa, ta, qb, tb, &q_est, &t_est);
    const Eigen::Quaternion<T> dq = q_est * q_meas.cast<T>().conjugate();
    Eigen::Matrix<T, 6, 1> e;
    // 2 vec(dq), signed so that the short way round is taken.
    const T sign = dq.w() < T(0) ? T(-1) : T(1);
    e.template head<3>() = T(2) * sign * dq.vec();
    e.template tail<3>() = t_est - dq * t_meas.cast<T>();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information.cast<T>() * e;
    return true;
  }
};

// A point of b on a's tangent plane: the distance along a's normal, in a's frame, weighted.
struct MatchCost {
  Eigen::Vector3d p_b, q_a, n_a;
  double weight;

  template <typename T>
  bool operator()(const T* qa, const T* ta, const T* qb, const T* tb, T* residual) const {
    Eigen::Quaternion<T> q_ab;
    Eigen::Matrix<T, 3, 1> t_ab;
    relativePose(qa, ta, qb, tb, &q_ab, &t_ab);
    const Eigen::Matrix<T, 3, 1> in_a = q_ab * p_b.cast<T>() + t_ab;
    residual[0] = T(weight) * n_a.cast<T>().dot(in_a - q_a.cast<T>());
    return true;
  }
};

// The poses as Ceres blocks: a quaternion and a translation each; those that a residual touches
// are on the quaternion manifold, the fixed one held; solved, then read back.
class PoseBlocks {
 public:
  explicit PoseBlocks(const std::vector<Rigid3>& poses) : q_(poses.size()), t_(poses.size()), in_(poses.size(), false) {
    for (size_t i = 0; i < poses.size(); ++i) {
      q_[i] = Eigen::Quaterniond(poses[i].linear()).normalized();
      t_[i] = poses[i].translation();
    }
  }
  size_t size() const { return q_.size(); }
  void add(ceres::CostFunction* cost, ceres::LossFunction* loss, size_t a, size_t b) {
    problem_.AddResidualBlock(cost, loss, q_[a].coeffs().data(), t_[a].data(), q_[b].coeffs().data(),
                              t_[b].data());
    in_[a] = in_[b] = true;
  }
  // The poses that best agree with the residuals; as they were when nothing joins the fixed one.
  std::vector<Rigid3> solve(std::vector<Rigid3> poses, size_t fixed, int iterations) {
    if (!in_[fixed]) return poses;
    for (size_t i = 0; i < size(); ++i) {
      if (!in_[i]) continue;
      problem_.SetManifold(q_[i].coeffs().data(), new ceres::EigenQuaternionManifold);
      if (i == fixed) {
        problem_.SetParameterBlockConstant(q_[i].coeffs().data());
        problem_.SetParameterBlockConstant(t_[i].data());
      }
    }
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    options.max_num_iterations = iterations;
    options.function_tolerance = 1e-12;
    options.parameter_tolerance = 1e-12;
    options.num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem_, &summary);
    for (size_t i = 0; i < size(); ++i) {
      if (!in_[i]) continue;
      poses[i].linear() = q_[i].normalized().toRotationMatrix();
      poses[i].translation() = t_[i];
    }
    return poses;
  }

 private:
  ceres::Problem problem_;
  std::vector<Eigen::Quaterniond> q_;
  std::vector<Eigen::Vector3d> t_;
  std::vector<bool> in_;
};

}  // namespace

namespace {

// A graph edge as a residual block; false when its information is not positive definite.
bool addEdge(PoseBlocks* blocks, const PoseGraphEdge& e) {
  if (e.a >= blocks->size() || e.b >= blocks->size() || e.a == e.b) {
    throw std::invalid_argument("the pose graph has an edge that joins scans that are not there");
  }
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(e.information);
  if (llt.info() != Eigen::Success) return false;  // it says nothing
  blocks->add(new ceres::AutoDiffCostFunction<EdgeCost, 6, 4, 3, 4, 3>(new EdgeCost{
                  Eigen::Quaterniond(e.a_T_b.linear()).normalized(), e.a_T_b.translation(),
                  llt.matrixU()}),
              nullptr, e.a, e.b);
  return true;
}

}  // namespace

std::vector<Rigid3> solvePoseGraph(std::vector<Rigid3> poses, const std::vector<PoseGraphEdge>& edges,
                                   size_t fixed) {
  return solveSurfaceMatches(std::move(poses), {}, edges, fixed);
}

std::vector<Rigid3> solveSurfaceMatches(std::vector<Rigid3> poses,
                                        const std::vector<SurfaceMatch>& matches,
                                        const std::vector<PoseGraphEdge>& edges, size_t fixed,
                                        double huber) {
  if (fixed >= poses.size()) throw std::invalid_argument("the fixed scan's index is out of range");
  PoseBlocks blocks(poses);
  for (const PoseGraphEdge& e : edges) addEdge(&blocks, e);
  if (!matches.empty()) {
    auto* loss = new ceres::HuberLoss(huber);  // shared: the problem counts its users, frees it once
    for (const SurfaceMatch& m : matches) {
      if (m.a >= poses.size() || m.b >= poses.size() || m.a == m.b) {
        throw std::invalid_argument("a surface match joins scans that are not there");
      }
      blocks.add(new ceres::AutoDiffCostFunction<MatchCost, 1, 4, 3, 4, 3>(
                     new MatchCost{m.p_b, m.q_a, m.n_a, m.weight}),
                 loss, m.a, m.b);
    }
  }
  return blocks.solve(std::move(poses), fixed, matches.empty() ? 100 : 50);
}

}  // namespace scanner
