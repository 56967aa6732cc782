// core/cloud_comparison.h: the signed distance of a scan's points to a reference cloud's local
// surface, its statistics, what is not scored, and ICP onto the reference.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "scanner/core/cloud_comparison.h"
#include "scanner/core/geometry.h"

namespace scanner {
namespace {

// A 1 m square of the plane z = 0, points 5 mm apart.
std::vector<Point3> floorGrid() {
  std::vector<Point3> points;
  for (int i = 0; i <= 200; ++i) {
    for (int j = 0; j <= 200; ++j) points.emplace_back(0.005 * i, 0.005 * j, 0.0);
  }
  return points;
}

TEST(CloudComparison, DistancesAreToTheLocalSurfaceSignedTowardsWhereItWasSeenFrom) {
  ReferenceCloud reference{floorGrid(), {Point3(0.5, 0.5, 1.0)}};
  // Between the reference's points, above and below it: the distance is the height, not the
  // distance to the nearest point (up to 3.5 mm more here).
  const std::vector<Point3> scan = {{0.2525, 0.4025, 0.003}, {0.6025, 0.3025, -0.002},
                                    {0.5, 0.5, 0.0}};
  const CloudComparison c = compareToReference(scan, reference);
  ASSERT_EQ(c.distance_m.size(), 3u);
  EXPECT_NEAR(c.distance_m[0], 0.003, 1e-6);
  EXPECT_NEAR(c.distance_m[1], -0.002, 1e-6);
  EXPECT_NEAR(c.distance_m[2], 0.0, 1e-6);
  EXPECT_EQ(c.all.points, 3u);
  EXPECT_NEAR(c.all.mean_mm, (3.0 - 2.0) / 3.0, 1e-3);
  EXPECT_NEAR(c.all.rms_mm, std::sqrt((9.0 + 4.0) / 3.0), 1e-3);
  EXPECT_DOUBLE_EQ(c.all.below_5mm, 1.0);
  // Seen from below, the sign turns.
  reference.viewpoints = {Point3(0.5, 0.5, -1.0)};
  EXPECT_NEAR(compareToReference(scan, reference).distance_m[0], -0.003, 1e-6);
}

TEST(CloudComparison, AReferenceMadeOfLinesStillGivesItsPlane) {
  // As a scan's: lines of points 0.5 mm apart, the lines 15 mm apart, so that a point's nearest
  // neighbours are all on one line.
  std::vector<Point3> points;
  for (int line = 0; line < 40; ++line) {
    for (int i = 0; i < 1200; ++i) points.emplace_back(0.0005 * i, 0.015 * line, 0.0);
  }
  const CloudComparison c = compareToReference({{0.3, 0.3075, 0.004}, {0.2, 0.30, -0.001}},
                                               ReferenceCloud{points, {Point3(0, 0, 1)}});
  EXPECT_EQ(c.at_edges, 0u);
  EXPECT_NEAR(c.distance_m[0], 0.004, 1e-6);
  EXPECT_NEAR(c.distance_m[1], -0.001, 1e-6);
}

TEST(CloudComparison, AWrongPointFailsTheFigureAndPointsWithoutAReferenceAreNotScored) {
  const ReferenceCloud reference{floorGrid(), {Point3(0.5, 0.5, 1.0)}};
  std::vector<Point3> scan;
  for (int i = 0; i < 99; ++i) scan.emplace_back(0.1 + 0.008 * i, 0.5, 0.001);
  scan.emplace_back(0.5, 0.6, 0.008);  // one point 8 mm off
  scan.emplace_back(1.05, 0.5, 0.0);   // 5 cm beyond the reference's edge: its plane would be
                                       // extrapolated (max_gap_m)
  scan.emplace_back(0.5, 0.5, 0.3);    // 30 cm above it (max_distance_m)
  const CloudComparison c = compareToReference(scan, reference);
  EXPECT_EQ(c.not_covered, 2u);
  EXPECT_EQ(c.all.points, 100u);
  EXPECT_NEAR(c.all.below_5mm, 0.99, 1e-9);
  EXPECT_DOUBLE_EQ(c.all.below_1cm, 1.0);
  EXPECT_NEAR(c.all.p95_abs_mm, 1.0, 1e-3);
  EXPECT_NEAR(c.all.median_abs_mm, 1.0, 1e-3);
  EXPECT_TRUE(std::isnan(c.distance_m[100]));
}

TEST(CloudComparison, AReferenceThatIsNotFlatThereIsNotScored) {
  // A fold: the floor, and a wall standing on it along x = 0.5.
  std::vector<Point3> points;
  for (int i = 0; i <= 100; ++i) {
    for (int j = 0; j <= 100; ++j) {
      points.emplace_back(0.005 * i, 0.005 * j, 0.0);
      points.emplace_back(0.5, 0.005 * j, 0.005 * (i + 1));
    }
  }
  const CloudComparison c = compareToReference({{0.5, 0.25, 0.0}, {0.25, 0.25, 0.0}},
                                               ReferenceCloud{points, {}});
  EXPECT_EQ(c.at_edges, 1u);
  EXPECT_TRUE(std::isnan(c.distance_m[0]));
  EXPECT_NEAR(c.distance_m[1], 0.0, 1e-6);
}

TEST(CloudComparison, IcpFindsTheScansOffset) {
  // A corner of three faces and a ball: nothing slides.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Point3> reference;
  for (int k = 0; k < 30000; ++k) {
    const double a = u(rng), b = u(rng);
    reference.emplace_back(a, b, 0.0);
    reference.emplace_back(0.0, a, b);
    reference.emplace_back(a, 0.0, b);
    const double th = 2 * M_PI * u(rng), z = 2 * u(rng) - 1, r = std::sqrt(1 - z * z);
    reference.emplace_back(0.6 + 0.15 * r * std::cos(th), 0.6 + 0.15 * r * std::sin(th),
                           0.3 + 0.15 * z);
  }
  Rigid3 offset = Rigid3::Identity();
  offset.linear() = (Eigen::AngleAxisd(degToRad(1.0), Vector3(0.3, -0.5, 0.8).normalized()))
                        .toRotationMatrix();
  offset.translation() = Vector3(0.01, -0.008, 0.005);
  std::vector<Point3> scan;
  // Every third point: of each face and the ball (they come in turn).
  for (size_t i = 0; i < reference.size(); i += 3) scan.push_back(offset.inverse() * reference[i]);
  const IcpResult r = alignToReference(scan, reference);
  EXPECT_TRUE(r.converged);
  const Rigid3 left = r.reference_T_scan * offset.inverse();
  EXPECT_LT(left.translation().norm(), 2e-4)
      << "found " << r.reference_T_scan.translation().transpose() << ", rotation "
      << radToDeg(Eigen::AngleAxisd(r.reference_T_scan.linear()).angle()) << " deg; pairs "
      << r.fitness_mm << " mm";
  EXPECT_LT(radToDeg(Eigen::AngleAxisd(left.linear()).angle()), 0.02);
}

}  // namespace
}  // namespace scanner
