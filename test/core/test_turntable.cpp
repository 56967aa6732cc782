// The turntable reconstruction: the axis and angles files (the real set's and broken ones),
// placing points by angle on fixed numbers, the agreement metric on synthetic stripes with a known
// answer, the top's height and texture.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "scanner/core/geometry.h"
#include "scanner/core/turntable.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

const std::string kVase = std::string(SCANNER_SHARED_DATA) + "/real/turntable_vase";

// The ConfigError text of parsing `yaml`, or "" when it parses.
std::string axisError(const std::string& yaml) {
  try {
    parseTurntableAxis(yaml, "axis.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(TurntableAxisFile, TheAuthorsFileGivesAnOrthonormalFrameOnTheirAxis) {
  const TurntableAxis axis = loadTurntableAxis(kVase + "/turntable_axis.yaml");
  EXPECT_NEAR(axis.point_m.x(), -0.022423177, 1e-12);
  EXPECT_NEAR(axis.point_m.y(), 0.058515176, 1e-12);
  EXPECT_NEAR(axis.point_m.z(), 0.387462296, 1e-12);
  // The file's direction has norm 0.99981: normalised.
  EXPECT_NEAR(axis.direction.norm(), 1.0, 1e-12);
  EXPECT_NEAR(axis.direction.y(), -0.837516887 / 0.9998135682, 1e-9);
  const Eigen::Matrix3d& r = axis.camera_R_turntable;
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LT((r.col(2) - axis.direction).norm(), 1e-12);
  // x is the board's x (its first column, 0.994 long) made unit and perpendicular.
  EXPECT_GT(r.col(0).dot(Vector3(-0.707622635, -0.456474539, 0.528883197).normalized()), 0.9999);
}

TEST(TurntableAxisFile, ABadFileNamesTheKeyAndTheFix) {
  const std::string point = "axis_point_mm: [1, 2, 300]\n";
  EXPECT_EQ(axisError(point + "axis_direction: [0, -1, 0]\n"), "");
  std::string e = axisError(point);
  EXPECT_NE(e.find("'axis_direction'"), std::string::npos) << e;
  EXPECT_NE(e.find("is missing: give the axis direction"), std::string::npos) << e;
  e = axisError("axis_direction: [0, -1, 0]\n");
  EXPECT_NE(e.find("axis_point_mm"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -2, 0]\n");
  EXPECT_NE(e.find("'axis_direction'"), std::string::npos) << e;
  EXPECT_NE(e.find("norm is 2"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1]\n");
  EXPECT_NE(e.find("'axis_direction'"), std::string::npos) << e;
  EXPECT_NE(e.find("list of 3 numbers"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1, 0]\naxis_drection: [0, 1, 0]\n");
  EXPECT_NE(e.find("axis_drection"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1, 0]\n"
                        "board_rotation_image001_to_camera: [[1, 0, 0], [0, 0, -1], [0, 1, 0]]\n");
  EXPECT_EQ(e, "");
  e = axisError(point + "axis_direction: [0, -1, 0]\n"
                        "board_rotation_image001_to_camera: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n");
  EXPECT_NE(e.find("board_rotation_image001_to_camera"), std::string::npos) << e;
  EXPECT_NE(e.find("90 degrees from axis_direction"), std::string::npos) << e;
  e = axisError(point + "axis_direction: [0, -1, 0]\n"
                        "board_rotation_image001_to_camera: [[1, 0], [0, 0, -1], [0, 1, 0]]\n");
  EXPECT_NE(e.find("3 rows of 3"), std::string::npos) << e;
  EXPECT_THROW(loadTurntableAxis("/nonexistent/axis.yaml"), ConfigError);
}

TEST(TurntableAnglesFile, RowsAndErrors) {
  const auto rows = parseTurntableAngles("image,angle_rad\na.png,0\nb.png, -0.25\n\n", "a.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].image, "b.png");
  EXPECT_DOUBLE_EQ(rows[1].angle_rad, -0.25);
  EXPECT_DOUBLE_EQ(turntableAngleOf(rows, "/some/folder/b.png"), -0.25);
  EXPECT_THROW(turntableAngleOf(rows, "c.png"), ConfigError);
  try {
    parseTurntableAngles("image,angle_rad\na.png,0\nb.png,zero\n", "a.csv");
    ADD_FAILURE() << "a bad number parsed";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3: 'angle_rad' is 'zero'"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(parseTurntableAngles("image,angle_deg\na.png,0\n", "a.csv"), ConfigError);
  EXPECT_THROW(parseTurntableAngles("image,angle_rad\na.png,0\na.png,1\n", "a.csv"), ConfigError);
  const auto real = loadTurntableAngles(kVase + "/turntable_angles.csv");
  ASSERT_EQ(real.size(), 72u);
  EXPECT_NEAR(real.back().angle_rad, -6.256182580, 1e-12);
}

// Axis 400 mm ahead of the camera, pointing up (camera -y): the turntable frame's x is the
// camera's x, its y = z x x the camera's z (away from the camera).
TurntableAxis uprightAxis() {
  return parseTurntableAxis("axis_point_mm: [10, 20, 400]\naxis_direction: [0, -1, 0]\n", "t");
}

TEST(TurntablePlacement, APointTurnsWithTheTableOnFixedNumbers) {
  const TurntableAxis axis = uprightAxis();
  EXPECT_LT((axis.camera_R_turntable.col(1) - Vector3::UnitZ()).norm(), 1e-12);
  // The turntable point (50, 0, 100) mm: at angle 0 the camera sees it at (60, -80, 400) mm.
  const Point3 q(0.05, 0.0, 0.1);
  EXPECT_LT((turntableTCamera(axis, 0.0) * Point3(0.06, -0.08, 0.4) - q).norm(), 1e-12);
  // Turned +90 degrees about up (counter-clockwise seen from above), turntable x goes to where
  // turntable y was: 50 mm further from the camera.
  EXPECT_LT((turntableTCamera(axis, kPi / 2) * Point3(0.01, -0.08, 0.45) - q).norm(), 1e-12);
  // And -90 degrees: 50 mm nearer.
  EXPECT_LT((turntableTCamera(axis, -kPi / 2) * Point3(0.01, -0.08, 0.35) - q).norm(), 1e-12);

  TurntableView a, b;
  a.angle_rad = 0.0;
  b.angle_rad = kPi / 2;
  auto point = [](double x, double y, double z) {
    ScanPoint p;
    p.x = static_cast<float>(x), p.y = static_cast<float>(y), p.z = static_cast<float>(z);
    return p;
  };
  a.points = {point(0.06, -0.08, 0.4), point(0.01, 0.021, 0.4)};  // the second: 1 mm below
  b.points = {point(0.01, -0.08, 0.45), point(0.31, -0.08, 0.4)};  // the second: 300 mm out
  TurntableVolume volume{0.25, 0.0, 0.3};
  std::vector<int> view_of_point;
  const std::vector<ScanPoint> placed = placeTurntableViews(axis, {a, b}, 1.0, volume,
                                                            &view_of_point);
  ASSERT_EQ(placed.size(), 2u);
  EXPECT_EQ(view_of_point, (std::vector<int>{0, 1}));
  for (const ScanPoint& p : placed) {
    EXPECT_NEAR(p.x, 0.05, 1e-7);
    EXPECT_NEAR(p.y, 0.0, 1e-7);
    EXPECT_NEAR(p.z, 0.1, 1e-7);
  }
  // The reversed sign puts b's point on the other side of the axis.
  const std::vector<ScanPoint> reversed = placeTurntableViews(axis, {a, b}, -1.0, volume);
  ASSERT_EQ(reversed.size(), 2u);
  EXPECT_NEAR(reversed[1].x, -0.05, 1e-7);
  EXPECT_NEAR(reversed[1].y, 0.0, 1e-7);

  // A perturbed axis: shifted 1 mm along camera x, the same point lands 1 mm less far along x.
  const TurntableAxis moved = perturbedAxis(axis, Vector3(0.001, 0, 0), Vector3::Zero());
  EXPECT_NEAR((turntableTCamera(moved, 0.0) * Point3(0.06, -0.08, 0.4)).x(), 0.049, 1e-12);
  // Tilted 90 degrees about camera z: the axis then points along camera +x.
  const TurntableAxis tilted = perturbedAxis(axis, Vector3::Zero(), Vector3(0, 0, kPi / 2));
  EXPECT_LT((tilted.direction - Vector3::UnitX()).norm(), 1e-12);
}

// Parallel straight stripes 2 mm apart on the plane z = 0, one per view, with every odd view
// lifted by `lift_m`, and a little noise.
void stripes(int views, double lift_m, double noise_m, std::vector<ScanPoint>* points,
             std::vector<int>* view_of_point) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, noise_m);
  for (int v = 0; v < views; ++v) {
    for (double y = -0.02; y <= 0.02 + 1e-9; y += 0.0002) {
      ScanPoint p;
      p.x = static_cast<float>(0.002 * v);
      p.y = static_cast<float>(y);
      p.z = static_cast<float>((v % 2) * lift_m + noise(rng));
      points->push_back(p);
      view_of_point->push_back(v);
    }
  }
}

TEST(TurntableAgreement, NoiseOnAPlane) {
  std::vector<ScanPoint> points;
  std::vector<int> views;
  stripes(20, 0.0, 0.0001, &points, &views);
  const ViewAgreement a = viewAgreement(points, views);
  EXPECT_EQ(a.points, points.size());
  // Every point but those near the stripes' ends and the outer stripes has neighbours.
  EXPECT_GT(a.evaluated, points.size() * 8 / 10);
  // The distance of a point with noise sigma from a plane through many: |N(0, sigma)|, median
  // 0.674 sigma, RMS sigma, 95th percentile 1.96 sigma.
  EXPECT_NEAR(a.median_m, 0.0000674, 0.000008);
  EXPECT_NEAR(a.rms_m, 0.0001, 0.00001);
  EXPECT_NEAR(a.p95_m, 0.000196, 0.00002);
}

TEST(TurntableAgreement, AnOffsetBetweenViewsIsMeasured) {
  std::vector<ScanPoint> points;
  std::vector<int> views;
  stripes(20, 0.001, 0.00001, &points, &views);
  const ViewAgreement a = viewAgreement(points, views);
  // Within 5 mm of a point: the neighbour stripes 2 mm away (the other parity) over 2 sqrt(21)
  // mm each, the stripes 4 mm away (its own parity) over 2 sqrt(9) mm each. The fitted plane is
  // level at their mean height, which lies 1 mm * sqrt(21) / (sqrt(21) + 3) = 0.604 mm from the
  // point's own stripe.
  const double expected = 0.001 * std::sqrt(21.0) / (std::sqrt(21.0) + 3.0);
  EXPECT_NEAR(a.median_m, expected, 0.00002);
  // Only one other view within reach: no surface to compare with.
  std::vector<ScanPoint> two;
  std::vector<int> two_views;
  stripes(2, 0.0, 0.00001, &two, &two_views);
  EXPECT_EQ(viewAgreement(two, two_views).evaluated, 0u);
  EXPECT_THROW(viewAgreement(two, {0}), std::invalid_argument);
}

TEST(TurntableObjectSize, ACylinder) {
  std::vector<ScanPoint> points;
  for (int i = 0; i < 20000; ++i) {
    ScanPoint p;
    const double a = 2 * kPi * i / 997.0;
    p.x = static_cast<float>(0.01 + 0.04 * std::cos(a));  // off the axis: widths do not care
    p.y = static_cast<float>(0.04 * std::sin(a));
    p.z = static_cast<float>(0.1 * i / 19999.0);
    points.push_back(p);
  }
  // A handle: a bar 30 mm beyond the cylinder on one side, from 40 to 60 mm up.
  for (int i = 0; i < 2000; ++i) {
    ScanPoint p;
    p.x = static_cast<float>(0.01 + 0.04 + 0.03 * (i % 100) / 99.0);
    p.z = static_cast<float>(0.04 + 0.02 * (i / 100) / 19.0);
    points.push_back(p);
  }
  const TurntableObjectSize size = turntableObjectSize(points);
  EXPECT_NEAR(size.height_m, 0.1, 0.0002);
  // Handle in: from the cylinder's far side (-40 mm from its centre) to the bar's end (+70 mm);
  // the 99.5th percentile of the slice's points lies a little short of the end.
  EXPECT_NEAR(size.max_width_m, 0.11, 0.001);
  EXPECT_GT(size.max_width_at_m, 0.04);
  EXPECT_LT(size.max_width_at_m, 0.06);
  EXPECT_NEAR(size.body_width_m, 0.08, 0.0003);
}

// A camera-frame point of the view at angle 0 from a turntable-frame point.
ScanPoint cameraPoint(const TurntableAxis& axis, const Point3& q) {
  const Point3 p = turntableTCamera(axis, 0.0).inverse() * q;
  ScanPoint s;
  s.x = static_cast<float>(p.x()), s.y = static_cast<float>(p.y()), s.z = static_cast<float>(p.z());
  return s;
}

TEST(TurntableTop, TheDensestLayerNearTheAxisPointIsTheTop) {
  const TurntableAxis axis = uprightAxis();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> across(-0.07, 0.07), up(0.008, 0.1);
  std::normal_distribution<double> noise(0.0, 0.0003);
  TurntableView view;
  // 600 points of a top 5 mm below the axis point, 400 of an object standing on it, 300 of a
  // wall 300 mm out (outside the radius searched).
  for (int i = 0; i < 600; ++i) {
    view.points.push_back(cameraPoint(axis, Point3(across(rng), across(rng), -0.005 + noise(rng))));
  }
  for (int i = 0; i < 400; ++i) {
    view.points.push_back(cameraPoint(axis, Point3(0.03, across(rng) / 3, up(rng))));
  }
  for (int i = 0; i < 300; ++i) {
    view.points.push_back(cameraPoint(axis, Point3(0.3, across(rng), 0.01 + noise(rng))));
  }
  const std::optional<double> top = laserTopHeight(axis, {view}, 0.15);
  ASSERT_TRUE(top.has_value());
  EXPECT_NEAR(*top, -0.005, 0.0001);
  // Too few points in the layer: not seen.
  EXPECT_FALSE(laserTopHeight(axis, {view}, 0.15, 0.02, 1000).has_value());
  EXPECT_FALSE(laserTopHeight(axis, {}, 0.15).has_value());

  // The axis point (10, 20, 400) mm, 20 mm up along the axis (camera -y) from the camera centre:
  // onto a top 5 mm lower it moves along its ray by the scale 1 + 5 / 20 = 1.25.
  const TurntableAxis moved = axisOntoTop(axis, -0.005);
  EXPECT_LT((moved.point_m - Point3(0.0125, 0.025, 0.5)).norm(), 1e-12);
  EXPECT_LT((moved.direction - axis.direction).norm(), 1e-15);
  // The top's points now lie at height 0.
  EXPECT_NEAR((turntableTCamera(moved, 0.0) * (axis.point_m - 0.005 * axis.direction)).z(), 0.0,
              1e-12);
  TurntableAxis across_ray = axis;
  across_ray.point_m = Point3(0.0, 0.0, 0.4);  // the camera ray runs across the axis
  EXPECT_THROW(axisOntoTop(across_ray, -0.005), std::invalid_argument);
}

// Photos of a checkered top rendered through a plain pinhole: mapped through the top with the
// right sign they agree, with the wrong one they do not.
TEST(TurntableTop, TheTexturedTopChecksTheSign) {
  Intrinsics k;
  k.width = 320;
  k.height = 240;
  k.fx = k.fy = 300;
  k.cx = 159.5;
  k.cy = 119.5;
  const CameraModel camera(k);
  // Looking down at a top 400 mm away, the axis tilted 30 degrees towards the camera.
  TurntableAxis axis;
  axis.direction = Vector3(0, -std::cos(kPi / 6), -std::sin(kPi / 6));
  axis.point_m = Point3(0.01, 0.02, 0.4);
  axis.camera_R_turntable.col(2) = axis.direction;
  axis.camera_R_turntable.col(0) = Vector3::UnitX();
  axis.camera_R_turntable.col(1) = axis.direction.cross(Vector3::UnitX());
  const Plane top = Plane::throughPoint(axis.direction, axis.point_m);
  auto render = [&](double angle) {
    cv::Mat grey(k.height, k.width, CV_8UC1, cv::Scalar(0));
    const Rigid3 t_T_c = turntableTCamera(axis, angle);
    for (int v = 0; v < k.height; ++v) {
      for (int u = 0; u < k.width; ++u) {
        const Ray ray = camera.pixelToRay(Pixel(u, v));
        const std::optional<double> t = intersect(ray, top);
        if (!t) continue;
        const Point3 q = t_T_c * ray.at(*t);
        // 25 mm squares, and a ramp so that the pattern has no symmetry a wrong turn could hit.
        const bool dark = (static_cast<int>(std::floor(q.x() / 0.025)) +
                           static_cast<int>(std::floor(q.y() / 0.025))) % 2;
        grey.at<uchar>(v, u) = static_cast<uchar>((dark ? 40 : 200) + 200 * (q.x() + 0.15) / 6);
      }
    }
    return grey;
  };
  const cv::Mat a = render(0.0), b = render(-0.1);
  const TextureAgreement right = topTextureAgreement(camera, axis, 0.0, a, 0.0, b, -0.1, 1.0,
                                                     0.02, 0.15);
  const TextureAgreement wrong = topTextureAgreement(camera, axis, 0.0, a, 0.0, b, -0.1, -1.0,
                                                     0.02, 0.15);
  std::printf("[ figures  ] rendered top: correlation %.3f with the right sign, %.3f with the "
              "wrong one, over %zu pixels\n", right.ncc, wrong.ncc, right.pixels);
  EXPECT_GT(right.pixels, 5000u);
  // Measured 0.966: the squares' edges fall between the pixels differently in the two renders.
  EXPECT_GT(right.ncc, 0.93);
  EXPECT_LT(wrong.ncc, 0.6);
  EXPECT_THROW(topTextureAgreement(camera, axis, 0.0, a, 0.0, cv::Mat(10, 10, CV_8UC1), 0.0, 1.0,
                                   0.02, 0.15),
               std::invalid_argument);
}

// A surface of revolution seen as 72 meridians, 5 degrees apart, with 0.03 mm of radial noise:
// the plain plane through the neighbouring meridians lies inside the curved surface, the
// unrolled surface with the profile's curvature does not.
TEST(TurntableAgreement, UnrolledAboutTheAxisTheCurvatureBiasGoes) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.00003);
  std::vector<ScanPoint> points;
  std::vector<int> views;
  for (int v = 0; v < 72; ++v) {
    const double phi = 2 * kPi * v / 72;
    for (double z = 0.01; z <= 0.1; z += 0.0003) {
      const double r = 0.045 + 0.01 * std::sin(z / 0.02) + noise(rng);
      ScanPoint p;
      p.x = static_cast<float>(r * std::cos(phi));
      p.y = static_cast<float>(r * std::sin(phi));
      p.z = static_cast<float>(z);
      points.push_back(p);
      views.push_back(v);
    }
  }
  ViewAgreementOptions plain;
  plain.radius_m = 0.008;
  ViewAgreementOptions unrolled = plain;
  unrolled.unroll_about_axis = true;
  ViewAgreementOptions curved = unrolled;
  curved.fit_profile_curvature = true;
  const ViewAgreement a = viewAgreement(points, views, plain);
  const ViewAgreement b = viewAgreement(points, views, unrolled);
  const ViewAgreement c = viewAgreement(points, views, curved);
  std::printf("[ figures  ] surface of revolution, median plain %.4f unrolled %.4f with the "
              "profile %.4f mm\n", a.median_m * 1e3, b.median_m * 1e3, c.median_m * 1e3);
  // Neighbours 5 degrees either side at r = 35..55 mm lie s = 3..4.8 mm away: the plane through
  // them passes s^2 / 2r = 0.13..0.21 mm inside; the profile's own curvature adds to it.
  EXPECT_GT(a.median_m, 0.00012);
  // Unrolled the meridians lie flat across, but the plane still cuts the profile's curve.
  EXPECT_LT(b.median_m, a.median_m);
  // With the profile's curvature: the noise alone, 0.674 sigma = 0.020 mm, and a little more
  // from the fit's own noise.
  EXPECT_NEAR(c.median_m, 0.0000202, 0.000004);
  EXPECT_GT(c.evaluated, points.size() * 9 / 10);
  curved.unroll_about_axis = false;
  EXPECT_THROW(viewAgreement(points, views, curved), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
