// The scans' pose graph (core/scan_registration.h): each pose a quaternion and a translation, each
// edge's error the left perturbation log(T_est * T_meas^-1) in a's frame, whitened by the square
// root of its information; the fixed scan held.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <stdexcept>

#include "scanner/core/scan_registration.h"

namespace scanner {
namespace {

struct EdgeCost {
  Eigen::Quaterniond q_meas;
  Eigen::Vector3d t_meas;
  Eigen::Matrix<double, 6, 6> sqrt_information;  // upper: r = U e with U^T U = information

  template <typename T>
  bool operator()(const T* qa, const T* ta, const T* qb, const T* tb, T* residual) const {
    using Q = Eigen::Quaternion<T>;
    using V = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Q> Qa(qa), Qb(qb);
    const Eigen::Map<const V> Ta(ta), Tb(tb);
    const Q qa_inv = Qa.conjugate();
    const Q q_est = qa_inv * Qb;                  // a_T_b's rotation
    const V t_est = qa_inv * (Tb - Ta);           // and translation
    const Q dq = q_est * q_meas.cast<T>().conjugate();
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

}  // namespace

std::vector<Rigid3> solvePoseGraph(std::vector<Rigid3> poses, const std::vector<PoseGraphEdge>& edges,
                                   size_t fixed) {
  if (fixed >= poses.size()) throw std::invalid_argument("solvePoseGraph: the fixed pose is out of range");
  std::vector<Eigen::Quaterniond> q(poses.size());
  std::vector<Eigen::Vector3d> t(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    q[i] = Eigen::Quaterniond(poses[i].linear()).normalized();
    t[i] = poses[i].translation();
  }
  ceres::Problem problem;
  std::vector<bool> in(poses.size(), false);
  for (const PoseGraphEdge& e : edges) {
    if (e.a >= poses.size() || e.b >= poses.size() || e.a == e.b) {
      throw std::invalid_argument("solvePoseGraph: an edge joins scans that are not there");
    }
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(e.information);
    if (llt.info() != Eigen::Success) continue;  // not positive definite: it says nothing
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 6, 4, 3, 4, 3>(
        new EdgeCost{Eigen::Quaterniond(e.a_T_b.linear()).normalized(), e.a_T_b.translation(),
                     llt.matrixU()});
    problem.AddResidualBlock(cost, nullptr, q[e.a].coeffs().data(), t[e.a].data(),
                             q[e.b].coeffs().data(), t[e.b].data());
    in[e.a] = in[e.b] = true;
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!in[i]) continue;
    problem.SetManifold(q[i].coeffs().data(), new ceres::EigenQuaternionManifold);
    if (i == fixed) {
      problem.SetParameterBlockConstant(q[i].coeffs().data());
      problem.SetParameterBlockConstant(t[i].data());
    }
  }
  if (!in[fixed]) return poses;  // nothing joins the fixed scan: nothing to solve against
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!in[i]) continue;
    poses[i].linear() = q[i].normalized().toRotationMatrix();
    poses[i].translation() = t[i];
  }
  return poses;
}

}  // namespace scanner
