// Tests of the scan evaluation: the distance of points to each kind of true surface, the
// assignment of a synthetic cloud with known noise to the objects of the tank scene, outliers,
// coverage of the visible surface, and the JSON report.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <optional>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "scanner/core/geometry.h"
#include "scanner/core/camera_model.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

const std::string kScenePath = std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml";
const std::string kRigPath = std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml";

SceneObject box(const Point3& center, const Vector3& size, const Eigen::Matrix3d& rotation) {
  SceneObject o;
  o.type = SceneObject::Type::kBox;
  o.center = center;
  o.size = size;
  o.rotation = rotation;
  return o;
}

SceneObject cylinder(const Point3& center, const Vector3& axis, double radius, double length) {
  SceneObject o;
  o.type = SceneObject::Type::kCylinder;
  o.center = center;
  o.normal = axis.normalized();
  o.radius = radius;
  o.length = length;
  return o;
}

// The 12 triangles of a box's surface, as a mesh object.
SceneObject boxMesh(const SceneObject& b) {
  auto mesh = std::make_shared<Mesh>();
  for (int i = 0; i < 8; ++i) {
    const Vector3 local(i & 1 ? 0.5 : -0.5, i & 2 ? 0.5 : -0.5, i & 4 ? 0.5 : -0.5);
    mesh->vertices.push_back((b.center + b.rotation * local.cwiseProduct(b.size)).cast<float>());
  }
  // Two triangles per face; the corner indices of each face in order round it.
  const int faces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  for (const auto& f : faces) {
    mesh->triangles.emplace_back(f[0], f[1], f[2]);
    mesh->triangles.emplace_back(f[0], f[2], f[3]);
  }
  SceneObject o;
  o.type = SceneObject::Type::kMesh;
  o.mesh = mesh;
  return o;
}

// A uniformly distributed point on an object's surface; planes on a square of half side
// plane_half_m about their point.
class SurfaceSampler {
 public:
  explicit SurfaceSampler(uint32_t seed) : rng_(seed) {}

  Point3 sample(const SceneObject& o, double plane_half_m = 2.0) {
    switch (o.type) {
      case SceneObject::Type::kPlane: {
        const Vector3 u = o.normal.unitOrthogonal(), v = o.normal.cross(u);
        return o.center + plane_half_m * (signedUniform() * u + signedUniform() * v);
      }
      case SceneObject::Type::kSphere:
        return o.center + o.radius * Vector3(normal(), normal(), normal()).normalized();
      case SceneObject::Type::kBox: {
        const Vector3 h = 0.5 * o.size;
        const Vector3 area(h.y() * h.z(), h.x() * h.z(), h.x() * h.y());
        const double pick = uniform() * area.sum();
        const int axis = pick < area[0] ? 0 : pick < area[0] + area[1] ? 1 : 2;
        Vector3 local(signedUniform() * h.x(), signedUniform() * h.y(), signedUniform() * h.z());
        local[axis] = uniform() < 0.5 ? -h[axis] : h[axis];
        return o.center + o.rotation * local;
      }
      case SceneObject::Type::kCylinder: {
        const Vector3 u = o.normal.unitOrthogonal(), v = o.normal.cross(u);
        const double side = 2.0 * kPi * o.radius * o.length, cap = kPi * o.radius * o.radius;
        const double pick = uniform() * (side + 2.0 * cap);
        const double phi = 2.0 * kPi * uniform();
        const Vector3 radial = std::cos(phi) * u + std::sin(phi) * v;
        if (pick < side) return o.center + o.radius * radial + signedUniform() * 0.5 * o.length * o.normal;
        const double end = pick < side + cap ? 0.5 : -0.5;
        return o.center + o.radius * std::sqrt(uniform()) * radial + end * o.length * o.normal;
      }
      case SceneObject::Type::kMesh: {
        const Mesh& m = *o.mesh;
        if (cumulative_for_ != &m) {
          cumulative_.clear();
          double total = 0.0;
          for (const auto& t : m.triangles) {
            const Vector3 a = m.vertices[t[0]].cast<double>(), b = m.vertices[t[1]].cast<double>(),
                          c = m.vertices[t[2]].cast<double>();
            total += 0.5 * (b - a).cross(c - a).norm();
            cumulative_.push_back(total);
          }
          cumulative_for_ = &m;
        }
        const double pick = uniform() * cumulative_.back();
        const size_t i = std::min<size_t>(
            std::upper_bound(cumulative_.begin(), cumulative_.end(), pick) - cumulative_.begin(),
            cumulative_.size() - 1);
        const auto& t = m.triangles[i];
        const double r1 = std::sqrt(uniform()), r2 = uniform();
        return (1 - r1) * m.vertices[t[0]].cast<double>() +
               r1 * (1 - r2) * m.vertices[t[1]].cast<double>() +
               r1 * r2 * m.vertices[t[2]].cast<double>();
      }
      case SceneObject::Type::kTarget:
        break;  // no test scene of this file holds one
    }
    return o.center;
  }

  double uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_); }
  double signedUniform() { return 2.0 * uniform() - 1.0; }
  double normal() { return std::normal_distribution<double>(0.0, 1.0)(rng_); }

 private:
  std::mt19937 rng_;
  const Mesh* cumulative_for_ = nullptr;
  std::vector<double> cumulative_;
};

ScanPoint scanPoint(const Point3& p) {
  ScanPoint s;
  s.x = static_cast<float>(p.x());
  s.y = static_cast<float>(p.y());
  s.z = static_cast<float>(p.z());
  return s;
}

int objectNamed(const Scene& scene, const std::string& name) {
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    if (scene.objects[i].name == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no object named " << name;
  return -1;
}

TEST(SurfaceDistance, PlaneAndSphere) {
  SceneObject plane;
  plane.center = Point3(0, 0, -1.2);
  plane.normal = Vector3::UnitZ();
  EXPECT_NEAR(surfaceDistance(plane, Point3(3, -2, -1.0)), 0.2, 1e-12);
  EXPECT_NEAR(surfaceDistance(plane, Point3(3, -2, -1.5)), 0.3, 1e-12);  // behind it: unsigned

  SceneObject sphere;
  sphere.type = SceneObject::Type::kSphere;
  sphere.center = Point3(1, 2, 3);
  sphere.radius = 0.25;
  EXPECT_NEAR(surfaceDistance(sphere, Point3(1, 2, 3.75)), 0.5, 1e-12);
  EXPECT_NEAR(surfaceDistance(sphere, Point3(1.1, 2, 3)), 0.15, 1e-12);  // inside
  EXPECT_NEAR(surfaceDistance(sphere, Point3(1, 2, 3)), 0.25, 1e-12);    // the centre
}

TEST(SurfaceDistance, BoxInsideOutsideAndCorner) {
  const Eigen::Matrix3d r = rotationAboutZ(degToRad(30.0)).linear();
  const SceneObject b = box(Point3(1, 2, 3), Vector3(0.2, 0.4, 0.6), r);
  auto at = [&](double x, double y, double z) { return Point3(b.center + r * Vector3(x, y, z)); };
  EXPECT_NEAR(surfaceDistance(b, at(0.05, 0, 0)), 0.05, 1e-12);     // inside, nearest the +x face
  EXPECT_NEAR(surfaceDistance(b, at(0, -0.15, 0.1)), 0.05, 1e-12);  // inside, the -y face
  EXPECT_NEAR(surfaceDistance(b, at(0, 0, 0)), 0.1, 1e-12);         // centre: half the x edge
  EXPECT_NEAR(surfaceDistance(b, at(0.3, 0, 0)), 0.2, 1e-12);       // outside a face
  EXPECT_NEAR(surfaceDistance(b, at(0.2, 0.3, 0.4)), std::sqrt(0.03), 1e-12);  // off a corner
  EXPECT_NEAR(surfaceDistance(b, at(0.1, 0.2, 0.0)), 0.0, 1e-12);   // on an edge
}

TEST(SurfaceDistance, CylinderSideCapsAndRim) {
  // Axis along z first, then the same cylinder tilted: the distances must not change.
  for (const Vector3& axis : {Vector3(0, 0, 1), Vector3(1, 1, 0).normalized()}) {
    SCOPED_TRACE(axis.transpose());
    const Point3 c(0.5, -0.5, -0.6);
    const SceneObject cyl = cylinder(c, axis, 0.1, 0.4);
    const Vector3 radial = axis.unitOrthogonal();
    auto at = [&](double r, double a) { return Point3(c + r * radial + a * axis); };
    EXPECT_NEAR(surfaceDistance(cyl, at(0.3, 0.0)), 0.2, 1e-12);            // off the side
    EXPECT_NEAR(surfaceDistance(cyl, at(0.05, 0.5)), 0.3, 1e-12);           // above a cap
    EXPECT_NEAR(surfaceDistance(cyl, at(0.05, -0.25)), 0.05, 1e-12);        // below the other
    EXPECT_NEAR(surfaceDistance(cyl, at(0.2, 0.4)), std::hypot(0.1, 0.2), 1e-12);  // off the rim
    EXPECT_NEAR(surfaceDistance(cyl, at(0.08, 0.0)), 0.02, 1e-12);          // inside, by the side
    EXPECT_NEAR(surfaceDistance(cyl, at(0.0, 0.19)), 0.01, 1e-12);          // inside, by a cap
    EXPECT_NEAR(surfaceDistance(cyl, at(0.1, 0.1)), 0.0, 1e-12);            // on the side
  }
}

TEST(SurfaceDistance, PointTriangleRegions) {
  const Point3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_NEAR(pointTriangleDistance(Point3(0.2, 0.2, 0.5), a, b, c), 0.5, 1e-12);    // face
  EXPECT_NEAR(pointTriangleDistance(Point3(-1, -1, 0), a, b, c), std::sqrt(2.0), 1e-12);  // vertex
  EXPECT_NEAR(pointTriangleDistance(Point3(0.5, -2, 0), a, b, c), 2.0, 1e-12);      // edge ab
  EXPECT_NEAR(pointTriangleDistance(Point3(1, 1, 0), a, b, c), std::sqrt(0.5), 1e-12);  // edge bc
  EXPECT_NEAR(pointTriangleDistance(Point3(2, 0, 1), a, b, c), std::sqrt(2.0), 1e-12);  // vertex b
  // Degenerate (collinear) triangle: the distance to the segment.
  EXPECT_NEAR(pointTriangleDistance(Point3(0.5, 1, 0), a, b, Point3(2, 0, 0)), 1.0, 1e-12);
}

TEST(SurfaceDistance, MeshCubeMatchesTheAnalyticBox) {
  const Eigen::Matrix3d r =
      rigidFromRpyDeg(Vector3::Zero(), Vector3(10.0, -20.0, 35.0)).linear();
  const SceneObject b = box(Point3(1.0, -2.0, -0.5), Vector3(0.2, 0.3, 0.4), r);
  const SceneObject m = boxMesh(b);
  Scene scene;
  scene.objects = {m};
  const SceneDistance grid(scene);
  SurfaceSampler sampler(7);
  for (int i = 0; i < 2000; ++i) {
    // Inside, near and far outside.
    const double spread = i < 1000 ? 0.3 : 3.0;
    const Point3 p = b.center + spread * Vector3(sampler.signedUniform(), sampler.signedUniform(),
                                                 sampler.signedUniform());
    const double expected = surfaceDistance(b, p);
    ASSERT_NEAR(surfaceDistance(m, p), expected, 1e-6) << p.transpose();
    ASSERT_NEAR(grid.distance(0, p), expected, 1e-6) << p.transpose();
    ASSERT_NEAR(grid.nearest(p).distance_m, expected, 1e-6) << p.transpose();
  }
}

class ScanEvaluationTank : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { scene_ = new Scene(loadScene(kScenePath)); }
  static void TearDownTestSuite() {
    delete scene_;
    scene_ = nullptr;
  }

  // `per_object` points on every object of the scene, away from where two surfaces touch (the
  // floor under the crate), each moved by isotropic Gaussian noise of sigma_m per axis.
  static std::vector<ScanPoint> noisyCloud(const Scene& scene, int per_object, double sigma_m,
                                           uint32_t seed) {
    SurfaceSampler sampler(seed);
    std::vector<ScanPoint> cloud;
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      for (int n = 0; n < per_object;) {
        const Point3 s = sampler.sample(scene.objects[i]);
        bool near_other = false;
        for (size_t j = 0; j < scene.objects.size(); ++j) {
          if (j != i && surfaceDistance(scene.objects[j], s) < 12 * sigma_m) near_other = true;
        }
        if (near_other) continue;
        const Vector3 noise(sampler.normal(), sampler.normal(), sampler.normal());
        cloud.push_back(scanPoint(s + sigma_m * noise));
        ++n;
      }
    }
    return cloud;
  }

  static Scene* scene_;
};

Scene* ScanEvaluationTank::scene_ = nullptr;

TEST_F(ScanEvaluationTank, SceneDistanceMatchesBruteForce) {
  const Scene& scene = *scene_;
  const SceneDistance distance(scene);
  SurfaceSampler sampler(11);
  const int amphora = objectNamed(scene, "amphora");
  for (int i = 0; i < 3000; ++i) {
    // Near the amphora (the mesh grid), near any object, and anywhere in the tank.
    Point3 p;
    if (i < 1000) {
      p = sampler.sample(scene.objects[amphora]) +
          0.05 * Vector3(sampler.normal(), sampler.normal(), sampler.normal());
    } else if (i < 2000) {
      p = sampler.sample(scene.objects[i % scene.objects.size()]) +
          0.02 * Vector3(sampler.normal(), sampler.normal(), sampler.normal());
    } else {
      p = Point3(4.5 * sampler.signedUniform(), 4.0 * sampler.signedUniform(),
                 -1.2 + 1.5 * sampler.uniform());
    }
    int best = -1;
    double best_d = 1e300;
    for (size_t k = 0; k < scene.objects.size(); ++k) {
      const double d = surfaceDistance(scene.objects[k], p);
      ASSERT_NEAR(distance.distance(static_cast<int>(k), p), d, 1e-9);
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(k);
      }
    }
    const NearestSurface n = distance.nearest(p);
    ASSERT_EQ(n.object, best) << p.transpose();
    ASSERT_NEAR(n.distance_m, best_d, 1e-12);
  }
}

TEST_F(ScanEvaluationTank, NoisyCloudGivesSigmaPerObjectAndNoOutliers) {
  const double sigma_m = 0.001;
  const int per_object = 3000;
  const std::vector<ScanPoint> cloud = noisyCloud(*scene_, per_object, sigma_m, 42);
  const ScanEvaluation e = evaluateScan(*scene_, nullptr, cloud, EvaluationOptions());
  EXPECT_EQ(e.total_points, cloud.size());
  EXPECT_EQ(e.outliers, 0u);
  EXPECT_FALSE(e.has_coverage);
  ASSERT_EQ(e.objects.size(), scene_->objects.size());
  for (const ObjectStats& s : e.objects) {
    SCOPED_TRACE(s.name);
    EXPECT_EQ(s.distance.points, static_cast<size_t>(per_object));
    EXPECT_NEAR(s.distance.rms_mm, 1e3 * sigma_m, 0.1e3 * sigma_m);
    // |N(0, sigma)|: mean sigma sqrt(2 / pi), 95th percentile 1.96 sigma.
    EXPECT_NEAR(s.distance.mean_mm, 1e3 * sigma_m * std::sqrt(2.0 / kPi), 0.1e3 * sigma_m);
    EXPECT_NEAR(s.distance.p95_mm, 1.96e3 * sigma_m, 0.2e3 * sigma_m);
    EXPECT_LT(s.distance.max_mm, 6e3 * sigma_m);
    EXPECT_TRUE(std::isnan(s.coverage));
  }
  // Ranges: the red block stands about 1 m out, the cyan crate about 3.5 m.
  EXPECT_NEAR(e.objects[objectNamed(*scene_, "red_block")].range_m, 1.0, 0.05);
  EXPECT_NEAR(e.objects[objectNamed(*scene_, "cyan_crate")].range_m, 3.5, 0.1);
  EXPECT_NEAR(e.objects[objectNamed(*scene_, "amphora")].range_m, 2.6, 0.1);

  // Bins: 4, 5 and 4 targets of the scene file (the amphora at 2.6 m among the 2 m ones), the
  // planes in none.
  ASSERT_EQ(e.bins.size(), 3u);
  EXPECT_EQ(e.bins[0].label, "about 1 m");
  EXPECT_EQ(e.bins[0].objects.size(), 4u);
  EXPECT_EQ(e.bins[1].objects.size(), 5u);
  EXPECT_EQ(e.bins[2].objects.size(), 4u);
  for (const RangeBinStats& b : e.bins) {
    SCOPED_TRACE(b.label);
    EXPECT_EQ(b.distance.points, b.objects.size() * per_object);
    EXPECT_NEAR(b.distance.rms_mm, 1e3 * sigma_m, 0.1e3 * sigma_m);
    for (int i : b.objects) EXPECT_FALSE(e.objects[i].is_plane);
  }
  EXPECT_NEAR(e.inliers.rms_mm, 1e3 * sigma_m, 0.05e3 * sigma_m);
}

TEST_F(ScanEvaluationTank, InjectedFarPointsAreCountedAsOutliersExactly) {
  std::vector<ScanPoint> cloud = noisyCloud(*scene_, 200, 0.0005, 3);
  const size_t on_surfaces = cloud.size();
  SurfaceSampler sampler(5);
  // In the open water above every target: at least 0.2 m from any surface.
  const size_t far = 123;
  for (size_t i = 0; i < far; ++i) {
    cloud.push_back(scanPoint(Point3(4.0 * sampler.signedUniform(), 3.5 * sampler.signedUniform(),
                                     0.2 + 0.8 * sampler.uniform())));
  }
  // Just inside and just outside the threshold above the floor, which is far from the rest.
  const int floor = objectNamed(*scene_, "floor");
  cloud.push_back(scanPoint(Point3(0.5, 0.3, -1.2 + 0.0099)));
  cloud.push_back(scanPoint(Point3(0.5, 0.3, -1.2 - 0.0101)));
  ScanPoint bad = scanPoint(Point3(0, 0, 0));
  bad.x = std::numeric_limits<float>::quiet_NaN();
  cloud.push_back(bad);

  const ScanEvaluation e = evaluateScan(*scene_, nullptr, cloud, EvaluationOptions());
  EXPECT_EQ(e.outliers, far + 1);
  EXPECT_EQ(e.non_finite_points, 1u);
  EXPECT_EQ(e.total_points, on_surfaces + far + 2);
  EXPECT_NEAR(e.outlier_percent, 100.0 * (far + 1) / (on_surfaces + far + 2), 1e-9);
  EXPECT_EQ(e.objects[floor].distance.points, 201u);
  EXPECT_NEAR(e.objects[floor].distance.max_mm, 9.9, 1e-3);

  // A looser threshold takes the point 10.1 mm from the floor back in.
  EvaluationOptions loose;
  loose.outlier_mm = 10.2;
  EXPECT_EQ(evaluateScan(*scene_, nullptr, cloud, loose).outliers, far);
}

TEST_F(ScanEvaluationTank, HalfASphereCoversAboutHalfOfWhatIsVisible) {
  const RigConfig rig = loadRig(kRigPath);
  const int white = objectNamed(*scene_, "white_sphere");   // at (0, 1), about 1 m
  const int orange = objectNamed(*scene_, "orange_sphere");  // about 2 m
  const SceneObject& w = scene_->objects[white];
  SurfaceSampler sampler(9);
  std::vector<ScanPoint> cloud;
  // The half of the white sphere on the +x side of the vertical plane through the joint axis and
  // its centre (the scanner sees the sphere about symmetrically across that plane), and all of
  // the orange sphere.
  while (cloud.size() < 20000) {
    const Point3 p = sampler.sample(w);
    if (p.x() > w.center.x()) cloud.push_back(scanPoint(p));
  }
  for (int i = 0; i < 20000; ++i) cloud.push_back(scanPoint(sampler.sample(scene_->objects[orange])));

  EvaluationOptions options;
  options.coverage_step_deg = 10.0;   // coarse, for the test's run time
  options.coverage_radius_mm = 5.0;   // narrow, so that the cut adds little
  const ScanEvaluation e = evaluateScan(*scene_, &rig, cloud, options);
  ASSERT_TRUE(e.has_coverage);
  const ObjectStats& ws = e.objects[white];
  const ObjectStats& os = e.objects[orange];
  EXPECT_GT(ws.visible_samples, 100u);
  EXPECT_NEAR(ws.coverage, 0.5, 0.1);
  EXPECT_GT(os.visible_samples, 100u);
  EXPECT_GT(os.coverage, 0.97);
  // Targets without points are visible and not covered; every wall and the floor is seen.
  const ObjectStats& red = e.objects[objectNamed(*scene_, "red_block")];
  EXPECT_GT(red.visible_samples, 20u);
  EXPECT_EQ(red.covered_samples, 0u);
  EXPECT_EQ(red.coverage, 0.0);
  for (const ObjectStats& s : e.objects) {
    if (s.is_plane) {
      EXPECT_GT(s.visible_samples, 100u) << s.name;
    }
  }
  std::cout << "white_sphere coverage " << ws.coverage << " of " << ws.visible_samples
            << " visible samples; orange_sphere " << os.coverage << " of " << os.visible_samples
            << "\n";
}

TEST_F(ScanEvaluationTank, VisibleSamplesLieOnTheirObjectFacingTheScanner) {
  const RigConfig rig = loadRig(kRigPath);
  EvaluationOptions options;
  options.coverage_step_deg = 20.0;
  const SceneDistance distance(*scene_);
  const auto visible = visibleSurface(*scene_, rig, distance, options);
  ASSERT_EQ(visible.size(), scene_->objects.size());
  const int white = objectNamed(*scene_, "white_sphere");
  const Point3 c = scene_->objects[white].center;
  ASSERT_FALSE(visible[white].empty());
  for (const Point3& p : visible[white]) {
    EXPECT_LE(surfaceDistance(scene_->objects[white], p), 1e-3);
    // The far side (beyond the centre, seen from the joint axis) is hidden.
    EXPECT_LT(p.y(), c.y() + 0.05) << p.transpose();
  }
}

// A synthetic scan that saw exactly what the camera saw: at each joint angle, a grid of camera
// rays to their first surfaces, each hit a point with the frame's time; and the frames that made
// it, as the accumulator records them.
struct SeenScan {
  std::vector<ScanPoint> cloud;
  std::vector<PlacedFrame> frames;
  std::vector<int> seen;          // per point, the object its ray met first
  std::vector<Ray> rays;          // per point, that ray (camera_optical of its frame)
  std::vector<double> hit_t;      // and the distance along it
  std::vector<Vector3> normals;   // and the surface's normal there
  std::vector<size_t> frame_of;   // per point, its frame's index
};

SeenScan seenScan(const Scene& scene, const RigConfig& rig, int angles, int pixel_step) {
  const Renderer renderer(scene, rig);
  const CameraModel& camera = renderer.camera();
  std::vector<Ray> grid;
  for (int v = pixel_step / 2; v < rig.camera.height; v += pixel_step) {
    for (int u = pixel_step / 2; u < rig.camera.width; u += pixel_step) {
      grid.push_back(camera.pixelToRay(Pixel(u, v)));
    }
  }
  SeenScan scan;
  for (int k = 0; k < angles; ++k) {
    PlacedFrame f;
    f.time_s = 1700000000.0 + 0.2 * k + 1e-7 * k;  // ROS time: the digits matter
    f.joint_angle_rad = 2 * kPi * k / angles;
    f.base_T_camera = renderer.baseTCamera(f.joint_angle_rad);
    const auto hits = renderer.surfaceHits(f.joint_angle_rad, grid);
    for (size_t i = 0; i < grid.size(); ++i) {
      if (!hits[i]) continue;
      ScanPoint p = scanPoint(f.base_T_camera * grid[i].at(hits[i]->t));
      p.time = f.time_s;
      scan.cloud.push_back(p);
      scan.seen.push_back(hits[i]->object);
      scan.rays.push_back(grid[i]);
      scan.hit_t.push_back(hits[i]->t);
      scan.normals.push_back(hits[i]->normal);
      scan.frame_of.push_back(scan.frames.size());
      ++f.points;
    }
    scan.frames.push_back(f);
  }
  return scan;
}

TEST_F(ScanEvaluationTank, ScoredBySightAPointOnTheSurfaceItsCameraSawIsRight) {
  const RigConfig rig = loadRig(kRigPath);
  const SeenScan scan = seenScan(*scene_, rig, 24, 24);
  ASSERT_GT(scan.cloud.size(), 20000u);
  EvaluationOptions options;
  options.coverage = false;
  const ScanEvaluation e = evaluateScan(*scene_, &rig, scan.cloud, options, &scan.frames);
  ASSERT_TRUE(e.scored_by_sight);
  EXPECT_FALSE(e.has_coverage);
  EXPECT_EQ(e.wrong_surface, 0u);
  EXPECT_EQ(e.unseen, 0u);
  EXPECT_EQ(e.outliers, 0u);
  // Each point is scored on the object its ray met, within the cloud's float rounding.
  size_t same = 0;
  for (size_t i = 0; i < scan.cloud.size(); ++i) same += e.verdicts[i] == scan.seen[i];
  EXPECT_EQ(same, scan.cloud.size());
  EXPECT_LT(e.inliers.max_mm, 0.01);
}

// What the nearest-surface measure cannot see: points moved along their camera ray from the
// block their camera saw onto the surface hidden behind it lie exactly on a true surface. Scored
// against the nearest surface they pass; scored by sight every one of them is on a wrong
// surface, counted on the block; and a point moved less than wrong_surface_mm is not.
TEST_F(ScanEvaluationTank, APointOnAHiddenSurfaceFailsBySightAndFoolsTheNearestSurface) {
  const RigConfig rig = loadRig(kRigPath);
  SeenScan scan = seenScan(*scene_, rig, 24, 24);
  const Renderer renderer(*scene_, rig);
  const int red = objectNamed(*scene_, "red_block");
  size_t moved = 0, nudged = 0, candidates = 0;
  for (size_t i = 0; i < scan.cloud.size(); ++i) {
    if (scan.seen[i] != red) continue;
    ++candidates;
    const PlacedFrame& f = scan.frames[scan.frame_of[i]];
    const Ray& ray = scan.rays[i];
    if (candidates % 3 == 0) {  // a third moved 2 mm along the ray: still the block
      ScanPoint& q = scan.cloud[i];
      const Point3 off = f.base_T_camera * ray.at(scan.hit_t[i] - 0.002);
      q.x = static_cast<float>(off.x());
      q.y = static_cast<float>(off.y());
      q.z = static_cast<float>(off.z());
      ++nudged;
      continue;
    }
    // Through the block and on to the next surface along the same ray.
    double t = scan.hit_t[i] + 1e-4;
    std::optional<SurfaceHit> next;
    for (int hop = 0; hop < 8; ++hop) {
      const Ray from{ray.at(t), ray.direction};
      next = renderer.surfaceHits(f.joint_angle_rad, {from})[0];
      if (!next) break;
      t += next->t;
      if (next->object != red) break;
      t += 1e-4;
    }
    // Only where the hidden surface lies clearly behind (not a ray that clips a corner).
    if (!next || next->object == red ||
        (t - scan.hit_t[i]) * std::abs(scan.normals[i].dot(ray.direction)) < 0.01) {
      continue;
    }
    const Point3 behind = f.base_T_camera * ray.at(t);
    ScanPoint& q = scan.cloud[i];
    q.x = static_cast<float>(behind.x());
    q.y = static_cast<float>(behind.y());
    q.z = static_cast<float>(behind.z());
    ++moved;
  }
  ASSERT_GT(moved, 50u);
  EvaluationOptions options;
  options.coverage = false;
  const ScanEvaluation nearest = evaluateScan(*scene_, nullptr, scan.cloud, options);
  EXPECT_FALSE(nearest.scored_by_sight);
  EXPECT_EQ(nearest.outliers, 0u);  // fooled: every moved point lies on a true surface
  // The centre's ray alone (every moved point's pixel sees the block)...
  options.footprint_px = 0.0;
  const ScanEvaluation sight = evaluateScan(*scene_, &rig, scan.cloud, options, &scan.frames);
  EXPECT_EQ(sight.wrong_surface, moved);
  EXPECT_EQ(sight.outliers, moved);
  EXPECT_EQ(sight.objects[red].wrong_surface, moved);
  EXPECT_NEAR(sight.objects[red].wrong_surface_percent, 100.0 * moved / candidates, 1e-9);
  EXPECT_EQ(sight.objects[red].distance.points, candidates - moved);
  // The nudged points stay on the block, 2 mm off along their ray.
  EXPECT_GT(sight.objects[red].distance.max_mm, 1.0);
  EXPECT_LE(sight.objects[red].distance.max_mm, 2.0 + 1e-3);
  for (const ObjectStats& s : sight.objects) {
    if (s.index != red) EXPECT_EQ(s.wrong_surface, 0u) << s.name;
  }
  const std::string json = toJson(sight);
  EXPECT_NE(json.find("\"scored_by\": \"sight\""), std::string::npos);
  EXPECT_NE(json.find("\"wrong_surface\": " + std::to_string(moved)), std::string::npos);
  // ... and with the pixel's footprint (the default), only a point whose pixel lies within half
  // a pixel of the block's edge, where the pixel also saw the surface behind, is not wrong.
  options.footprint_px = EvaluationOptions().footprint_px;
  const ScanEvaluation footprint = evaluateScan(*scene_, &rig, scan.cloud, options, &scan.frames);
  EXPECT_LE(footprint.wrong_surface, moved);
  EXPECT_GE(footprint.wrong_surface, moved - moved / 100);
  std::cout << moved << " of " << candidates << " red_block points moved onto the hidden surface "
            << "behind it: nearest-surface outliers " << nearest.outliers << ", by sight "
            << sight.wrong_surface << " on a wrong surface (" << footprint.wrong_surface
            << " with the pixel's footprint); " << nudged << " nudged 2 mm\n";
}

// At an occluding edge a pixel sees both surfaces: a line on the surface behind, half hidden,
// has its centre a fraction of a pixel on the near side of the edge (the coded projector's board
// lines beside a block: 0.6 px in a live frame). A point on the surface behind, at a pixel 0.3 px
// inside the red block's edge, is on what that pixel saw within its half-pixel footprint, and on
// a wrong surface by the centre's ray alone; 3 px inside it is wrong either way.
TEST_F(ScanEvaluationTank, APointAtAnOccludingEdgeIsScoredOnWhatItsPixelSaw) {
  const RigConfig rig = loadRig(kRigPath);
  const Renderer renderer(*scene_, rig);
  const CameraModel& camera = renderer.camera();
  const int red = objectNamed(*scene_, "red_block");
  // A frame and a row where the block's edge lies, found along the row to 1/64 px.
  SeenScan scan = seenScan(*scene_, rig, 24, 24);
  size_t at = scan.cloud.size();
  for (size_t i = 0; i < scan.cloud.size() && at == scan.cloud.size(); ++i) {
    if (scan.seen[i] == red) at = i;
  }
  ASSERT_LT(at, scan.cloud.size());
  const PlacedFrame& f = scan.frames[scan.frame_of[at]];
  const std::optional<Pixel> start = camera.project(f.base_T_camera.inverse() *
                                                    Point3(scan.cloud[at].x, scan.cloud[at].y,
                                                           scan.cloud[at].z));
  ASSERT_TRUE(start);
  auto seenAt = [&](double u) {
    const auto hit = renderer.surfaceHits(f.joint_angle_rad, {camera.pixelToRay(Pixel(u, start->y()))})[0];
    return hit ? hit->object : -1;
  };
  double edge = start->x();  // the last u on the block, going right
  while (seenAt(edge + 1.0) == red) edge += 1.0;
  for (double step = 0.5; step >= 0.01; step /= 2) {
    if (seenAt(edge + step) == red) edge += step;
  }
  const int behind = seenAt(edge + 0.02);
  ASSERT_NE(behind, red);
  ASSERT_GE(behind, 0);
  // A point on the surface behind, on the ray of the pixel `inside` px within the edge.
  auto pointBehind = [&](double inside) {
    const Ray ray = camera.pixelToRay(Pixel(edge - inside, start->y()));
    double t = 0;
    std::optional<SurfaceHit> hit;
    for (int hop = 0; hop < 8; ++hop) {
      hit = renderer.surfaceHits(f.joint_angle_rad, {Ray{ray.at(t), ray.direction}})[0];
      if (!hit) break;
      t += hit->t;
      if (hit->object == behind) break;
      t += 1e-4;
    }
    EXPECT_TRUE(hit && hit->object == behind);
    ScanPoint p = scanPoint(f.base_T_camera * ray.at(t));
    p.time = f.time_s;
    return p;
  };
  const std::vector<ScanPoint> cloud = {pointBehind(0.3), pointBehind(3.0)};
  const std::vector<PlacedFrame> frames = {f};
  EvaluationOptions options;
  options.coverage = false;
  const ScanEvaluation footprint = evaluateScan(*scene_, &rig, cloud, options, &frames);
  EXPECT_EQ(footprint.verdicts[0], behind);
  EXPECT_EQ(footprint.verdicts[1], kWrongSurface);
  options.footprint_px = 0.0;
  const ScanEvaluation centre = evaluateScan(*scene_, &rig, cloud, options, &frames);
  EXPECT_EQ(centre.verdicts[0], kWrongSurface);
  EXPECT_EQ(centre.verdicts[1], kWrongSurface);
}

TEST_F(ScanEvaluationTank, ScoringBySightRefusesAnotherCloudsFramesAndCountsTheUnseen) {
  const RigConfig rig = loadRig(kRigPath);
  SeenScan scan = seenScan(*scene_, rig, 4, 64);
  EvaluationOptions options;
  options.coverage = false;
  // Frames without a rig, and a cloud whose times are not the frames'.
  EXPECT_THROW(evaluateScan(*scene_, nullptr, scan.cloud, options, &scan.frames),
               std::invalid_argument);
  std::vector<ScanPoint> shifted = scan.cloud;
  shifted[5].time += 0.01;
  try {
    evaluateScan(*scene_, &rig, shifted, options, &scan.frames);
    ADD_FAILURE() << "a point without its frame was scored";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1 of "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not this cloud's"), std::string::npos) << e.what();
  }
  // A point behind the camera and one in open water past every wall are unseen.
  std::vector<ScanPoint> cloud = scan.cloud;
  const Rigid3& pose = scan.frames[0].base_T_camera;
  ScanPoint behind = scanPoint(pose * Point3(0, 0, -0.5));
  behind.time = scan.frames[0].time_s;
  cloud.push_back(behind);
  const ScanEvaluation e = evaluateScan(*scene_, &rig, cloud, options, &scan.frames);
  EXPECT_EQ(e.unseen, 1u);
  EXPECT_EQ(e.outliers, 1u);
  EXPECT_EQ(e.verdicts.back(), kUnseen);
}

TEST(ScanEvaluation, DistanceStatsOfKnownValues) {
  std::vector<float> d;
  for (int i = 100; i >= 1; --i) d.push_back(1e-3f * i);  // 1 .. 100 mm
  const DistanceStats s = distanceStats(&d);
  EXPECT_EQ(s.points, 100u);
  EXPECT_NEAR(s.mean_mm, 50.5, 1e-4);
  EXPECT_NEAR(s.rms_mm, std::sqrt(101.0 * 201.0 / 6.0), 1e-4);  // sqrt(sum i^2 / 100)
  EXPECT_NEAR(s.p95_mm, 95.0, 1e-4);
  EXPECT_NEAR(s.max_mm, 100.0, 1e-4);
  std::vector<float> none;
  EXPECT_TRUE(std::isnan(distanceStats(&none).rms_mm));
}

TEST(ScanEvaluation, JsonIsBalancedAndEscapesNames) {
  const Scene scene = parseScene(
      "medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
      "ambient: [0.02, 0.03, 0.04]\n"
      "objects:\n"
      "  - {type: plane, name: floor, point: [0, 0, -1], normal: [0, 0, 1], albedo: [0.5, 0.5, 0.5]}\n"
      "  - {type: sphere, name: 'odd \"ball\" \\ one', center: [1, 0, -0.5], radius: 0.1,\n"
      "     albedo: [0.5, 0.5, 0.5]}\n"
      "  - {type: sphere, center: [0, 1, -0.5], radius: 0.1, albedo: [0.5, 0.5, 0.5]}\n",
      "test.yaml", ".");
  std::vector<ScanPoint> cloud = {scanPoint(Point3(0, 0, -1)), scanPoint(Point3(1, 0, -0.4)),
                                  scanPoint(Point3(1, 0, 3))};
  const ScanEvaluation e = evaluateScan(scene, nullptr, cloud, EvaluationOptions());
  const std::string json = toJson(e);
  int depth = 0;
  bool in_string = false, escaped = false, went_negative = false;
  for (const char c : json) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '{' || c == '[') ++depth;
    else if (c == '}' || c == ']') went_negative |= --depth < 0;
  }
  EXPECT_EQ(depth, 0) << json;
  EXPECT_FALSE(in_string) << json;
  EXPECT_FALSE(went_negative) << json;
  EXPECT_NE(json.find("\"name\": \"floor\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"name\": \"odd \\\"ball\\\" \\\\ one\""), std::string::npos) << json;
  // Unnamed objects are reported by their label.
  EXPECT_NE(json.find("\"name\": \"objects[2] (sphere)\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"outliers\": {\"points\": 1,"), std::string::npos) << json;
  EXPECT_EQ(json.find("nan"), std::string::npos) << json;  // NaN is written as null

  const std::string table = toTable(e);
  EXPECT_NE(table.find("odd \"ball\" \\ one"), std::string::npos) << table;
  EXPECT_NE(table.find("about 3.5 m"), std::string::npos) << table;
}

TEST(ScanEvaluation, RejectsBadOptions) {
  EvaluationOptions o;
  o.outlier_mm = 0.0;
  EXPECT_THROW(validate(o), std::invalid_argument);
  o = EvaluationOptions();
  o.bin_labels.pop_back();
  EXPECT_THROW(validate(o), std::invalid_argument);
  o = EvaluationOptions();
  o.footprint_px = -0.5;
  EXPECT_THROW(validate(o), std::invalid_argument);
  o = EvaluationOptions();
  o.coverage_step_deg = -1.0;
  EXPECT_THROW(evaluateScan(Scene(), nullptr, {}, o), std::invalid_argument);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
