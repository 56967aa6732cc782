// Triangulation against points known to lie on the laser planes: project them into the camera,
// triangulate the pixels, compare.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "scanner/core/calibration.h"
#include "scanner/core/triangulation.h"

namespace scanner {
namespace {

class Triangulation : public ::testing::Test {
 protected:
  void SetUp() override {
    calibration_ = loadCalibration(std::string(SCANNER_SOURCE_DIR) +
                                   "/config/calibration_sim_truth.yaml");
    ASSERT_TRUE(calibration_.port.has_value());
    ASSERT_EQ(calibration_.lasers.size(), 2u);
  }
  // Points of laser `laser` visible in the image at ranges 0.5..4 m.
  std::vector<std::pair<Point3, Pixel>> pointsOnSheet(const Laser& laser, int n) const {
    const CameraModel camera = calibration_.cameraModel();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> x(-1.5, 1.5), y(-1.0, 1.0), z(0.5, 4.0);
    std::vector<std::pair<Point3, Pixel>> out;
    while (static_cast<int>(out.size()) < n) {
      Point3 p(x(rng), y(rng), z(rng));
      p -= laser.plane.signedDistance(p) * laser.plane.normal;  // onto the sheet
      const auto px = camera.project(p);
      if (p.z() > 0.3 && px && camera.inImage(*px)) out.emplace_back(p, *px);
    }
    return out;
  }
  Calibration calibration_;
};

TEST_F(Triangulation, RecoversPointsOnEachSheetThroughThePort) {
  const Triangulator tri(calibration_, TriangulationOptions());
  for (const Laser& laser : calibration_.lasers) {
    const auto truth = pointsOnSheet(laser, 500);
    std::vector<LineCentre> centres;
    for (const auto& [p, px] : truth) {
      centres.push_back({static_cast<float>(px.x()), static_cast<float>(px.y()), 30.f, 1.f});
    }
    std::vector<ScanPoint> points;
    const TriangulationStats stats = tri.triangulate(laser.id, centres, 12.5, &points);
    ASSERT_EQ(stats.points, points.size());
    // Only the float pixel (about 3e-5 px at u ~ 1000) and float output limit the agreement, and
    // the grazing rays near the projector's side are rejected.
    double worst = 0;
    size_t k = 0;
    for (size_t i = 0; i < truth.size() && k < points.size(); ++i) {
      const Point3& p = truth[i].first;
      const Point3 q(points[k].x, points[k].y, points[k].z);
      if ((q - p).norm() > 0.01) continue;  // this centre was rejected; the next point is its own
      worst = std::max(worst, (q - p).norm() / p.norm());
      EXPECT_EQ(points[k].laser_id, laser.id);
      EXPECT_DOUBLE_EQ(points[k].time, 12.5);
      ++k;
    }
    EXPECT_EQ(k, points.size());
    EXPECT_GT(points.size(), 450u);
    EXPECT_LT(worst, 2e-6) << "relative error, laser " << laser.id;
  }
}

TEST_F(Triangulation, ThePinholeModelIsExactForAPinholeCalibration) {
  Calibration pinhole = calibration_;
  pinhole.port.reset();
  const Triangulator tri(pinhole, TriangulationOptions());
  const CameraModel camera = pinhole.cameraModel();
  const Laser& laser = pinhole.lasers[0];
  const Point3 p(0.3, 0.1, 1.7);
  const Point3 on = p - laser.plane.signedDistance(p) * laser.plane.normal;
  const Pixel px = *camera.project(on);
  std::vector<ScanPoint> out;
  tri.triangulate(laser.id, {{float(px.x()), float(px.y()), 30.f, 1.f}}, 0, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].x, on.x(), 1e-5);
  EXPECT_NEAR(out[0].y, on.y(), 1e-5);
  EXPECT_NEAR(out[0].z, on.z(), 1e-5);
}

TEST_F(Triangulation, RejectsAndCountsWhatCannotBeAPoint) {
  TriangulationOptions options;
  options.max_range_m = 2.0;
  const Triangulator tri(calibration_, options);
  const Laser& laser = calibration_.lasers[0];
  const CameraModel camera = calibration_.cameraModel();
  auto centreOf = [&](const Point3& p) {
    const Pixel px = *camera.project(p - laser.plane.signedDistance(p) * laser.plane.normal);
    return LineCentre{float(px.x()), float(px.y()), 30.f, 1.f};
  };
  std::vector<LineCentre> centres = {
      centreOf(Point3(0, 0, 1.0)),                // good
      centreOf(Point3(0.2, 0.2, 3.0)),            // beyond max_range_m
      LineCentre{-5.f, 10.f, 30.f, 1.f},          // outside the image
      LineCentre{2500.f, 10.f, 30.f, 1.f},        // outside the image
  };
  std::vector<ScanPoint> out;
  const TriangulationStats s = tri.triangulate(laser.id, centres, 0, &out);
  EXPECT_EQ(s.centres, 4u);
  EXPECT_EQ(s.points, 1u);
  EXPECT_EQ(s.out_of_range, 1u);
  EXPECT_EQ(s.outside_image, 2u);
  EXPECT_EQ(out.size(), 1u);

  // A plane through the camera centre: every ray lies in it or meets it at the centre (grazing
  // or behind).
  Calibration through = calibration_;
  through.port.reset();
  through.lasers[0].plane = Plane{Vector3(1, 0, 0), 0.0};
  const Triangulator t2(through, TriangulationOptions());
  out.clear();
  const TriangulationStats s2 =
      t2.triangulate(through.lasers[0].id, {{959.5f, 300.f, 30.f, 1.f}}, 0, &out);
  EXPECT_EQ(s2.grazing, 1u);
  EXPECT_TRUE(out.empty());
  // A plane behind the camera.
  through.lasers[0].plane = Plane{Vector3(0, 0, 1), 1.0};  // z = -1
  const Triangulator t3(through, TriangulationOptions());
  const TriangulationStats s3 =
      t3.triangulate(through.lasers[0].id, {{959.5f, 599.5f, 30.f, 1.f}}, 0, &out);
  EXPECT_EQ(s3.behind, 1u);
  EXPECT_TRUE(out.empty());
}

TEST_F(Triangulation, AnUnknownLaserIsAnError) {
  const Triangulator tri(calibration_, TriangulationOptions());
  std::vector<ScanPoint> out;
  EXPECT_THROW(tri.triangulate(7, {{100.f, 100.f, 30.f, 1.f}}, 0, &out), std::invalid_argument);
  TriangulationOptions bad;
  bad.max_range_m = 0.1;
  EXPECT_THROW(Triangulator(calibration_, bad), std::invalid_argument);
}

TEST_F(Triangulation, QualityGrowsWithStrengthAndFallsWithWidth) {
  const Triangulator tri(calibration_, TriangulationOptions());
  EXPECT_NEAR(tri.quality(0.f, 1.f), 0.0, 1e-6);
  EXPECT_NEAR(tri.quality(10.f, 1.f), 1 - std::exp(-1.0), 1e-6);
  EXPECT_LT(tri.quality(5.f, 1.f), tri.quality(20.f, 1.f));
  EXPECT_NEAR(tri.quality(1000.f, 1.f), 1.0, 1e-6);
  EXPECT_NEAR(tri.quality(1000.f, 4.f), 0.5, 1e-6);  // 2 px of excess width: half
  EXPECT_LT(tri.quality(1000.f, 6.f), tri.quality(1000.f, 4.f));
}

}  // namespace
}  // namespace scanner
