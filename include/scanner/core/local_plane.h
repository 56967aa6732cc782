// The plane through some neighbouring points, as the trajectory optimisation pairs a point with
// the surface around it and the comparison with a reference scores a point against it: their
// mean, and the least direction of their scatter as the normal, with the scatter's eigenvalues
// to say whether the neighbours are flat (not an edge) and spread (not one line). ROS-free.
#pragma once

#include <Eigen/Eigenvalues>

#include "scanner/core/types.h"

namespace scanner {

struct LocalPlane {
  Point3 mean = Point3::Zero();
  Vector3 normal = Vector3::UnitZ();
  Vector3 eigenvalues = Vector3::Zero();  // of the scatter, ascending
  // Smallest against middle: the points lie on a plane, not over an edge or a fold.
  bool flat(double max_flatness) const { return eigenvalues[0] <= max_flatness * eigenvalues[1]; }
  // Middle against largest: they span the plane, not one line.
  bool spread(double min_spread) const { return eigenvalues[1] >= min_spread * eigenvalues[2]; }
};

// The plane of the points point_of(i) for each i of `indices` (at least one).
template <class Indices, class PointOf>
LocalPlane fitLocalPlane(const Indices& indices, PointOf point_of) {
  LocalPlane plane;
  for (const auto i : indices) plane.mean += point_of(i);
  plane.mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto i : indices) {
    const Vector3 e = point_of(i) - plane.mean;
    scatter += e * e.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  plane.eigenvalues = eig.eigenvalues();
  plane.normal = eig.eigenvectors().col(0);
  return plane;
}

}  // namespace scanner
