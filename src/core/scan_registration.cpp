// Multi-scan registration (core/scan_registration.h): PCL for the kd-trees, normals, features and
// the pairwise ICP; the pairs' own correspondences for their overlap, residual and covariance; the
// pose graph (core/pose_graph.cpp) for global consistency.
#include "scanner/core/scan_registration.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <random>
#include <sstream>
#include <stdexcept>
#include <mutex>
#include <thread>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <pcl/common/common.h>
#include <pcl/common/io.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/common/centroid.h>
#include <pcl/common/eigen.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/correspondence_rejection_median_distance.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include "scanner/core/geometry.h"

namespace scanner {
namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

// One scan, prepared: its points with normals (from all its points), a sample for the fine
// alignment and a smaller one for the coarse; its kd-tree over the fine sample.
struct Prepared {
  Cloud::Ptr full, fine, coarse;  // every point; a sample of max_points; a smaller one
  std::vector<bool> full_boundary, fine_boundary;  // of each point: on the surface's edge
  pcl::KdTreeFLANN<pcl::PointNormal> full_tree, coarse_tree;
  double coarse_spacing_m = 0.0;  // the median nearest-neighbour distance within `coarse`
  double spacing_m = 0.0;         // the surface's sampling (LocalSurface), the median
  double nearest_m = 0.0;         // the median nearest-neighbour distance
  double extent_m = 0.0;
};

pcl::PointCloud<pcl::PointXYZ>::Ptr toPcl(const std::vector<Point3>& points) {
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(points.size());
  for (const Point3& p : points) {
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                   static_cast<float>(p.z())));
  }
  return cloud;
}

// Which of `size` points a sample of n takes: all of them, or n chosen at random, in order.
std::vector<size_t> sampleIndices(size_t size, size_t n, unsigned seed) {
  std::vector<size_t> index(size);
  std::iota(index.begin(), index.end(), 0);
  if (size <= n) return index;
  std::mt19937 random(seed);
  std::shuffle(index.begin(), index.end(), random);
  index.resize(n);
  std::sort(index.begin(), index.end());
  return index;
}

Cloud::Ptr sample(const Cloud& cloud, const std::vector<size_t>& index) {
  auto out = pcl::make_shared<Cloud>();
  out->reserve(index.size());
  for (const size_t i : index) out->push_back(cloud[i]);
  return out;
}

// work(k) for every k in [0, count), on every core (up to eight), each k once.
void parallelFor(size_t count, const std::function<void(size_t)>& work) {
  std::atomic<size_t> next{0};
  const auto worker = [&] {
    for (size_t k = next++; k < count; k = next++) work(k);
  };
  std::vector<std::thread> threads;
  const size_t cores = std::max(1u, std::min(std::thread::hardware_concurrency(), 8u));
  for (size_t t = 1; t < std::min(cores, count); ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
}

// A point's normal from its neighbourhood, and the spacing of the surface's sampling there. The
// 16 nearest neighbours, as PCL's normal estimation takes them, where they span a surface; where
// they lie on one line (a laser scanner's profile: its points a millimetre apart along the line,
// centimetres between lines), a radius doubled until the neighbourhood reaches across to the next
// lines (up to 32 times the 16th neighbour's distance). The spacing is the nearest neighbour's
// distance, or half the gap between the lines.
struct LocalSurface {
  Eigen::Vector3f normal = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  float curvature = 0.0f;
  double spacing_m = 0.0;
  double nearest_m = 0.0;  // the nearest neighbour's distance
  bool boundary = false;   // its neighbours lie to one side: the edge of the scanned surface
};

LocalSurface localSurface(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                          const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, size_t i) {
  constexpr int kNeighbours = 16;
  constexpr float kFlat = 0.01f;  // the second eigenvalue below this of the largest: one line
  LocalSurface out;
  std::vector<int> k;
  std::vector<float> k2;
  if (tree.nearestKSearch(cloud[i], kNeighbours, k, k2) < 3) return out;
  out.spacing_m = out.nearest_m = std::sqrt(static_cast<double>(k2[1]));
  float radius = 2.0f * std::sqrt(k2.back());
  for (int attempt = 0;; ++attempt) {
    EIGEN_ALIGN16 Eigen::Matrix3f covariance;
    Eigen::Vector4f centroid;
    if (k.size() < 3 ||
        pcl::computeMeanAndCovarianceMatrix(cloud, k, covariance, centroid) < 3) {
      return out;
    }
    Eigen::Vector3f values;
    pcl::eigen33(covariance, values);  // ascending
    if (values[1] >= kFlat * values[2]) {
      pcl::solvePlaneParameters(covariance, out.normal.x(), out.normal.y(), out.normal.z(),
                                out.curvature);
      pcl::flipNormalTowardsViewpoint(cloud[i], 0.0f, 0.0f, 0.0f, out.normal.x(), out.normal.y(),
                                      out.normal.z());  // the scan's origin: where it was seen from
      // Inside the surface the neighbours' centroid lies near the point; on its edge, where a
      // half disc of them remains, about 0.4 of the neighbourhood's reach away (a fifth of the
      // reach is the limit: chosen on the bunny, as the edge band's five spacings were).
      const Eigen::Vector3f off = centroid.head<3>() - cloud[i].getVector3fMap();
      const float reach = attempt > 0 ? radius : std::sqrt(k2.back());
      out.boundary = (off - off.dot(out.normal) * out.normal).norm() > 0.2f * reach;
      // Half the gap to the next line, which lies between half the radius and the radius.
      if (attempt > 0) out.spacing_m = 0.375 * radius;
      return out;
    }
    if (attempt == 4) return out;  // a line alone in space: no plane
    radius *= 2.0f;
    tree.radiusSearch(cloud[i], radius, k, k2);
  }
}

// The median of the values (the upper one of an even count); 0 for none.
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Median distance from a point to its nearest neighbour, over a sample of points.
double medianSpacing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud) {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  std::vector<double> d;
  std::vector<int> k(2);
  std::vector<float> k2(2);
  const size_t step = std::max<size_t>(1, cloud->size() / 2000);
  for (size_t i = 0; i < cloud->size(); i += step) {
    if (tree.nearestKSearch((*cloud)[i], 2, k, k2) == 2) d.push_back(std::sqrt(k2[1]));
  }
  return median(std::move(d));
}

constexpr double kEdgeBand = 5.0;  // spacings: the band along a surface's edge not matched jointly
constexpr size_t kJointMatches = 1000;  // a scan's matches, for the joint refinement

Prepared prepare(const std::vector<Point3>& points, size_t max_points, unsigned seed) {
  const auto xyz = toPcl(points);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(xyz);
  std::vector<LocalSurface> local(xyz->size());
  parallelFor(xyz->size(), [&](size_t i) { local[i] = localSurface(*xyz, tree, i); });
  Prepared s;
  {  // the surface's spacing: the median over a sample, as medianSpacing takes it
    std::vector<double> d, nearest;
    const size_t step = std::max<size_t>(1, xyz->size() / 2000);
    for (size_t i = 0; i < xyz->size(); i += step) {
      if (local[i].spacing_m > 0.0) d.push_back(local[i].spacing_m);
      if (local[i].nearest_m > 0.0) nearest.push_back(local[i].nearest_m);
    }
    s.spacing_m = median(std::move(d));
    s.nearest_m = median(std::move(nearest));
  }
  Cloud all;
  all.reserve(points.size());
  for (size_t i = 0; i < xyz->size(); ++i) {
    if (!local[i].normal.allFinite()) continue;  // too few neighbours for a plane
    pcl::PointNormal p;
    p.x = (*xyz)[i].x;
    p.y = (*xyz)[i].y;
    p.z = (*xyz)[i].z;
    p.normal_x = local[i].normal.x();
    p.normal_y = local[i].normal.y();
    p.normal_z = local[i].normal.z();
    p.curvature = local[i].curvature;
    all.push_back(p);
    s.full_boundary.push_back(local[i].boundary);
  }
  s.full = pcl::make_shared<Cloud>(all);
  {  // the edge's band: a range scanner's points curl and scatter near its silhouette
    const double band = kEdgeBand * s.spacing_m;
    std::vector<bool> near_edge = s.full_boundary;
    std::vector<int> k;
    std::vector<float> k2;
    if (!s.full->empty()) s.full_tree.setInputCloud(s.full);
    for (size_t i = 0; i < all.size(); ++i) {
      if (!s.full_boundary[i]) continue;
      s.full_tree.radiusSearch(all[i], band, k, k2);
      for (const int j : k) near_edge[static_cast<size_t>(j)] = true;
    }
    s.full_boundary = std::move(near_edge);
  }
  const std::vector<size_t> fine = sampleIndices(all.size(), max_points, seed);
  s.fine = sample(all, fine);
  for (const size_t i : fine) s.fine_boundary.push_back(s.full_boundary[i]);
  s.coarse = sample(*s.fine, sampleIndices(s.fine->size(), std::min<size_t>(4000, max_points), seed + 1));
  if (!s.fine->empty()) {
    s.coarse_tree.setInputCloud(s.coarse);
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz_coarse(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::copyPointCloud(*s.coarse, *xyz_coarse);
    s.coarse_spacing_m = medianSpacing(xyz_coarse);
  }
  Eigen::Vector4f lo, hi;
  pcl::getMinMax3D(*s.fine, lo, hi);
  s.extent_m = (hi - lo).head<3>().norm();
  return s;
}

Eigen::Matrix4f toMatrix(const Rigid3& t) { return t.matrix().cast<float>(); }
Rigid3 toRigid(const Eigen::Matrix4f& m) {
  Rigid3 t = Rigid3::Identity();
  const Eigen::Matrix3d r = m.block<3, 3>(0, 0).cast<double>();
  t.linear() = Eigen::Quaterniond(r).normalized().toRotationMatrix();
  t.translation() = m.block<3, 1>(0, 3).cast<double>();
  return t;
}

// The points of `source` that a_T_b puts within `gate` of the target's (a radius search, which
// gives up early on a point far from everything: the nearest-neighbour search of ICP does not).
Cloud::Ptr nearTarget(const pcl::KdTreeFLANN<pcl::PointNormal>& target, const Cloud& source,
                      const Rigid3& a_T_b, double gate) {
  auto out = pcl::make_shared<Cloud>();
  std::vector<int> k;
  std::vector<float> k2;
  for (const auto& p : source) {
    const Eigen::Vector3d q = a_T_b * Eigen::Vector3d(p.x, p.y, p.z);
    pcl::PointNormal s;
    s.x = static_cast<float>(q.x());
    s.y = static_cast<float>(q.y());
    s.z = static_cast<float>(q.z());
    if (target.radiusSearch(s, gate, k, k2, 1) > 0) out->push_back(p);
  }
  return out;
}

// Point-to-plane ICP of b onto a from a_T_b, through the gates (metres) from widest to narrowest:
// the small samples while a gate is wider than four times `fine_gate` and than three spacings of
// a's small sample (a large scan's sample of 4,000 points is sparse), then b's sample against every
// point of a. Each gate aligns only b's points then within it of a's.
Rigid3 icp(const Prepared& a, const Prepared& b, Rigid3 a_T_b, const std::vector<double>& gates,
           double fine_gate, double converged_m) {
  for (size_t g = 0; g < gates.size(); ++g) {
    const bool coarse = gates[g] > std::max(4 * fine_gate, 3 * a.coarse_spacing_m);
    const Cloud::Ptr source = nearTarget(coarse ? a.coarse_tree : a.full_tree,
                                         coarse ? *b.coarse : *b.fine, a_T_b, gates[g]);
    if (source->size() < 30) break;  // nothing left to align: the pair is judged as it stands
    pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal, float> icp;
    // The narrow gates against every point of a: the tangent plane of a sample's point a
    // millimetre away would bias a curved surface's fit towards its convex side.
    icp.setInputTarget(coarse ? a.coarse : a.full);
    icp.setInputSource(source);
    icp.setMaxCorrespondenceDistance(gates[g]);
    const bool last = g + 1 == gates.size();
    icp.setMaximumIterations(last ? 30 : 20);
    icp.setTransformationEpsilon(converged_m * converged_m);
    icp.setTransformationRotationEpsilon(
        1.0 - 0.5 * std::pow(converged_m / std::max(a.extent_m, 1e-3), 2));
    icp.setEuclideanFitnessEpsilon(1e-9);
    auto median = pcl::make_shared<pcl::registration::CorrespondenceRejectorMedianDistance>();
    median->setMedianFactor(3.0);
    icp.addCorrespondenceRejector(median);
    Cloud moved;
    icp.align(moved, toMatrix(a_T_b));
    if (icp.nr_iterations_ > 0) a_T_b = toRigid(icp.getFinalTransformation());
  }
  return a_T_b;
}

// The pair's own measure at a_T_b: b's fine points matched on a's surface within the gate and
// with normals within 45 degrees give the overlap; those within residual_gate (where a's tangent
// plane is a's surface: the last ICP gate) the residual, the information and its directions.
void measurePair(const Prepared& a, const Prepared& b, double gate, double residual_gate,
                 double degenerate_ratio, PairRegistration* pair) {
  const Eigen::Matrix3d r = pair->a_T_b.linear();
  const Eigen::Vector3d t = pair->a_T_b.translation();
  std::vector<Eigen::Vector3d> where, normal;
  std::vector<double> residual;
  size_t matched = 0;
  std::vector<int> k(1);
  std::vector<float> k2(1);
  for (const auto& p : *b.fine) {
    const Eigen::Vector3d q = r * Eigen::Vector3d(p.x, p.y, p.z) + t;
    pcl::PointNormal s;
    s.x = static_cast<float>(q.x());
    s.y = static_cast<float>(q.y());
    s.z = static_cast<float>(q.z());
    if (a.full_tree.nearestKSearch(s, 1, k, k2) != 1 || k2[0] > gate * gate) continue;
    const auto& m = (*a.full)[static_cast<size_t>(k[0])];
    const Eigen::Vector3d n(m.normal_x, m.normal_y, m.normal_z);
    const Eigen::Vector3d nb = r * Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
    if (std::abs(n.dot(nb)) < std::cos(kPi / 4)) continue;
    ++matched;
    if (k2[0] > residual_gate * residual_gate) continue;
    where.push_back(q);
    normal.push_back(n);
    residual.push_back(n.dot(q - Eigen::Vector3d(m.x, m.y, m.z)));
  }
  pair->correspondences = where.size();
  pair->overlap = static_cast<double>(matched) /
                  static_cast<double>(std::max<size_t>(1, std::min(a.fine->size(), b.fine->size())));
  if (where.size() < 12) {
    pair->rms_mm = 0.0;
    pair->observed_directions = 0;
    return;
  }
  double sum2 = 0.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < where.size(); ++i) {
    sum2 += residual[i] * residual[i];
    centre += where[i];
  }
  centre /= static_cast<double>(where.size());
  pair->rms_mm = 1e3 * std::sqrt(sum2 / static_cast<double>(where.size()));
  double spread2 = 0.0;
  for (const auto& q : where) spread2 += (q - centre).squaredNorm();
  const double size = std::sqrt(spread2 / static_cast<double>(where.size()));
  // The information about the left perturbation at the origin (for the covariance), and about
  // one at the overlap's centre with the rotation scaled by its size (for the directions).
  Matrix6 h = Matrix6::Zero(), hn = Matrix6::Zero();
  for (size_t i = 0; i < where.size(); ++i) {
    Eigen::Matrix<double, 6, 1> j, jn;
    j << where[i].cross(normal[i]), normal[i];
    jn << (where[i] - centre).cross(normal[i]) / size, normal[i];
    h += j * j.transpose();
    hn += jn * jn.transpose();
  }
  const double sigma2 = std::max(sum2 / std::max<double>(1.0, where.size() - 6.0), 1e-16);
  const Eigen::SelfAdjointEigenSolver<Matrix6> eig(hn);
  const double top = eig.eigenvalues().maxCoeff();
  pair->observed_directions = 0;
  for (int i = 0; i < 6; ++i) {
    if (eig.eigenvalues()[i] > degenerate_ratio * top) ++pair->observed_directions;
  }
  pair->weakest_ratio = top > 0.0 ? eig.eigenvalues()[0] / top : 0.0;  // ascending
  pair->weakest = eig.eigenvectors().col(0);
  pair->covariance = sigma2 * h.inverse();
}

// b's fine points on a's surface at a_T_b, for the joint refinement: within the gate of a point of
// a's, with normals within 45 degrees; at most `limit` of them, spread over b's sample.
std::vector<SurfaceMatch> surfaceMatches(const Prepared& a, const Prepared& b, const Rigid3& a_T_b,
                                         double gate, size_t limit) {
  std::vector<SurfaceMatch> out;
  std::vector<int> k(1);
  std::vector<float> k2(1);
  const size_t step = std::max<size_t>(1, b.fine->size() / std::max<size_t>(1, limit));
  for (size_t i = 0; i < b.fine->size(); i += step) {
    if (b.fine_boundary[i]) continue;  // seen at a grazing angle, or cut off
    const auto& p = (*b.fine)[i];
    const Eigen::Vector3d pb(p.x, p.y, p.z);
    const Eigen::Vector3d q = a_T_b * pb;
    pcl::PointNormal s;
    s.x = static_cast<float>(q.x());
    s.y = static_cast<float>(q.y());
    s.z = static_cast<float>(q.z());
    if (a.full_tree.nearestKSearch(s, 1, k, k2) != 1 || k2[0] > gate * gate) continue;
    if (a.full_boundary[static_cast<size_t>(k[0])]) continue;  // b's point may lie beyond a's edge
    const auto& m = (*a.full)[static_cast<size_t>(k[0])];
    const Eigen::Vector3d n(m.normal_x, m.normal_y, m.normal_z);
    const Eigen::Vector3d nb = a_T_b.linear() * Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
    if (std::abs(n.dot(nb)) < std::cos(kPi / 4)) continue;
    SurfaceMatch match;
    match.p_b = pb;
    match.q_a = Eigen::Vector3d(m.x, m.y, m.z);
    match.n_a = n;
    out.push_back(match);
  }
  return out;
}

// Overlap of b on a at a_T_b, cheaply: the fraction of b's small sample within gate of any of a's
// points.
double roughOverlap(const Prepared& a, const Prepared& b, const Rigid3& a_T_b, double gate) {
  size_t near = 0;
  std::vector<int> k(1);
  std::vector<float> k2(1);
  for (const auto& p : *b.coarse) {
    const Eigen::Vector3d q = a_T_b * Eigen::Vector3d(p.x, p.y, p.z);
    pcl::PointNormal s;
    s.x = static_cast<float>(q.x());
    s.y = static_cast<float>(q.y());
    s.z = static_cast<float>(q.z());
    if (a.full_tree.nearestKSearch(s, 1, k, k2) == 1 && k2[0] <= gate * gate) ++near;
  }
  return b.coarse->empty() ? 0.0 : static_cast<double>(near) / static_cast<double>(b.coarse->size());
}

// FPFH features of a voxel-filtered copy: the points and their descriptors.
struct Features {
  Cloud::Ptr points;
  pcl::PointCloud<pcl::FPFHSignature33>::Ptr descriptors;
};

Features features(const Prepared& s, double voxel) {
  Features f;
  f.points = pcl::make_shared<Cloud>();
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setInputCloud(s.fine);
  grid.setLeafSize(static_cast<float>(voxel), static_cast<float>(voxel), static_cast<float>(voxel));
  grid.filter(*f.points);
  f.descriptors = pcl::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(f.points);
  fpfh.setInputNormals(f.points);
  fpfh.setRadiusSearch(5.0 * voxel);
  fpfh.compute(*f.descriptors);
  return f;
}

// A coarse a_T_b from features, or nothing when too few agree.
std::optional<Rigid3> featureAlignment(const Features& a, const Features& b, double voxel) {
  pcl::SampleConsensusPrerejective<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> sac;
  sac.setInputSource(b.points);
  sac.setSourceFeatures(b.descriptors);
  sac.setInputTarget(a.points);
  sac.setTargetFeatures(a.descriptors);
  sac.setMaximumIterations(5000);
  sac.setNumberOfSamples(3);
  sac.setCorrespondenceRandomness(3);
  sac.setSimilarityThreshold(0.9f);
  sac.setMaxCorrespondenceDistance(static_cast<float>(1.5 * voxel));
  sac.setInlierFraction(0.2f);
  Cloud moved;
  sac.align(moved);
  if (!sac.hasConverged()) return std::nullopt;
  return toRigid(sac.getFinalTransformation());
}

// A used pair as an edge of the pose graph: its pose and its information.
PoseGraphEdge edgeOf(const PairRegistration& p) {
  PoseGraphEdge e;
  e.a = p.a;
  e.b = p.b;
  e.a_T_b = p.a_T_b;
  e.information = p.covariance.inverse();
  return e;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void progress(const RegistrationOptions& o, const std::string& stage, size_t done, size_t total) {
  if (o.progress) o.progress(stage, done, total);
}

}  // namespace

std::string weakestDirectionText(const PairRegistration& p) {
  const Vector3 turn = p.weakest.head<3>(), slide = p.weakest.tail<3>();
  const bool slides = slide.norm() >= turn.norm();
  const Vector3 axis = (slides ? slide : turn).normalized();
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%s [%.2f, %.2f, %.2f] at %.1e", slides ? "a slide along" :
                "a turn about", axis.x(), axis.y(), axis.z(), p.weakest_ratio);
  return buf;
}

ScanRegistrationResult registerScans(const std::vector<RegistrationScan>& scans,
                                     const RegistrationOptions& o) {
  const size_t n = scans.size();
  if (n < 2) throw std::invalid_argument("registration needs at least two scans; " +
                                         std::to_string(n) + " given");
  if (o.fixed >= n) throw std::invalid_argument("the fixed scan's index is out of range");
  for (const RegistrationScan& s : scans) {
    if (s.points.size() < 100) {
      throw std::invalid_argument("scan '" + s.name + "' has " + std::to_string(s.points.size()) +
                                  " points; registration needs at least 100");
    }
    for (const Point3& p : s.points) {
      if (!p.allFinite()) {
        throw std::invalid_argument("scan '" + s.name + "' has a point that is not finite (NaN or "
                                    "infinite); remove such points first");
      }
    }
  }
  const auto start = std::chrono::steady_clock::now();
  ScanRegistrationResult result;
  result.registered.assign(n, false);
  result.why_not.assign(n, "");

  // Each scan prepared, and the spacing.
  std::vector<Prepared> prepared;
  prepared.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    progress(o, "normals", i, n);
    prepared.push_back(prepare(scans[i].points, o.max_points, 7u + static_cast<unsigned>(i)));
  }
  progress(o, "normals", n, n);
  // The median over the scans of one of their prepared figures.
  const auto overScans = [&](double Prepared::*figure) {
    std::vector<double> each;
    for (const auto& p : prepared) each.push_back(p.*figure);
    return median(std::move(each));
  };
  const double spacing = o.spacing_m > 0.0 ? o.spacing_m : overScans(&Prepared::spacing_m);
  result.spacing_m = spacing;
  const double extent = overScans(&Prepared::extent_m);
  const double fine_gate = 3.0 * spacing;
  // Three nearest-neighbour distances: the finest gate where the sampling is even. ICP has
  // converged when a step moves the points by less than a hundredth of the finer of the two.
  const double finest = 3.0 * overScans(&Prepared::nearest_m);
  const double converged = 1e-2 * std::min(fine_gate, finest);
  const double max_offset = o.max_offset_m > 0.0 ? o.max_offset_m : 0.1 * extent;
  // The gates: from the starting poses' offset down to three spacings, halving.
  std::vector<double> gates;
  for (double g = std::max(max_offset, fine_gate); g > fine_gate; g *= 0.5) gates.push_back(g);
  gates.push_back(fine_gate);
  std::vector<double> refine = {4.0 * fine_gate, 2.0 * fine_gate, fine_gate};
  // Across a line scan's profiles the nearest point of the other scan may lie centimetres away,
  // and its tangent plane there misses a curved surface by millimetres (towards its convex side:
  // the spheres and cylinders lift a scan). Last, only the points near the other's profiles:
  // within three nearest-neighbour distances, where the sampling is even.
  if (finest < 0.7 * fine_gate) {
    gates.push_back(finest);
    refine.push_back(finest);
  }
  {
    std::ostringstream line;
    line << n << " scans; point spacing " << fixed(1e3 * spacing, 3) << " mm, extent "
         << fixed(extent, 3) << " m; ICP gates " << fixed(1e3 * gates.front(), 1) << " to "
         << fixed(1e3 * gates.back(), 2) << " mm (" << fixed(secondsSince(start), 1) << " s)";
    result.log.push_back(line.str());
  }

  // Starting poses: given, else found from features against the scans already placed.
  std::vector<Rigid3> poses(n, Rigid3::Identity());
  std::vector<bool> placed(n, false);
  for (size_t i = 0; i < n; ++i) {
    if (scans[i].initial) {
      poses[i] = *scans[i].initial;
      placed[i] = true;
    }
  }
  if (!scans[o.fixed].initial) placed[o.fixed] = true;  // the fixed one defines the frame
  if (std::count(placed.begin(), placed.end(), false) > 0) {
    const double voxel = std::max(4.0 * spacing, extent / 60.0);
    std::vector<Features> f(n);
    for (size_t i = 0; i < n; ++i) {
      progress(o, "features", i, n);
      f[i] = features(prepared[i], voxel);
    }
    progress(o, "features", n, n);
    // Each unplaced scan against the placed ones, the latest placed first: the first match that
    // overlaps well places it (else the best that overlaps enough); passes repeat while any is
    // placed, so a scan may be placed against one placed after it. Each pair is tried once.
    std::vector<std::vector<bool>> tried(n, std::vector<bool>(n, false));
    std::vector<size_t> order;
    for (size_t i = 0; i < n; ++i) {
      if (placed[i]) order.push_back(i);
    }
    for (bool grew = true; grew;) {
      grew = false;
      for (size_t j = 0; j < n; ++j) {
        if (placed[j]) continue;
        std::optional<std::pair<size_t, Rigid3>> best;
        double best_overlap = 0.0;
        for (auto it = order.rbegin(); it != order.rend(); ++it) {
          const size_t i = *it;
          if (tried[i][j]) continue;
          tried[i][j] = true;
          const auto coarse = featureAlignment(f[i], f[j], voxel);
          if (!coarse) continue;
          const Rigid3 i_T_j =
              icp(prepared[i], prepared[j], *coarse, {3 * voxel, voxel, 2 * fine_gate}, fine_gate,
                  converged);
          const double overlap = roughOverlap(prepared[i], prepared[j], i_T_j, 2 * fine_gate);
          if (overlap > best_overlap) {
            best_overlap = overlap;
            best = std::make_pair(i, poses[i] * i_T_j);
          }
          if (overlap >= 2 * o.min_overlap) break;
        }
        if (!best || best_overlap < o.min_overlap) continue;
        poses[j] = best->second;
        placed[j] = grew = true;
        order.push_back(j);
        result.log.push_back("'" + scans[j].name + "' placed from features against '" +
                             scans[best->first].name + "': " + fixed(100 * best_overlap, 1) +
                             " % of it overlaps (" + fixed(secondsSince(start), 1) + " s)");
      }
    }
    for (size_t j = 0; j < n; ++j) {
      if (!placed[j]) {
        result.why_not[j] = "no starting pose given, and its features match no other scan's "
                            "well enough to place it (give it one with --initial)";
      }
    }
  }
  // Poses relative to the fixed scan's: it stays where it is.
  const Rigid3 to_fixed = poses[o.fixed].inverse();
  for (auto& p : poses) p = to_fixed * p;

  for (int round = 0; round < std::max(1, o.rounds); ++round) {
    // Every pair of placed scans: aligned from the current poses where they overlap.
    std::vector<PairRegistration> pairs;
    // After the first round, a pair found apart stays apart: the graph moves poses by far less. So
    // does a pair with a scan the graph did not place: it is still at its start, for which the
    // later rounds' narrow gates are not meant.
    const std::vector<PairRegistration> before = std::move(result.pairs);
    const std::vector<bool> reached_before = result.registered;
    size_t total = 0;
    for (size_t a = 0; a < n; ++a) {
      for (size_t b = a + 1; b < n; ++b) total += placed[a] && placed[b] ? 1 : 0;
    }
    size_t done = 0;
    const std::vector<double>& schedule = round == 0 ? gates : refine;
    // One pair, aligned from the current poses where they overlap.
    const auto alignPair = [&](size_t a, size_t b) {
      PairRegistration pair;
      pair.a = a;
      pair.b = b;
      const Rigid3 start = poses[a].inverse() * poses[b];
      const auto earlier = std::find_if(before.begin(), before.end(), [&](const PairRegistration& p) {
        return p.a == a && p.b == b;
      });
      if (earlier != before.end() &&
          (earlier->correspondences == 0 || !reached_before[a] || !reached_before[b])) {
        return *earlier;
      }
      if (roughOverlap(prepared[a], prepared[b], start, 2.0 * schedule.front()) < 0.5 * o.min_overlap &&
          roughOverlap(prepared[b], prepared[a], start.inverse(), 2.0 * schedule.front()) <
              0.5 * o.min_overlap) {
        pair.why_not = "they do not overlap";
        return pair;
      }
      // The wide gates first; a pair that then barely overlaps is not refined further.
      std::vector<double> wide, narrow;
      for (const double g : schedule) (g > 4 * fine_gate ? wide : narrow).push_back(g);
      pair.a_T_b = icp(prepared[a], prepared[b], start, wide, fine_gate, converged);
      const double after_wide =
          std::max(roughOverlap(prepared[a], prepared[b], pair.a_T_b, 2 * fine_gate),
                   roughOverlap(prepared[b], prepared[a], pair.a_T_b.inverse(), 2 * fine_gate));
      if (after_wide < 0.5 * o.min_overlap) {
        pair.why_not = "they do not overlap (" + fixed(100 * after_wide, 1) +
                       " % after the coarse alignment)";
        return pair;
      }
      pair.a_T_b = icp(prepared[a], prepared[b], pair.a_T_b, narrow, fine_gate, converged);
      measurePair(prepared[a], prepared[b], fine_gate, std::min(fine_gate, finest), o.degenerate_ratio,
                  &pair);
      if (pair.overlap < o.min_overlap) {
        pair.why_not = "they overlap by " + fixed(100 * pair.overlap, 1) + " % (less than " +
                       fixed(100 * o.min_overlap, 0) + " %)";
      } else if (pair.observed_directions < 6) {
        pair.why_not = "their overlap fixes only " + std::to_string(pair.observed_directions) +
                       " of the 6 directions (the least fixed: " + weakestDirectionText(pair) +
                       " in the frame of '" + scans[a].name + "'; one flat surface, a corridor, or a "
                       "surface of revolution: give a pose along it from the navigation or a "
                       "survey, and keep --max-offset-m below its error)";
      } else {
        pair.used = true;
      }
      return pair;
    };
    // The pairs on every core: each reads the prepared scans and writes its own slot.
    std::vector<std::pair<size_t, size_t>> todo;
    for (size_t a = 0; a < n; ++a) {
      for (size_t b = a + 1; b < n; ++b) {
        if (placed[a] && placed[b]) todo.emplace_back(a, b);
      }
    }
    std::vector<PairRegistration> slots(todo.size());
    std::mutex progress_mutex;
    parallelFor(todo.size(), [&](size_t k) {
      slots[k] = alignPair(todo[k].first, todo[k].second);
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(o, round == 0 ? "pairs" : "pairs again", ++done, total);
    });
    pairs = std::move(slots);
    progress(o, round == 0 ? "pairs" : "pairs again", total, total);
    // The scans joined to the fixed one through used pairs.
    std::vector<bool> reached(n, false);
    std::queue<size_t> next;
    reached[o.fixed] = true;
    next.push(o.fixed);
    while (!next.empty()) {
      const size_t s = next.front();
      next.pop();
      for (const auto& p : pairs) {
        if (!p.used) continue;
        const size_t other = p.a == s ? p.b : p.b == s ? p.a : n;
        if (other < n && !reached[other]) {
          reached[other] = true;
          next.push(other);
        }
      }
    }
    std::vector<PoseGraphEdge> edges;
    for (const auto& p : pairs) {
      if (p.used && reached[p.a]) edges.push_back(edgeOf(p));
    }
    // Poses along a spanning tree first (the graph starts near its answer), then the graph.
    std::vector<bool> set(n, false);
    set[o.fixed] = true;
    for (bool grew = true; grew;) {
      grew = false;
      for (const auto& e : edges) {
        if (set[e.a] && !set[e.b]) {
          poses[e.b] = poses[e.a] * e.a_T_b;
          set[e.b] = grew = true;
        } else if (set[e.b] && !set[e.a]) {
          poses[e.a] = poses[e.b] * e.a_T_b.inverse();
          set[e.a] = grew = true;
        }
      }
    }
    if (!edges.empty()) poses = solvePoseGraph(poses, edges, o.fixed);
    size_t used = 0;
    for (const auto& p : pairs) used += p.used ? 1 : 0;
    result.log.push_back("round " + std::to_string(round + 1) + ": " + std::to_string(used) +
                         " of " + std::to_string(pairs.size()) + " pairs used (" +
                         fixed(secondsSince(start), 1) + " s)");
    for (size_t i = 0; i < n; ++i) {
      result.registered[i] = reached[i];
      if (reached[i]) {
        result.why_not[i].clear();
      } else if (placed[i]) {
        // The best reason its pairs give.
        const PairRegistration* best = nullptr;
        for (const auto& p : pairs) {
          if ((p.a == i || p.b == i) && (!best || p.overlap > best->overlap)) best = &p;
        }
        std::string why = "it is joined to '" + scans[o.fixed].name + "' by no chain of overlapping scans";
        if (best && best->overlap > 0.0) {
          why += "; its best pair, with '" + scans[best->a == i ? best->b : best->a].name + "': " +
                 best->why_not;
        } else {
          why += "; it overlaps no other scan";
        }
        result.why_not[i] = why;
      }
    }
    result.pairs = pairs;
  }
  // Last, every used pair's matches at once, both ways, each weighted by its pair's residual: the
  // graph fuses each pair's own answer, this their evidence, so that a scan sits where all its
  // neighbours' surfaces put it. Only points away from either scan's edge are matched (a range
  // scanner's points curl near its silhouettes, and a point beyond the other's edge has no
  // partner). When a scan is left with fewer than kJointMatches of them (line scans, whose
  // profiles are all edge; scans of a few hundred points), the graph's poses are the answer.
  // Matched again after each solve, until no scan moves a point by more than the convergence; one
  // that has not settled by then is not taken either.
  std::vector<const PairRegistration*> joint;
  for (const auto& p : result.pairs) {
    if (p.used && result.registered[p.a] && result.registered[p.b]) joint.push_back(&p);
  }
  const double match_gate = std::min(fine_gate, finest);
  const std::vector<Rigid3> from_graph = poses;
  for (int round = 0; round < o.joint_rounds && !joint.empty(); ++round) {
    progress(o, "joint", static_cast<size_t>(round), static_cast<size_t>(o.joint_rounds));
    std::vector<std::vector<SurfaceMatch>> each(2 * joint.size());
    parallelFor(each.size(), [&](size_t k) {
      const PairRegistration& p = *joint[k / 2];
      const size_t a = k % 2 == 0 ? p.a : p.b, b = k % 2 == 0 ? p.b : p.a;
      each[k] = surfaceMatches(prepared[a], prepared[b], poses[a].inverse() * poses[b], match_gate,
                               o.max_points / 2);
      const double weight = 1.0 / std::max(1e-3 * p.rms_mm, 0.1 * match_gate);
      for (auto& m : each[k]) {
        m.a = a;
        m.b = b;
        m.weight = weight;
      }
    });
    std::vector<SurfaceMatch> matches;
    std::vector<size_t> per_scan(n, 0);
    for (auto& e : each) {
      for (const SurfaceMatch& m : e) ++per_scan[m.a], ++per_scan[m.b];
      matches.insert(matches.end(), e.begin(), e.end());
    }
    size_t fewest = n;  // of the registered scans that move
    for (size_t i = 0; i < n; ++i) {
      if (i == o.fixed || !result.registered[i]) continue;
      if (fewest == n || per_scan[i] < per_scan[fewest]) fewest = i;
    }
    if (fewest < n && per_scan[fewest] < kJointMatches) {
      result.log.push_back("no joint refinement: '" + scans[fewest].name + "' has " +
                           std::to_string(per_scan[fewest]) + " matches away from the scans' "
                           "edges (fewer than " + std::to_string(kJointMatches) +
                           "); the graph's poses are kept");
      break;
    }
    const std::vector<Rigid3> solved = solveSurfaceMatches(poses, matches, {}, o.fixed);
    double moved = 0.0;  // the most a point within a scan's extent moved
    for (size_t i = 0; i < n; ++i) {
      const Rigid3 d = poses[i].inverse() * solved[i];
      moved = std::max(moved, d.translation().norm() +
                                  Eigen::AngleAxisd(d.linear()).angle() * prepared[i].extent_m);
    }
    poses = solved;
    result.log.push_back("joint refinement " + std::to_string(round + 1) + ": " +
                         std::to_string(matches.size()) + " matches of " +
                         std::to_string(joint.size()) + " pairs; the scans moved up to " +
                         fixed(1e3 * moved, 4) + " mm (" + fixed(secondsSince(start), 1) + " s)");
    if (moved < converged) break;
    if (round + 1 == o.joint_rounds) {  // it has not settled: the matches do not hold the scans
      poses = from_graph;
      result.log.push_back("the joint refinement did not settle (the scans still moved up to " +
                           fixed(1e3 * moved, 3) + " mm in its last round); the graph's poses are kept");
    }
  }
  if (o.joint_rounds > 0 && !joint.empty()) progress(o, "joint", 1, 1);
  result.poses = poses;
  return result;
}

}  // namespace scanner
