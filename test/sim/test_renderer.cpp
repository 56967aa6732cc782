// Tests of the simulator's renderer and sensor model against the analytic geometry and physics
// they are meant to reproduce (docs/design.md, "The simulator", "Geometry", "Frames").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/camera_model.h"
#include "scanner/core/geometry.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

constexpr int kGreen = 1;  // channel index in the renderer's R, G, B electrons

// The sub-pixel ridge of one image row of a laser-only electrons image.
struct RowRidge {
  double centroid = 0.0;      // what the acceptance test asserts on, see measureRidge
  double log_parabola = 0.0;  // printed for comparison only
};

// The stripe's ridge along image row v of `laser` (CV_32FC3, laser light only), in channel c.
//
// The estimator is the centroid over the stripe's whole support in the row. The renderer's laser
// part is exactly zero beyond 6 sigma of the sheet and there is no background in it, so there is
// no window to truncate and nothing to subtract. For any profile that is symmetric about the true
// centre, the centroid of its integer-spaced samples is off by terms of order exp(-2 pi^2
// sigma_px^2) (Poisson summation), below 1e-10 px for the 1.2 to 2.1 px sigma along the rows of
// these stripes; and because the centroid is linear in the samples, this holds for the
// pixel-integrated (here 3 x 3 supersampled) profile too. The 3-point log-parabola is exact only
// for point samples of a pure Gaussian; on a pixel-integrated profile it has a bias that varies
// with the sub-pixel phase, so it is only printed.
//
// nullopt when the row holds no laser light or the stripe touches the image border.
std::optional<RowRidge> measureRidge(const cv::Mat& laser, int v, int c) {
  const cv::Vec3f* row = laser.ptr<cv::Vec3f>(v);
  int peak = 0;
  for (int u = 1; u < laser.cols; ++u) {
    if (row[u][c] > row[peak][c]) peak = u;
  }
  if (row[peak][c] <= 0.0f) return std::nullopt;
  int lo = peak, hi = peak;
  while (lo > 0 && row[lo - 1][c] > 0.0f) --lo;
  while (hi < laser.cols - 1 && row[hi + 1][c] > 0.0f) ++hi;
  if (lo == 0 || hi == laser.cols - 1 || peak == lo || peak == hi) return std::nullopt;
  double sum = 0.0, moment = 0.0;
  for (int u = lo; u <= hi; ++u) {
    sum += row[u][c];
    moment += static_cast<double>(u) * row[u][c];
  }
  RowRidge r;
  r.centroid = moment / sum;
  const double a = std::log(row[peak - 1][c]), b = std::log(row[peak][c]);
  const double e = std::log(row[peak + 1][c]);
  r.log_parabola = peak + 0.5 * (a - e) / (a - 2.0 * b + e);
  return r;
}

// The line where two planes meet: origin + lambda * direction (unit).
struct Line3 {
  Point3 origin;
  Vector3 direction;
};

Line3 intersectPlanes(const Plane& a, const Plane& b) {
  Line3 line;
  line.direction = a.normal.cross(b.normal).normalized();
  Eigen::Matrix3d m;
  m.row(0) = a.normal.transpose();
  m.row(1) = b.normal.transpose();
  m.row(2) = line.direction.transpose();
  line.origin = m.colPivHouseholderQr().solve(Vector3(-a.d, -b.d, 0.0));
  return line;
}

// The line parameter at which the projection of line.origin + lambda line.direction lies on image
// row v, by bracketing and bisection; nullopt when no projected point within +-range_m does.
std::optional<double> lambdaOnRow(const CameraModel& camera, const Line3& line, double v,
                                  double range_m = 3.0) {
  auto rowOffset = [&](double lambda) -> std::optional<double> {
    const auto px = camera.project(line.origin + lambda * line.direction);
    if (!px) return std::nullopt;
    return px->y() - v;
  };
  constexpr double kStepM = 0.01;
  std::optional<double> prev_lambda, prev_f;
  for (double lambda = -range_m; lambda <= range_m; lambda += kStepM) {
    const auto f = rowOffset(lambda);
    if (f && prev_f && (*f > 0.0) != (*prev_f > 0.0)) {
      double lo = *prev_lambda, hi = lambda, f_lo = *prev_f;
      for (int i = 0; i < 200 && hi - lo > 1e-14; ++i) {
        const double mid = 0.5 * (lo + hi);
        const auto f_mid = rowOffset(mid);
        if (!f_mid) return std::nullopt;
        if ((*f_mid > 0.0) == (f_lo > 0.0)) {
          lo = mid;
          f_lo = *f_mid;
        } else {
          hi = mid;
        }
      }
      return 0.5 * (lo + hi);
    }
    prev_lambda = lambda;
    prev_f = f;
  }
  return std::nullopt;
}

// Where a point lies in a laser's fan: |across| / ahead, which is at most tan(fan / 2) inside it.
double fanRatio(const SimLaser& laser, const Point3& p) {
  const Vector3 along = laser.laser.plane.normal.cross(laser.central_direction).normalized();
  const Vector3 v = p - laser.origin_camera;
  const double ahead = v.dot(laser.central_direction);
  return ahead > 0.0 ? std::abs(v.dot(along)) / ahead : std::numeric_limits<double>::infinity();
}

// True when the segment from a to b meets the box (centre c, half sizes `half`, axes aligned with
// the frame a and b are given in).
bool segmentMeetsAlignedBox(const Point3& a, const Point3& b, const Point3& c,
                            const Vector3& half) {
  const Vector3 d = b - a;
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (std::abs(a[i] - c[i]) > half[i]) return false;
      continue;
    }
    double ta = (c[i] - half[i] - a[i]) / d[i], tb = (c[i] + half[i] - a[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

// Sum of channel c over columns u - half_width .. u + half_width of row v.
double rowSum(const cv::Mat& image, int v, int u, int half_width, int c) {
  double sum = 0.0;
  for (int x = std::max(0, u - half_width); x <= std::min(image.cols - 1, u + half_width); ++x) {
    sum += image.at<cv::Vec3f>(v, x)[c];
  }
  return sum;
}

double maxAbs(const cv::Mat& m) {
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(m.reshape(1), &lo, &hi);
  return std::max(std::abs(lo), std::abs(hi));
}

// Beta of the Lambert-Beer law at a laser's wavelength: the channels weighted by its response.
double laserBeta(const Medium& medium, const SimLaser& laser) {
  return medium.attenuation_per_m.dot(laser.channel_response) / laser.channel_response.sum();
}

class RendererTest : public ::testing::Test {
 protected:
  // A joint angle away from zero, so that scanner_base and the rotor differ.
  static constexpr double kJointAngleRad = 0.3;

  void SetUp() override {
    rig_ = loadRig(SCANNER_SOURCE_DIR "/config/sim_rig.yaml");
    scene_.medium = Medium();  // water with the default attenuation, no backscatter
    scene_.ambient = Rgb::Zero();
  }

  // Keeps the central width x height pixels of the sensor: the same optics, fewer rays.
  void cropCamera(int width, int height) {
    rig_.camera.cx -= 0.5 * (rig_.camera.width - width);
    rig_.camera.cy -= 0.5 * (rig_.camera.height - height);
    rig_.camera.width = width;
    rig_.camera.height = height;
  }

  // The whole field of view at 1 / factor of the resolution (bigger pixels).
  void coarsenCamera(int factor) {
    Intrinsics& c = rig_.camera;
    c.width /= factor;
    c.height /= factor;
    c.fx /= factor;
    c.fy /= factor;
    c.cx = 0.5 * (c.width - 1);
    c.cy = 0.5 * (c.height - 1);
    rig_.sensor.pixel_pitch_m *= factor;
  }

  // scanner_base_T_camera_optical at kJointAngleRad, as the renderer defines it, to place the
  // scene's objects before a renderer exists.
  Rigid3 baseTCamera() const { return rotationAboutZ(kJointAngleRad) * rig_.rotor_T_camera; }

  // A plane through point_camera with normal normal_camera (both in camera_optical).
  SceneObject wall(const Point3& point_camera, const Vector3& normal_camera,
                   const Rgb& albedo = Rgb::Constant(0.5)) const {
    SceneObject o;
    o.type = SceneObject::Type::kPlane;
    o.label = "wall";
    o.center = baseTCamera() * point_camera;
    o.normal = baseTCamera().linear() * normal_camera.normalized();
    o.albedo = albedo;
    return o;
  }

  // A box with its edges along the camera_optical axes.
  SceneObject alignedBox(const Point3& center_camera, const Vector3& size,
                         const Rgb& albedo = Rgb::Constant(0.5)) const {
    SceneObject o;
    o.type = SceneObject::Type::kBox;
    o.label = "box";
    o.center = baseTCamera() * center_camera;
    o.size = size;
    o.rotation = baseTCamera().linear();
    o.albedo = albedo;
    return o;
  }

  // The scene plane of a renderer's object in camera_optical, as the renderer's frames put it.
  static Plane planeInCamera(const Renderer& renderer, int object) {
    const SceneObject& o = renderer.scene().objects.at(object);
    const Plane base = Plane::throughPoint(o.normal, o.center);
    return base.transformed(renderer.baseTCamera(kJointAngleRad).inverse());
  }

  FrameSpec laserFrame(int laser_id, double power_percent = 100.0) const {
    FrameSpec f;
    f.joint_angle_rad = kJointAngleRad;
    f.lasers_on = {laser_id};
    f.power_percent = {power_percent};
    return f;
  }

  const SimLaser& laser(int id) const {
    for (const SimLaser& l : rig_.lasers) {
      if (l.laser.id == id) return l;
    }
    throw std::out_of_range("no laser " + std::to_string(id));
  }

  struct RidgeStats {
    int rows = 0;
    double rms = 0.0, max_abs = 0.0;
    double parabola_rms = 0.0, parabola_max_abs = 0.0;
  };

  // Renders laser `laser_id` on scene object 0 (a plane) and compares the ridge of every 10th row
  // that crosses the stripe well inside the image and the fan with the analytic column.
  RidgeStats ridgeErrors(int laser_id) const {
    const Renderer renderer(scene_, rig_);
    cv::Mat laser_e;
    renderer.renderElectrons(laserFrame(laser_id), &laser_e);
    const CameraModel& camera = renderer.camera();
    const SimLaser& sim_laser = laser(laser_id);
    const Line3 line = intersectPlanes(sim_laser.laser.plane, planeInCamera(renderer, 0));
    const double tan_half_fan = std::tan(0.5 * sim_laser.fan_angle_rad);
    const int width = rig_.camera.width, height = rig_.camera.height;
    RidgeStats s;
    double sum2 = 0.0, parabola_sum2 = 0.0;
    for (int v = 10; v < height - 10; v += 10) {
      const auto lambda = lambdaOnRow(camera, line, v);
      if (!lambda) continue;
      const Point3 p = line.origin + *lambda * line.direction;
      const Pixel px = *camera.project(p);
      EXPECT_NEAR(px.y(), v, 1e-9);
      const double u_true = px.x();
      if (u_true < 15 || u_true > width - 16 || fanRatio(sim_laser, p) > 0.95 * tan_half_fan) {
        continue;
      }
      const auto ridge = measureRidge(laser_e, v, kGreen);
      if (!ridge) {
        ADD_FAILURE() << "no stripe on row " << v << " where the model puts it at u = " << u_true;
        continue;
      }
      const double error = ridge->centroid - u_true;
      const double parabola_error = ridge->log_parabola - u_true;
      ++s.rows;
      sum2 += error * error;
      parabola_sum2 += parabola_error * parabola_error;
      s.max_abs = std::max(s.max_abs, std::abs(error));
      s.parabola_max_abs = std::max(s.parabola_max_abs, std::abs(parabola_error));
    }
    if (s.rows > 0) {
      s.rms = std::sqrt(sum2 / s.rows);
      s.parabola_rms = std::sqrt(parabola_sum2 / s.rows);
    }
    return s;
  }

  static void printRidge(const char* what, const RidgeStats& s) {
    std::printf("[ ridge    ] %s: %d rows, centroid error RMS %.5f px, max %.5f px "
                "(3-point log-parabola: RMS %.5f px, max %.5f px)\n",
                what, s.rows, s.rms, s.max_abs, s.parabola_rms, s.parabola_max_abs);
  }

  RigConfig rig_;
  Scene scene_;
};

// --- The acceptance test: the stripe's ridge lies where the analytic model puts it ---------------
//
// The ridge is measured along image rows (the stripe crosses them at about 45 degrees); the
// analytic column of a row is that of the point of the sheet-wall line that projects onto the row,
// through the flat port (the default rig).
//
// What is left is physical, not sampling: across the stripe the irradiance also falls with
// 1 / r_projector, cos(incidence) and the optics' cos^4, and perspective stretches one flank, so
// the light's centroid sits a few thousandths of a pixel off the sheet's centre line (about
// 0.001 px on the facing wall, 0.005 px on the tilted one, where the numerical integral of the
// continuous model along the row gives the same to 1e-4 px).

TEST_F(RendererTest, RidgeOnFrontoParallelWallMatchesAnalyticLine) {
  ASSERT_TRUE(rig_.port.has_value());
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1))};
  // Both lasers: a stripe is blind to an offset along itself, so each checks the other's.
  for (int id : {0, 1}) {
    const RidgeStats s = ridgeErrors(id);
    printRidge(("fronto-parallel wall at 2 m, laser " + std::to_string(id)).c_str(), s);
    EXPECT_GE(s.rows, 80) << "laser " << id;
    EXPECT_LE(s.max_abs, 0.02) << "laser " << id;
  }
}

TEST_F(RendererTest, RidgeOnTiltedWallMatchesAnalyticLine) {
  ASSERT_TRUE(rig_.port.has_value());
  // Turned 35 degrees about the camera's vertical axis and 20 about its horizontal one.
  const Vector3 normal = Eigen::AngleAxisd(degToRad(20), Vector3::UnitX()) *
                         (Eigen::AngleAxisd(degToRad(35), Vector3::UnitY()) * Vector3(0, 0, -1));
  scene_.objects = {wall(Point3(0.05, -0.03, 1.7), normal)};
  for (int id : {0, 1}) {
    const RidgeStats s = ridgeErrors(id);
    printRidge(("tilted wall at 1.7 m, laser " + std::to_string(id)).c_str(), s);
    EXPECT_GE(s.rows, 60) << "laser " << id;
    EXPECT_LE(s.max_abs, 0.02) << "laser " << id;
  }
}

// --- Physics -------------------------------------------------------------------------------------

TEST_F(RendererTest, LambertBeerAttenuatesLaserOnBothPathsAtItsWavelength) {
  cropCamera(640, 400);
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1))};
  const Medium clear = scene_.medium;
  const Renderer clear_renderer(scene_, rig_);
  scene_.medium.attenuation_per_m = Rgb(0.9, 0.3, 0.2);
  const Medium murky = scene_.medium;
  const Renderer murky_renderer(scene_, rig_);

  cv::Mat clear_laser, murky_laser;
  clear_renderer.renderElectrons(laserFrame(0), &clear_laser);
  murky_renderer.renderElectrons(laserFrame(0), &murky_laser);
  const SimLaser& l = laser(0);
  const double delta_beta = laserBeta(murky, l) - laserBeta(clear, l);
  const Plane wall_plane = planeInCamera(clear_renderer, 0);
  int checked = 0;
  for (int v = 20; v < rig_.camera.height - 20; v += 20) {
    const cv::Vec3f* row = clear_laser.ptr<cv::Vec3f>(v);
    int u = 0;
    for (int x = 1; x < clear_laser.cols; ++x) {
      if (row[x][kGreen] > row[u][kGreen]) u = x;
    }
    if (row[u][kGreen] <= 0.0f) continue;
    const Ray ray = clear_renderer.camera().pixelToRay(Pixel(u, v));
    const double r_c = *intersect(ray, wall_plane);
    const double r_p = (ray.at(r_c) - l.origin_camera).norm();
    const double expected = std::exp(-delta_beta * (r_p + r_c));
    // Every channel sees the laser's one wavelength, so all scale alike (the red channel's own
    // beta of 0.9 / m would give a far smaller ratio).
    for (int c = 0; c < 3; ++c) {
      const double ratio = murky_laser.at<cv::Vec3f>(v, u)[c] / clear_laser.at<cv::Vec3f>(v, u)[c];
      EXPECT_NEAR(ratio / expected, 1.0, 1e-3) << "row " << v << " channel " << c;
    }
    ++checked;
  }
  EXPECT_GE(checked, 10);
}

TEST_F(RendererTest, LaserLightIsProportionalToPower) {
  cropCamera(640, 400);
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1))};
  const Renderer renderer(scene_, rig_);
  cv::Mat half, full, unspecified, off;
  renderer.renderElectrons(laserFrame(0, 50.0), &half);
  renderer.renderElectrons(laserFrame(0, 100.0), &full);
  FrameSpec spec = laserFrame(0);
  spec.power_percent.clear();  // empty: 100 %
  renderer.renderElectrons(spec, &unspecified);
  renderer.renderElectrons(laserFrame(0, 0.0), &off);
  const double peak = maxAbs(full);
  ASSERT_GT(peak, 100.0);
  EXPECT_LE(maxAbs(full - 2.0 * half), 1e-5 * peak);
  EXPECT_EQ(maxAbs(full - unspecified), 0.0);
  EXPECT_EQ(maxAbs(off), 0.0);
}

TEST_F(RendererTest, OccluderShadowsTheStripeBehindItAndIsLitItself) {
  cropCamera(800, 500);
  const SimLaser& l = laser(0);
  const Point3 box_center = l.origin_camera + 1.6 * l.central_direction;
  const Vector3 box_size(0.06, 0.06, 0.04);
  const Vector3 half = 0.5 * box_size;
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1))};
  const Renderer free_renderer(scene_, rig_);
  scene_.objects.push_back(alignedBox(box_center, box_size));
  const Renderer boxed_renderer(scene_, rig_);
  cv::Mat free_laser, boxed_laser;
  free_renderer.renderElectrons(laserFrame(0), &free_laser);
  boxed_renderer.renderElectrons(laserFrame(0), &boxed_laser);
  const CameraModel& camera = boxed_renderer.camera();
  const double tan_half_fan = std::tan(0.5 * l.fan_angle_rad);
  auto pixelOf = [&](const Point3& p) -> std::optional<cv::Point> {
    const auto px = camera.project(p);
    if (!px || px->x() < 8 || px->y() < 8 || px->x() > rig_.camera.width - 9 ||
        px->y() > rig_.camera.height - 9) {
      return std::nullopt;
    }
    return cv::Point(static_cast<int>(std::lround(px->x())),
                     static_cast<int>(std::lround(px->y())));
  };

  // Walk along the stripe on the wall; classify each point by whether the box stands between it
  // and the projector, keeping points whose neighbours 1 cm away agree and that the camera sees.
  const Line3 stripe = intersectPlanes(l.laser.plane, planeInCamera(boxed_renderer, 0));
  int shadowed = 0, lit = 0;
  std::vector<double> lit_sums;
  for (double lambda = -0.6; lambda <= 0.6; lambda += 0.002) {
    const Point3 p = stripe.origin + lambda * stripe.direction;
    const auto px = pixelOf(p);
    if (!px || fanRatio(l, p) > 0.95 * tan_half_fan) continue;
    int in_shadow = 0, hidden = 0;
    for (double offset : {-0.01, 0.0, 0.01}) {
      const Point3 q = p + offset * stripe.direction;
      in_shadow += segmentMeetsAlignedBox(q, l.origin_camera, box_center, half);
      hidden += segmentMeetsAlignedBox(q, Point3::Zero(), box_center, 1.2 * half);
    }
    if (hidden > 0 || (in_shadow != 0 && in_shadow != 3)) continue;
    const double free_sum = rowSum(free_laser, px->y, px->x, 5, kGreen);
    const double boxed_sum = rowSum(boxed_laser, px->y, px->x, 5, kGreen);
    ASSERT_GT(free_sum, 0.0) << "no stripe at " << px->x << ", " << px->y;
    if (in_shadow == 3) {
      EXPECT_EQ(boxed_sum, 0.0) << "light in the shadow at " << px->x << ", " << px->y;
      ++shadowed;
    } else {
      EXPECT_NEAR(boxed_sum, free_sum, 1e-6 * free_sum) << "at " << px->x << ", " << px->y;
      lit_sums.push_back(free_sum);
      ++lit;
    }
  }
  EXPECT_GE(shadowed, 20);
  EXPECT_GE(lit, 20);

  // The sheet on the box's face towards the camera and projector: closer to the projector than
  // the wall, so brighter than any of the wall's stripe.
  const Plane face = Plane::throughPoint(Vector3(0, 0, -1), box_center - Vector3(0, 0, half.z()));
  const Line3 on_face = intersectPlanes(l.laser.plane, face);
  int face_points = 0;
  const double brightest_wall = *std::max_element(lit_sums.begin(), lit_sums.end());
  for (double lambda = -0.1; lambda <= 0.1; lambda += 0.002) {
    const Point3 p = on_face.origin + lambda * on_face.direction;
    const Vector3 local = p - box_center;
    if (std::abs(local.x()) > 0.8 * half.x() || std::abs(local.y()) > 0.8 * half.y()) continue;
    const auto px = pixelOf(p);
    ASSERT_TRUE(px.has_value());
    EXPECT_GT(rowSum(boxed_laser, px->y, px->x, 5, kGreen), brightest_wall)
        << "box face at " << px->x << ", " << px->y;
    ++face_points;
  }
  EXPECT_GE(face_points, 10);
}

TEST_F(RendererTest, WithoutLasersOnlyAmbientLightScaledByAlbedo) {
  cropCamera(320, 200);
  scene_.ambient = Rgb(0.02, 0.03, 0.04);
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1), Rgb(0.2, 0.4, 0.6))};
  const Renderer dim_renderer(scene_, rig_);
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1), Rgb(0.4, 0.4, 0.3))};
  const Renderer other_renderer(scene_, rig_);

  FrameSpec dark;
  dark.joint_angle_rad = kJointAngleRad;
  cv::Mat dim_laser, other_laser;
  const cv::Mat dim = dim_renderer.renderElectrons(dark, &dim_laser);
  const cv::Mat other = other_renderer.renderElectrons(dark, &other_laser);
  EXPECT_EQ(maxAbs(dim_laser), 0.0);
  EXPECT_EQ(maxAbs(other_laser), 0.0);
  std::vector<cv::Mat> dim_c, other_c;
  cv::split(dim, dim_c);
  cv::split(other, other_c);
  const Rgb expected_ratio(2.0, 1.0, 0.5);  // albedo of `other` over that of `dim`, per channel
  for (int c = 0; c < 3; ++c) {
    double lo = 0.0;
    cv::minMaxLoc(dim_c[c], &lo);
    ASSERT_GT(lo, 1.0) << "channel " << c;
    EXPECT_LE(maxAbs(other_c[c] - expected_ratio[c] * dim_c[c]), 1e-5 * maxAbs(other_c[c]))
        << "channel " << c;
  }

  // With a laser on, the total is that same ambient image plus the laser part.
  cv::Mat laser_e;
  const cv::Mat lit = dim_renderer.renderElectrons(laserFrame(0), &laser_e);
  ASSERT_GT(maxAbs(laser_e), 100.0);
  EXPECT_LE(maxAbs(lit - laser_e - dim), 1e-4 * maxAbs(dim));
}

// The renderer hands a frame's memory out again once its user has let the frame go (no fresh
// pages a frame): a frame still held is never written into, and a frame rendered into memory
// used before is the whole frame, as rendered into fresh memory.
TEST_F(RendererTest, FramesStillHeldAreNeverReusedAndReusedMemoryHoldsTheWholeFrame) {
  coarsenCamera(6);
  scene_.objects = {wall(Point3(0, 0, 2.0), Vector3(0, 0, -1))};
  const Renderer renderer(scene_, rig_);
  FrameSpec dark;
  dark.joint_angle_rad = kJointAngleRad;
  cv::Mat lit = renderer.renderElectrons(laserFrame(0));
  const cv::Mat lit_copy = lit.clone();
  const cv::Mat unlit = renderer.renderElectrons(dark);
  ASSERT_GT(maxAbs(lit - unlit), 100.0);
  EXPECT_EQ(maxAbs(lit - lit_copy), 0.0);  // still held, so untouched
  const uchar* memory = lit.data;
  lit.release();
  const cv::Mat again = renderer.renderElectrons(dark);
  EXPECT_EQ(again.data, memory) << "the memory let go was not used again";
  EXPECT_EQ(maxAbs(again - unlit), 0.0);  // every pixel rendered: none of the lit frame is left
  // The sensor's images alike.
  cv::Mat image = renderer.applySensor(lit_copy, PixelFormat::kBgr8, 3, true);
  const cv::Mat image_copy = image.clone();
  const cv::Mat other = renderer.applySensor(unlit, PixelFormat::kBgr8, 3, true);
  EXPECT_EQ(cv::norm(image, image_copy, cv::NORM_INF), 0.0);
  const uchar* image_memory = image.data;
  image.release();
  const cv::Mat image_again = renderer.applySensor(lit_copy, PixelFormat::kBgr8, 3, true);
  EXPECT_EQ(image_again.data, image_memory);
  EXPECT_EQ(cv::norm(image_again, image_copy, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(other, image_copy, cv::NORM_INF), 0.0);
}

TEST_F(RendererTest, BackscatterLightsRaysThatCrossTheSheetInsideTheFan) {
  coarsenCamera(6);  // 320 x 200 over the whole view
  const SimLaser& l = laser(0);
  const double tan_half_fan = std::tan(0.5 * l.fan_angle_rad);
  // What the pixel's centre ray does: where (ray parameter) it crosses the sheet plane, whether
  // that lies inside the fan (nullopt when too near the fan's edge or the camera to be sure).
  struct Crossing {
    double t = 0.0;
    bool in_fan = false;
  };
  auto crossing = [&](const Ray& ray) -> std::optional<Crossing> {
    const auto t = intersect(ray, l.laser.plane);
    if (!t) return Crossing{};
    // Too near the port, or so far that exp(-beta r) would underflow a float.
    if (*t < 0.05 || *t > 20.0) return std::nullopt;
    const double ratio = fanRatio(l, ray.at(*t));
    if (std::abs(ratio / tan_half_fan - 1.0) < 0.02) return std::nullopt;
    return Crossing{*t, ratio < tan_half_fan};
  };

  // Empty water: light exactly where the ray crosses the sheet inside the fan.
  scene_.medium.backscatter = 0.02;
  const Medium clear = scene_.medium;
  const Renderer renderer(scene_, rig_);
  scene_.medium.backscatter = 0.04;
  const Renderer double_renderer(scene_, rig_);
  scene_.medium.backscatter = 0.02;
  scene_.medium.attenuation_per_m = Rgb(0.9, 0.3, 0.2);
  const Medium murky = scene_.medium;
  const Renderer murky_renderer(scene_, rig_);
  scene_.medium.backscatter = 0.0;
  const Renderer none_renderer(scene_, rig_);

  cv::Mat laser_e, double_e, murky_e, none_e;
  renderer.renderElectrons(laserFrame(0), &laser_e);
  double_renderer.renderElectrons(laserFrame(0), &double_e);
  murky_renderer.renderElectrons(laserFrame(0), &murky_e);
  none_renderer.renderElectrons(laserFrame(0), &none_e);
  EXPECT_EQ(maxAbs(none_e), 0.0);
  const double peak = maxAbs(laser_e);
  ASSERT_GT(peak, 0.0);
  EXPECT_LE(maxAbs(double_e - 2.0 * laser_e), 1e-5 * peak);

  const double delta_beta = laserBeta(murky, l) - laserBeta(clear, l);
  int inside = 0, outside = 0, mismatches = 0;
  for (int v = 0; v < rig_.camera.height; ++v) {
    for (int u = 0; u < rig_.camera.width; ++u) {
      const Ray ray = renderer.camera().pixelToRay(Pixel(u, v));
      const auto x = crossing(ray);
      if (!x) continue;
      const float g = laser_e.at<cv::Vec3f>(v, u)[kGreen];
      if (x->in_fan != (g > 0.0f)) ++mismatches;
      if (!x->in_fan) {
        ++outside;
        continue;
      }
      ++inside;
      // Attenuated on the way from the projector to the crossing and from there to the camera.
      const double r_p = (ray.at(x->t) - l.origin_camera).norm();
      const double ratio = murky_e.at<cv::Vec3f>(v, u)[kGreen] / g;
      EXPECT_NEAR(ratio / std::exp(-delta_beta * (r_p + x->t)), 1.0, 1e-4) << u << ", " << v;
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GE(inside, 2000);
  EXPECT_GE(outside, 2000);
  std::printf("[ backscat ] empty water: %d pixels cross the fan, %d do not\n", inside, outside);

  // A wall at 1.2 m: only crossings in front of it scatter. Pixels that see the wall near the
  // sheet (the surface stripe) are left out.
  scene_.medium = clear;
  scene_.objects = {wall(Point3(0, 0, 1.2), Vector3(0, 0, -1))};
  const Renderer wall_renderer(scene_, rig_);
  cv::Mat wall_e;
  wall_renderer.renderElectrons(laserFrame(0), &wall_e);
  const Plane wall_plane = planeInCamera(wall_renderer, 0);
  int in_front = 0, behind = 0;
  mismatches = 0;
  for (int v = 0; v < rig_.camera.height; ++v) {
    for (int u = 0; u < rig_.camera.width; ++u) {
      const Ray ray = wall_renderer.camera().pixelToRay(Pixel(u, v));
      const auto x = crossing(ray);
      const auto t_wall = intersect(ray, wall_plane);
      if (!x || !t_wall || !x->in_fan) continue;
      if (std::abs(l.laser.plane.signedDistance(ray.at(*t_wall))) < 20 * l.sheet_sigma_m) continue;
      const bool before_wall = x->t < *t_wall;
      (before_wall ? in_front : behind) += 1;
      if (before_wall != (wall_e.at<cv::Vec3f>(v, u)[kGreen] > 0.0f)) ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GE(in_front, 500);
  EXPECT_GE(behind, 500);
}

// --- The sensor ----------------------------------------------------------------------------------

class RendererSensorTest : public RendererTest {
 protected:
  void SetUp() override {
    RendererTest::SetUp();
    coarsenCamera(30);  // applySensor does not depend on the camera; keep the renderer cheap
    rig_.sensor.bit_depth = 12;
    rig_.sensor.gain_db = 18.0;
    rig_.sensor.full_well_e = 33000.0;
    rig_.sensor.read_noise_e = 7.0;
  }

  // Digital numbers per electron, from the rig's contract: at 0 dB full well is full scale.
  double dnPerElectron() const {
    return std::pow(10.0, rig_.sensor.gain_db / 20.0) * ((1 << rig_.sensor.bit_depth) - 1) /
           rig_.sensor.full_well_e;
  }

  static cv::Mat flatField(int rows, int cols, const Rgb& electrons) {
    return cv::Mat(rows, cols, CV_32FC3,
                   cv::Scalar(electrons[0], electrons[1], electrons[2]));
  }
};

TEST_F(RendererSensorTest, NoiseFreeIsRoundedElectronsTimesGain) {
  rig_.sensor.gain_db = 6.0;
  const Renderer renderer(scene_, rig_);
  const double k = dnPerElectron();
  const double full = 4095.0;
  cv::Mat e(1, 6, CV_32FC3);
  const std::vector<double> levels = {0.0, 10.3, 123.4, 2000.6, 20000.0, -50.0};
  for (int u = 0; u < 6; ++u) e.at<cv::Vec3f>(0, u) = cv::Vec3f(levels[u], levels[u], levels[u]);
  const cv::Mat mono16 = renderer.applySensor(e, PixelFormat::kMono16, 1, false);
  const cv::Mat mono8 = renderer.applySensor(e, PixelFormat::kMono8, 1, false);
  ASSERT_EQ(mono16.type(), CV_16UC1);
  ASSERT_EQ(mono8.type(), CV_8UC1);
  for (int u = 0; u < 6; ++u) {
    const double dn = std::clamp(std::nearbyint(levels[u] * k), 0.0, full);
    EXPECT_EQ(mono16.at<uint16_t>(0, u), std::nearbyint(dn * 65535.0 / full)) << levels[u];
    EXPECT_EQ(mono8.at<uint8_t>(0, u), std::nearbyint(dn * 255.0 / full)) << levels[u];
  }
  // 20000 e at 6 dB is past full scale.
  EXPECT_EQ(mono16.at<uint16_t>(0, 4), 65535);
  // The same twice.
  EXPECT_EQ(cv::norm(mono16, renderer.applySensor(e, PixelFormat::kMono16, 2, false),
                     cv::NORM_INF), 0.0);
}

TEST_F(RendererSensorTest, FormatsOrderChannelsAndScaleTo16Bits) {
  rig_.sensor.gain_db = 0.0;
  const Renderer renderer(scene_, rig_);
  const double k = dnPerElectron();
  const Rgb rgb(4000.0, 12000.0, 24000.0);
  const cv::Mat e = flatField(4, 4, rgb);
  auto dn = [&](double electrons) { return std::nearbyint(electrons * k); };

  const cv::Mat bgr16 = renderer.applySensor(e, PixelFormat::kBgr16, 1, false);
  const cv::Mat bgr8 = renderer.applySensor(e, PixelFormat::kBgr8, 1, false);
  ASSERT_EQ(bgr16.type(), CV_16UC3);
  ASSERT_EQ(bgr8.type(), CV_8UC3);
  for (int c = 0; c < 3; ++c) {
    // OpenCV order: B, G, R.
    EXPECT_EQ(bgr16.at<cv::Vec3w>(1, 2)[c], std::nearbyint(dn(rgb[2 - c]) * 65535.0 / 4095.0));
    EXPECT_EQ(bgr8.at<cv::Vec3b>(1, 2)[c], std::nearbyint(dn(rgb[2 - c]) * 255.0 / 4095.0));
  }
  const cv::Mat mono16 = renderer.applySensor(e, PixelFormat::kMono16, 1, false);
  const double luma = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
  EXPECT_EQ(mono16.at<uint16_t>(3, 1), std::nearbyint(dn(luma) * 65535.0 / 4095.0));

  // Bayer RGGB: R at even row and even column, B at odd row and odd column, G elsewhere.
  const cv::Mat bayer = renderer.applySensor(e, PixelFormat::kBayerRggb16, 1, false);
  ASSERT_EQ(bayer.type(), CV_16UC1);
  for (int v = 0; v < 4; ++v) {
    for (int u = 0; u < 4; ++u) {
      const int channel = (v % 2 == 0 && u % 2 == 0) ? 0 : (v % 2 == 1 && u % 2 == 1) ? 2 : 1;
      EXPECT_EQ(bayer.at<uint16_t>(v, u), std::nearbyint(dn(rgb[channel]) * 65535.0 / 4095.0))
          << v << ", " << u;
    }
  }
  const cv::Mat bayer8 = renderer.applySensor(e, PixelFormat::kBayerRggb8, 1, false);
  EXPECT_EQ(bayer8.at<uint8_t>(0, 0), std::nearbyint(dn(rgb[0]) * 255.0 / 4095.0));
  EXPECT_EQ(bayer8.at<uint8_t>(1, 1), std::nearbyint(dn(rgb[2]) * 255.0 / 4095.0));

  // The 12-bit extremes fill the 16 bits: full scale is 65535, one count is 16.
  const cv::Mat extremes = renderer.applySensor(flatField(1, 1, Rgb::Constant(33000.0)),
                                                PixelFormat::kMono16, 1, false);
  EXPECT_EQ(extremes.at<uint16_t>(0, 0), 65535);
  const cv::Mat one = renderer.applySensor(flatField(1, 1, Rgb::Constant(1.0 / k)),
                                           PixelFormat::kMono16, 1, false);
  EXPECT_EQ(one.at<uint16_t>(0, 0), 16);
}

TEST_F(RendererSensorTest, EightBitSensorIn16BitFormatScalesBy257) {
  rig_.sensor.bit_depth = 8;
  rig_.sensor.gain_db = 0.0;
  const Renderer renderer(scene_, rig_);
  const double electrons = 100.0 * rig_.sensor.full_well_e / 255.0;  // exactly 100 counts
  const cv::Mat out = renderer.applySensor(flatField(1, 1, Rgb::Constant(electrons)),
                                           PixelFormat::kMono16, 1, false);
  EXPECT_EQ(out.at<uint16_t>(0, 0), 25700);
}

TEST_F(RendererSensorTest, NoiseVarianceIsShotPlusReadNoise) {
  const Renderer renderer(scene_, rig_);
  const double k = dnPerElectron();
  const double out_scale = 65535.0 / 4095.0;
  uint64_t seed = 42;
  for (double electrons : {200.0, 2000.0}) {
    const cv::Mat out = renderer.applySensor(flatField(512, 512, Rgb::Constant(electrons)),
                                             PixelFormat::kMono16, seed++, true);
    double sum = 0.0, sum2 = 0.0;
    for (int v = 0; v < out.rows; ++v) {
      for (int u = 0; u < out.cols; ++u) {
        const double dn = std::nearbyint(out.at<uint16_t>(v, u) / out_scale);
        sum += dn;
        sum2 += dn * dn;
      }
    }
    const double n = static_cast<double>(out.total());
    const double mean_e = sum / n / k;
    const double var_e = (sum2 / n - (sum / n) * (sum / n)) / (k * k);
    // Shot noise (variance = mean) plus read noise, plus the quantisation's 1/12 count^2.
    const double expected = electrons + std::pow(rig_.sensor.read_noise_e, 2) + 1.0 / (12 * k * k);
    std::printf("[ noise    ] %.0f e: mean %.2f e, variance %.1f e^2, expected %.1f (ratio %.4f)\n",
                electrons, mean_e, var_e, expected, var_e / expected);
    EXPECT_NEAR(mean_e, electrons, 0.005 * electrons);
    EXPECT_NEAR(var_e / expected, 1.0, 0.03) << electrons << " e";
  }
}

TEST_F(RendererSensorTest, NoiseIsUncorrelatedBetweenNeighbours) {
  const Renderer renderer(scene_, rig_);
  const double out_scale = 65535.0 / 4095.0;
  const cv::Mat out = renderer.applySensor(flatField(512, 512, Rgb::Constant(2000.0)),
                                           PixelFormat::kMono16, 5, true);
  cv::Mat dn;
  out.convertTo(dn, CV_64F, 1.0 / out_scale);
  dn -= cv::mean(dn)[0];
  const double variance = dn.dot(dn) / dn.total();
  // Right, down, down-right and down-left neighbours.
  for (const cv::Point& step :
       {cv::Point(1, 0), cv::Point(0, 1), cv::Point(1, 1), cv::Point(-1, 1)}) {
    const int x0 = std::max(0, -step.x);
    const cv::Rect a(x0, 0, dn.cols - 1, dn.rows - step.y);
    const cv::Rect b(x0 + step.x, step.y, dn.cols - 1, dn.rows - step.y);
    const double correlation = dn(a).dot(dn(b)) / a.area() / variance;
    EXPECT_LT(std::abs(correlation), 0.02) << "step " << step.x << ", " << step.y;
  }
}

TEST_F(RendererSensorTest, SaturatesAtFullScaleAndClipsAtZero) {
  rig_.sensor.gain_db = 24.0;
  const Renderer renderer(scene_, rig_);
  const cv::Mat bright = flatField(64, 64, Rgb::Constant(1e6));
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(renderer.applySensor(bright, PixelFormat::kMono16, 3, true), &lo, &hi);
  EXPECT_EQ(lo, 65535.0);
  cv::minMaxLoc(renderer.applySensor(bright, PixelFormat::kBgr8, 3, true).reshape(1), &lo, &hi);
  EXPECT_EQ(lo, 255.0);
  // Dark pixels: read noise of about 14 counts either side of zero is clipped, never wrapped.
  const cv::Mat dark = renderer.applySensor(flatField(64, 64, Rgb::Zero()), PixelFormat::kMono16,
                                            3, true);
  cv::minMaxLoc(dark, &lo, &hi);
  EXPECT_GT(hi, 0.0);
  EXPECT_LT(hi, 100.0 * 65535.0 / 4095.0);
  const double zeros = dark.total() - cv::countNonZero(dark);
  EXPECT_NEAR(zeros / dark.total(), 0.5, 0.05);  // the half below zero, and a sliver above
}

TEST_F(RendererSensorTest, SeedDecidesTheNoise) {
  const Renderer renderer(scene_, rig_);
  const cv::Mat e = flatField(64, 64, Rgb::Constant(2000.0));
  const cv::Mat a = renderer.applySensor(e, PixelFormat::kMono16, 7, true);
  const cv::Mat b = renderer.applySensor(e, PixelFormat::kMono16, 7, true);
  const cv::Mat c = renderer.applySensor(e, PixelFormat::kMono16, 8, true);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  cv::Mat differ;
  cv::compare(a, c, differ, cv::CMP_NE);
  EXPECT_GT(cv::countNonZero(differ), 0.9 * a.total());
  // Rows are seeded apart: no row repeats its neighbour.
  cv::compare(a.row(0), a.row(1), differ, cv::CMP_NE);
  EXPECT_GT(cv::countNonZero(differ), 0.9 * a.cols);
}

// The batch form prepares the scene once; it must give each ray exactly what firstHit gives it,
// meshes included (the tank's amphora).
TEST(RendererFirstHits, MatchesFirstHitRayByRay) {
  const Renderer renderer(loadScene(SCANNER_SOURCE_DIR "/config/scenes/tank_clear.yaml"),
                          loadRig(SCANNER_SOURCE_DIR "/config/sim_rig.yaml"));
  std::vector<Ray> rays;
  for (int v = 0; v < 1200; v += 50) {
    for (int u = 0; u < 1920; u += 50) rays.push_back(renderer.camera().pixelToRay(Pixel(u, v)));
  }
  const double angle = degToRad(295.0);  // facing the amphora
  const std::vector<std::optional<double>> hits = renderer.firstHits(angle, rays);
  ASSERT_EQ(hits.size(), rays.size());
  int found = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const std::optional<double> one = renderer.firstHit(angle, rays[i]);
    ASSERT_EQ(hits[i].has_value(), one.has_value()) << i;
    if (one) {
      EXPECT_EQ(*hits[i], *one) << i;
      ++found;
    }
  }
  EXPECT_GT(found, 0);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
