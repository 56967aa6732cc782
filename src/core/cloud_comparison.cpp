#include "scanner/core/cloud_comparison.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

#include "scanner/core/local_plane.h"

namespace scanner {
namespace {

// The points, or max_points of them chosen at random (a fixed seed: the same every run; a
// stride could alias with the order a scan's points come in, its frames and lines).
pcl::PointCloud<pcl::PointXYZ>::Ptr toPcl(const std::vector<Point3>& points, size_t max_points) {
  std::vector<size_t> chosen(points.size());
  std::iota(chosen.begin(), chosen.end(), size_t{0});
  if (max_points > 0 && points.size() > max_points) {
    std::mt19937_64 rng(1);
    for (size_t i = 0; i < max_points; ++i) {
      std::swap(chosen[i], chosen[i + rng() % (points.size() - i)]);
    }
    chosen.resize(max_points);
    std::sort(chosen.begin(), chosen.end());
  }
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(chosen.size());
  for (const size_t i : chosen) {
    const Point3& p = points[i];
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                   static_cast<float>(p.z())));
  }
  return cloud;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

ComparisonStatistics comparisonStatistics(const std::vector<float>& distance_m) {
  ComparisonStatistics s;
  std::vector<double> abs_mm;
  abs_mm.reserve(distance_m.size());
  double sum = 0, sum2 = 0;
  for (const float d : distance_m) {
    if (!std::isfinite(d)) continue;
    const double mm = 1e3 * static_cast<double>(d);
    sum += mm;
    sum2 += mm * mm;
    abs_mm.push_back(std::abs(mm));
    s.below_5mm += std::abs(mm) < 5.0;
    s.below_1cm += std::abs(mm) < 10.0;
    s.below_2cm += std::abs(mm) < 20.0;
    s.below_5cm += std::abs(mm) < 50.0;
  }
  s.points = abs_mm.size();
  if (s.points == 0) return s;
  const double n = static_cast<double>(s.points);
  s.mean_mm = sum / n;
  s.rms_mm = std::sqrt(sum2 / n);
  s.below_5mm /= n;
  s.below_1cm /= n;
  s.below_2cm /= n;
  s.below_5cm /= n;
  s.median_abs_mm = quantile(abs_mm, 0.5);
  s.p95_abs_mm = quantile(std::move(abs_mm), 0.95);
  return s;
}

CloudComparison compareToReference(const std::vector<Point3>& scan, const ReferenceCloud& reference,
                                   const CloudComparisonOptions& o) {
  if (reference.points.size() < static_cast<size_t>(std::max(3, o.neighbours))) {
    throw std::invalid_argument("the reference has " + std::to_string(reference.points.size()) +
                                " points: too few to fit its surface to");
  }
  if (o.neighbours < 3 || !(o.max_gap_m > 0) || !(o.max_distance_m > 0) ||
      !(o.max_flatness > 0)) {
    throw std::invalid_argument("comparison: neighbours must be at least 3, max_gap_m, "
                                "max_distance_m and max_flatness positive");
  }
  const std::vector<Point3>& views = reference.viewpoints;
  if (views.size() > 1 && views.size() != reference.points.size()) {
    throw std::invalid_argument("the reference has " + std::to_string(views.size()) +
                                " viewpoints for " + std::to_string(reference.points.size()) +
                                " points: give one for all or one per point");
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(toPcl(reference.points, 0));
  CloudComparison out;
  out.distance_m.assign(scan.size(), std::numeric_limits<float>::quiet_NaN());
  // A scan's points lie along its lines, far denser along them than across: the nearest
  // neighbours may all be on one line, which fixes no plane. Then more are taken.
  const int k_max = 16 * o.neighbours;
  std::vector<int> index;
  std::vector<float> d2;
  for (size_t i = 0; i < scan.size(); ++i) {
    const Point3& p = scan[i];
    const pcl::PointXYZ q(static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z()));
    bool fitted = false, covered = true;
    Point3 mean = Point3::Zero();
    Vector3 normal = Vector3::UnitZ();
    for (int k = o.neighbours; k <= k_max && !fitted; k *= 4) {
      if (tree.nearestKSearch(q, k, index, d2) < k ||
          d2[0] > static_cast<float>(o.max_distance_m * o.max_distance_m)) {
        covered = false;
        break;
      }
      const LocalPlane plane =
          fitLocalPlane(index, [&](int j) { return reference.points[static_cast<size_t>(j)]; });
      if (!plane.spread(o.min_spread)) continue;     // along one line: take more
      if (!plane.flat(o.max_flatness)) break;        // not flat: an edge
      mean = plane.mean;
      normal = plane.normal;
      fitted = true;
    }
    if (!covered) {
      ++out.not_covered;
      continue;
    }
    if (!fitted) {
      ++out.at_edges;
      continue;
    }
    if (!views.empty()) {
      const Point3& view = views.size() == 1 ? views[0] : views[static_cast<size_t>(index[0])];
      if (normal.dot(view - mean) < 0) normal = -normal;
    } else if (std::abs(normal.z()) > 0.5 ? normal.z() < 0 : normal.x() < 0) {
      normal = -normal;
    }
    const double distance = normal.dot(p - mean);
    const Point3 foot = p - distance * normal;
    if ((foot - reference.points[static_cast<size_t>(index[0])]).norm() > o.max_gap_m) {
      ++out.not_covered;  // beyond the reference's edge: its plane would be extrapolated
      continue;
    }
    out.distance_m[i] = static_cast<float>(distance);
  }
  out.all = comparisonStatistics(out.distance_m);
  return out;
}

IcpResult alignToReference(const std::vector<Point3>& scan, const std::vector<Point3>& reference,
                           const Rigid3& initial, const IcpOptions& o) {
  if (scan.size() < 10 || reference.size() < 10) {
    throw std::invalid_argument("ICP needs at least 10 points in the scan and the reference");
  }
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(toPcl(scan, o.max_points));
  icp.setInputTarget(toPcl(reference, o.max_points));
  icp.setMaxCorrespondenceDistance(o.max_correspondence_m);
  icp.setMaximumIterations(o.max_iterations);
  icp.setTransformationEpsilon(1e-10);
  pcl::PointCloud<pcl::PointXYZ> moved;
  icp.align(moved, initial.matrix().cast<float>());
  IcpResult r;
  r.converged = icp.hasConverged();
  r.reference_T_scan.matrix() = icp.getFinalTransformation().cast<double>();
  // Re-orthonormalise what came through float.
  const Eigen::Quaterniond q(r.reference_T_scan.linear());
  r.reference_T_scan.linear() = q.normalized().toRotationMatrix();
  r.fitness_mm = 1e3 * std::sqrt(icp.getFitnessScore(o.max_correspondence_m));
  return r;
}

}  // namespace scanner
