// Several scans into one frame (core/scan_registration.h) on real data: the Stanford bunny's ten
// range scans registered from no starting pose at all, and checked against the reference mesh the
// Stanford lab made from them (it shares bun000's frame); 3DTK's scans and poses read as 3DTK
// reads them; scans that cannot be registered named, not misplaced; three static scans of the
// simulator's tank from rough starting poses against the truth. One shared registration each.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "scanner/core/geometry.h"
#include "scanner/core/scan_files.h"
#include "scanner/core/scan_registration.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/scene_mesh.h"
#include "../support/real_data.h"
#include "../support/seen_laser_line.h"

namespace scanner {
namespace {

const std::string kReal = std::string(SCANNER_SHARED_DATA) + "/real";
using test_support::realData;
const std::vector<std::string> kBunny = {"bun000", "bun045", "bun090", "bun180", "bun270",
                                         "bun315", "chin",   "ear_back", "top2", "top3"};

struct Bunny {
  std::vector<RegistrationScan> scans;
  ScanRegistrationResult result;
  std::unique_ptr<sim::SceneDistance> mesh;
};

// The ten scans, none with a starting pose, registered once; the reference mesh indexed once.
const Bunny& bunny() {
  static const std::unique_ptr<Bunny> b = [] {
    auto b = std::make_unique<Bunny>();
    for (const std::string& name : kBunny) {
      RegistrationScan s;
      s.name = name + ".ply";
      s.points = loadScanFile(kReal + "/stanford_bunny/scans/" + name + ".ply").points;
      b->scans.push_back(std::move(s));
    }
    b->result = registerScans(b->scans);
    for (const std::string& line : b->result.log) std::printf("%s\n", line.c_str());
    sim::Scene scene;
    sim::SceneObject mesh;
    mesh.type = sim::SceneObject::Type::kMesh;
    mesh.mesh = std::make_shared<sim::Mesh>(
        sim::loadMeshFile(kReal + "/stanford_bunny/reference/bun_zipper.ply"));
    scene.objects.push_back(mesh);
    b->mesh = std::make_unique<sim::SceneDistance>(scene);
    return b;
  }();
  return *b;
}

// Median distance (mm) from the scan's points, placed by `pose`, to the reference mesh's
// triangles; every 4th point.
double medianToMeshMm(const Bunny& b, size_t scan, const Rigid3& pose) {
  std::vector<double> d;
  const auto& points = b.scans[scan].points;
  for (size_t i = 0; i < points.size(); i += 4) {
    d.push_back(1e3 * b.mesh->nearest(pose * points[i]).distance_m);
  }
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

TEST(ScanRegistration, TheBunnysTenScansFromNoStartingPoseLieOnTheReferenceMesh) {
  SCANNER_NEEDS_REAL_DATA(realData("stanford_bunny"));
  const Bunny& b = bunny();
  double worst = 0.0;
  for (size_t i = 0; i < b.scans.size(); ++i) {
    ASSERT_TRUE(b.result.registered[i]) << b.scans[i].name << ": " << b.result.why_not[i];
    const double median = medianToMeshMm(b, i, b.result.poses[i]);
    std::printf("%-13s median distance to the reference mesh %.4f mm\n", b.scans[i].name.c_str(),
                median);
    worst = std::max(worst, median);
  }
  // bun000, where it was scanned, lies 0.065 mm from the mesh: the measure's floor; each scan ICP'd
  // onto the mesh alone reaches 0.05 to 0.09 mm. The issue asks for well under 0.1 mm: the worst
  // scan is at 0.099 mm (ear_back). The pose graph alone left it at 0.175 mm (top2); the joint
  // refinement of every pair's matches away from the scans' edges is what this guards.
  EXPECT_LT(worst, 0.12);
  // The fixed scan stays where it is.
  EXPECT_TRUE(b.result.poses[0].isApprox(Rigid3::Identity()));
  // A measure that a misplaced scan fails: bun045 a millimetre and 0.2 degree off.
  Rigid3 off = b.result.poses[1];
  off.translation() += Vector3(0.0007, 0.0, 0.0007);
  off.linear() = off.linear() * Eigen::AngleAxisd(degToRad(0.2), Vector3::UnitY()).toRotationMatrix();
  EXPECT_GT(medianToMeshMm(b, 1, off), 0.3);
}

TEST(ScanRegistration, EachPairReportsItsOverlapResidualAndCovariance) {
  SCANNER_NEEDS_REAL_DATA(realData("stanford_bunny"));
  const Bunny& b = bunny();
  size_t used = 0;
  for (const PairRegistration& p : b.result.pairs) {
    if (!p.used) {
      EXPECT_FALSE(p.why_not.empty());
      continue;
    }
    ++used;
    EXPECT_GE(p.overlap, 0.15);
    EXPECT_GT(p.rms_mm, 0.05);
    EXPECT_LT(p.rms_mm, 0.7);
    EXPECT_EQ(p.observed_directions, 6);
    // The covariance: positive, the rotation's sigma of hundredths of a degree.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(p.covariance);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    EXPECT_LT(radToDeg(std::sqrt(p.covariance(0, 0))), 0.2);
  }
  // bun000 and bun180 face away from each other: not a pair; bun000 and bun045 are.
  EXPECT_GE(used, 15u);
  for (const PairRegistration& p : b.result.pairs) {
    if (p.a == 0 && p.b == 3) {
      EXPECT_FALSE(p.used);
    }
    if (p.a == 0 && p.b == 1) {
      EXPECT_TRUE(p.used);
    }
  }
}

// PCL's own registration test aligns bun0.pcd to bun4.pcd (a few hundred points of bun000 and
// bun045): from no starting pose, they come where the full scans' registration put bun045.
TEST(ScanRegistration, PclsBunnyPairLandsWhereTheFullScansDid) {
  SCANNER_NEEDS_REAL_DATA(realData("pcl_bunny"));
  SCANNER_NEEDS_REAL_DATA(realData("stanford_bunny"));
  std::vector<RegistrationScan> pair(2);
  pair[0].name = "bun0.pcd";
  pair[1].name = "bun4.pcd";
  pair[0].points = loadScanFile(realData("pcl_bunny") + "/bun0.pcd").points;
  pair[1].points = loadScanFile(realData("pcl_bunny") + "/bun4.pcd").points;
  ASSERT_EQ(pair[0].points.size(), 397u);
  ASSERT_EQ(pair[1].points.size(), 361u);
  const ScanRegistrationResult r = registerScans(pair);
  ASSERT_TRUE(r.registered[1]) << r.why_not[1];
  const Rigid3& full = bunny().result.poses[1];
  const Rigid3 d = full.inverse() * r.poses[1];
  const double angle = radToDeg(Eigen::AngleAxisd(d.linear()).angle());
  std::printf("bun4.pcd against bun045.ply's registration: %.3f deg, %.3f mm\n", angle,
              1e3 * (r.poses[1].translation() - full.translation()).norm());
  EXPECT_LT(angle, 0.5);
  EXPECT_LT((r.poses[1].translation() - full.translation()).norm(), 0.002);
}

// Three static scans of the default tank (config/scenes/tank_clear.yaml) from three places, as
// the scanner takes them: the joint through a turn a degree a frame, the two lasers alternating,
// each line where its sheet meets the scene and the camera sees it, in the base's frame, with the
// depth noise of a triangulation (growing with the square of the range).
struct Tank {
  sim::Scene scene;
  std::vector<Rigid3> truth;  // scene_T_base of each scan
  std::vector<RegistrationScan> scans;
  ScanRegistrationResult result;
  double seconds = 0.0;
};

std::vector<Point3> staticScan(const sim::Renderer& renderer, const sim::RigConfig& rig,
                               const Rigid3& scene_T_base, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<Point3> points;
  for (int k = 0; k < 360; ++k) {
    sim::FrameSpec spec;
    spec.joint_angle_rad = degToRad(k + 0.5);
    spec.scene_T_base = scene_T_base;
    const int laser = rig.lasers[static_cast<size_t>(k % 2)].laser.id;
    const Rigid3 base_T_camera = renderer.baseTCamera(spec.joint_angle_rad);
    for (const Point3& p : test_support::seenLaserLine(renderer, spec, laser, 500)) {
      const double range = p.norm();
      if (range > 6.0) continue;  // the triangulator's max_range_m
      const double sigma = 0.00005 + 0.00002 * range * range;
      points.push_back(base_T_camera * (p * (1.0 + sigma * unit(random) / range)));
    }
  }
  return points;
}

// A pose turned by `deg` about `axis` and moved by `m` along `along`: a rough starting pose.
Rigid3 offBy(const Rigid3& pose, double deg, const Vector3& axis, double m, const Vector3& along) {
  Rigid3 off = Rigid3::Identity();
  off.linear() = Eigen::AngleAxisd(degToRad(deg), axis.normalized()).toRotationMatrix();
  off.translation() = m * along.normalized();
  return off * pose;
}

const Tank& tank() {
  static const std::unique_ptr<Tank> t = [] {
    auto t = std::make_unique<Tank>();
    const std::string config = std::string(SCANNER_SOURCE_DIR) + "/config";
    t->scene = sim::loadScene(config + "/scenes/tank_clear.yaml");
    const sim::RigConfig rig = sim::loadRig(config + "/sim_rig.yaml");
    const sim::Renderer renderer(t->scene, rig);
    const std::vector<std::pair<Vector3, double>> places = {
        {{0.0, 0.0, 0.0}, 0.0}, {{1.2, 0.5, 0.0}, 30.0}, {{-0.8, 1.0, 0.05}, -60.0}};
    for (size_t i = 0; i < places.size(); ++i) {
      Rigid3 pose = Rigid3::Identity();
      pose.linear() = Eigen::AngleAxisd(degToRad(places[i].second), Vector3::UnitZ()).toRotationMatrix();
      pose.translation() = places[i].first;
      t->truth.push_back(pose);
      RegistrationScan s;
      s.name = "tank_" + std::to_string(i) + ".ply";
      s.points = staticScan(renderer, rig, pose, 11u + static_cast<unsigned>(i));
      t->scans.push_back(std::move(s));
    }
    // Rough poses in the first scan's frame: 10 degrees and 0.2 m off.
    const Rigid3 fixed_T_scene = t->truth[0].inverse();
    t->scans[1].initial = offBy(fixed_T_scene * t->truth[1], 10.0, {0.2, 0.3, 1.0}, 0.2, {1, -1, 0.3});
    t->scans[2].initial = offBy(fixed_T_scene * t->truth[2], 10.0, {-0.3, 0.1, 1.0}, 0.2, {-1, -0.5, -0.2});
    const auto start = std::chrono::steady_clock::now();
    t->result = registerScans(t->scans);
    t->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    for (const std::string& line : t->result.log) std::printf("%s\n", line.c_str());
    for (const PairRegistration& p : t->result.pairs) {
      std::printf("%s - %s: overlap %.3f, %.3f mm, weakest direction at %.2e of the strongest\n",
                  t->scans[p.a].name.c_str(), t->scans[p.b].name.c_str(), p.overlap, p.rms_mm,
                  p.weakest_ratio);
    }
    return t;
  }();
  return *t;
}

// RMS distance (mm) of the scans' points, each scan placed in the scene by its pose, from the true
// surfaces nearest them; every 5th point.
double rmsToSceneMm(const Tank& t, const std::vector<Rigid3>& scene_T_scan,
                    const std::vector<size_t>& which) {
  const sim::SceneDistance distance(t.scene);
  double sum = 0.0;
  size_t n = 0;
  for (const size_t i : which) {
    for (size_t k = 0; k < t.scans[i].points.size(); k += 5, ++n) {
      sum += std::pow(distance.nearest(scene_T_scan[i] * t.scans[i].points[k]).distance_m, 2);
    }
  }
  return 1e3 * std::sqrt(sum / static_cast<double>(n));
}

TEST(ScanRegistration, TheTanksThreeStaticScansFromRoughPosesLandOnTheTruth) {
  const Tank& t = tank();
  std::printf("three static scans of %zu, %zu, %zu points registered in %.1f s\n",
              t.scans[0].points.size(), t.scans[1].points.size(), t.scans[2].points.size(),
              t.seconds);
  std::vector<Rigid3> registered;
  for (size_t i = 0; i < t.scans.size(); ++i) {
    ASSERT_TRUE(t.result.registered[i]) << t.scans[i].name << ": " << t.result.why_not[i];
    registered.push_back(t.truth[0] * t.result.poses[i]);
    const Rigid3 d = t.truth[i].inverse() * registered[i];
    const double deg = radToDeg(Eigen::AngleAxisd(d.linear()).angle());
    const double mm = 1e3 * (registered[i].translation() - t.truth[i].translation()).norm();
    std::printf("%s: %.3f mm, %.4f deg from the truth\n", t.scans[i].name.c_str(), mm, deg);
    EXPECT_LT(mm, 0.5) << t.scans[i].name;
    EXPECT_LT(deg, 0.02) << t.scans[i].name;
  }
  // The merged cloud as close to the truth as the scans placed at their true poses, each alone.
  const double merged = rmsToSceneMm(t, registered, {0, 1, 2});
  const double at_truth = rmsToSceneMm(t, t.truth, {0, 1, 2});
  std::printf("merged RMS to the true surfaces %.3f mm; at the true poses %.3f mm; scans alone",
              merged, at_truth);
  double single = 0.0;
  for (size_t i = 0; i < t.scans.size(); ++i) {
    const double alone = rmsToSceneMm(t, t.truth, {i});
    single = std::max(single, alone);
    std::printf(" %.3f", alone);
  }
  std::printf(" mm\n");
  EXPECT_LT(merged, 1.1 * at_truth);
  EXPECT_LT(merged, 1.1 * single);
  // The measure can fail: the second scan a millimetre and a fiftieth of a degree off.
  std::vector<Rigid3> wrong = t.truth;
  wrong[1] = offBy(wrong[1], 0.02, {0, 0, 1}, 0.001, {1, 0, 0});
  EXPECT_GT(rmsToSceneMm(t, wrong, {1}), 1.1 * rmsToSceneMm(t, t.truth, {1}));
}

// The tank's own surfaces as a mesh (scene_mesh), written as STL and read back: a scan scored
// against it as compare_to_reference scores it agrees with the scene's exact distances, point by
// point, to within the tessellation's tolerance.
TEST(ScanRegistration, TheTanksSceneAsAMeshScoresAScanAsTheSceneDoes) {
  const Tank& t = tank();
  const std::string path = testing::TempDir() + "/tank_clear_scene.stl";
  sim::saveStlFile(sim::sceneMesh(t.scene, 2e-5, 20.0), path);
  const sim::Mesh mesh = sim::loadMeshFile(path);
  std::remove(path.c_str());
  const sim::MeshDistance to_mesh(mesh);
  const sim::SceneDistance to_scene(t.scene);
  double worst = 0.0, sum_mesh = 0.0, sum_scene = 0.0;
  size_t n = 0, negative = 0;
  for (size_t k = 0; k < t.scans[0].points.size(); k += 20, ++n) {
    const Point3 p = t.truth[0] * t.scans[0].points[k];
    const double d = to_mesh.signedDistance(p, 0.05);
    const double e = to_scene.nearest(p).distance_m;
    ASSERT_TRUE(std::isfinite(d)) << p.transpose();
    worst = std::max(worst, std::abs(std::abs(d) - e));
    sum_mesh += d * d;
    sum_scene += e * e;
    if (d < 0) ++negative;
  }
  const double rms_mesh = 1e3 * std::sqrt(sum_mesh / n), rms_scene = 1e3 * std::sqrt(sum_scene / n);
  std::printf("%zu triangles; %zu points: RMS %.4f mm to the mesh, %.4f mm to the scene, worst "
              "difference %.4f mm; %.1f %% inside\n", mesh.triangles.size(), n, rms_mesh,
              rms_scene, 1e3 * worst, 100.0 * negative / n);
  EXPECT_LT(worst, 2.5e-5);
  EXPECT_NEAR(rms_mesh, rms_scene, 0.01 * rms_scene);
  // The noise falls on both sides: the mesh faces outward.
  EXPECT_GT(negative, n / 4);
  EXPECT_LT(negative, 3 * n / 4);
  sim::Scene with_target = t.scene;
  with_target.objects.push_back(sim::SceneObject());
  with_target.objects.back().type = sim::SceneObject::Type::kTarget;
  with_target.objects.back().label = "objects[99] (target)";
  EXPECT_THROW(sim::sceneMesh(with_target, 2e-5, 20.0), std::invalid_argument);
}

// From rough starting poses: each of the nine that move starts 5 degrees about a random axis and
// 1 cm off where the registration from no pose put it (the default gate, a tenth of the bunny's
// size, covers that), and lands on the mesh as well.
TEST(ScanRegistration, TheBunnysTenScansFromRoughPosesLieOnTheReferenceMesh) {
  SCANNER_NEEDS_REAL_DATA(realData("stanford_bunny"));
  const Bunny& b = bunny();
  std::vector<RegistrationScan> scans = b.scans;
  std::mt19937 random(5);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (size_t i = 1; i < scans.size(); ++i) {
    const Vector3 axis(unit(random), unit(random), unit(random));
    const Vector3 along(unit(random), unit(random), unit(random));
    scans[i].initial = offBy(b.result.poses[i], 5.0, axis, 0.01, along);
  }
  const ScanRegistrationResult r = registerScans(scans);
  double worst = 0.0;
  for (size_t i = 0; i < scans.size(); ++i) {
    ASSERT_TRUE(r.registered[i]) << scans[i].name << ": " << r.why_not[i];
    const double median = medianToMeshMm(b, i, r.poses[i]);
    const double start = medianToMeshMm(b, i, scans[i].initial.value_or(Rigid3::Identity()));
    std::printf("%-13s from %.2f mm at its rough pose to %.4f mm\n", scans[i].name.c_str(), start,
                median);
    if (i > 0) {
      EXPECT_GT(start, 1.0) << scans[i].name;  // the rough pose is off the mesh
    }
    worst = std::max(worst, median);
  }
  EXPECT_LT(worst, 0.12);  // 0.0989 mm (ear_back) measured
}

// The towing tank's corridor: two static scans 3 m apart along it, the second from 10 degrees and
// 0.2 m off. Its walls and floor fix everything but a slide along the tank; what fixes that (the
// crate, the pipe's end, the gap in the wall) is a small part of the overlap, and ICP stops 0.18 m
// along the tank. That pair is named with its slide and the scan left out, not placed on a guess.
// From the true pose with a 2 cm gate (a navigation's pose) it is registered, within millimetres.
TEST(ScanRegistration, TheCorridorsSlideIsNamedNotGuessed) {
  const std::string config = std::string(SCANNER_SOURCE_DIR) + "/config";
  const sim::Scene scene = sim::loadScene(config + "/scenes/towing_tank.yaml");
  const sim::RigConfig rig = sim::loadRig(config + "/sim_rig.yaml");
  const sim::Renderer renderer(scene, rig);
  std::vector<Rigid3> truth(2, Rigid3::Identity());
  truth[0].translation() = Vector3(1.5, 0.0, 0.0);
  truth[1].translation() = Vector3(4.5, 0.0, 0.0);
  truth[1].linear() = Eigen::AngleAxisd(degToRad(20.0), Vector3::UnitZ()).toRotationMatrix();
  std::vector<RegistrationScan> scans(2);
  for (size_t i = 0; i < 2; ++i) {
    scans[i].name = "corridor_" + std::to_string(i) + ".ply";
    scans[i].points = staticScan(renderer, rig, truth[i], 21u + static_cast<unsigned>(i));
  }
  const auto report = [](const char* start, const ScanRegistrationResult& r) {
    for (const PairRegistration& p : r.pairs) {
      std::printf("from %s: overlap %.3f, rms %.3f mm, weakest %s; %s\n", start, p.overlap,
                  p.rms_mm, weakestDirectionText(p).c_str(), p.used ? "used" : p.why_not.c_str());
    }
  };
  scans[1].initial = offBy(truth[0].inverse() * truth[1], 10.0, {0.2, 0.3, 1.0}, 0.2, {1, -1, 0.3});
  const ScanRegistrationResult rough = registerScans(scans);
  report("10 degrees and 0.2 m off", rough);
  EXPECT_FALSE(rough.registered[1]);
  EXPECT_NE(rough.why_not[1].find("fixes only 5 of the 6 directions"), std::string::npos)
      << rough.why_not[1];
  EXPECT_NE(rough.why_not[1].find("a slide along"), std::string::npos) << rough.why_not[1];
  ASSERT_EQ(rough.pairs.size(), 1u);
  EXPECT_GT(std::abs(rough.pairs[0].weakest[3]), 0.95);  // along the tank, in corridor_0's frame

  scans[1].initial = truth[0].inverse() * truth[1];
  RegistrationOptions near;
  near.max_offset_m = 0.02;
  const ScanRegistrationResult good = registerScans(scans, near);
  report("the true pose", good);
  ASSERT_TRUE(good.registered[1]) << good.why_not[1];
  const Rigid3 e = (truth[0] * good.poses[1]).inverse() * truth[1];
  std::printf("from the true pose: %.1f mm and %.4f deg from it\n", 1e3 * e.translation().norm(),
              radToDeg(Eigen::AngleAxisd(e.linear()).angle()));
  EXPECT_LT(e.translation().norm(), 0.01);
  EXPECT_LT(radToDeg(Eigen::AngleAxisd(e.linear()).angle()), 0.01);
}

// 3DTK's own convention: the pose file's degrees about x, y, z as EulerToMatrix4 builds its
// column-major matrix; the points in centimetres; the no-returns and config.ini's clipping out.
TEST(ScanFiles, A3dtkScanIsReadInMetresWithItsPoseAs3dtkAppliesIt) {
  SCANNER_NEEDS_REAL_DATA(realData("3dtk_scans"));
  const ScanFile f = loadScanFile(kReal + "/3dtk_scans/scan001.3d");
  EXPECT_EQ(f.format, "3DTK");
  EXPECT_EQ(f.points.size() + f.dropped, 81360u);
  EXPECT_GT(f.dropped, 1000u);  // no-returns (3276.7 cm) and points nearer than 48 cm
  for (const Point3& p : f.points) {
    ASSERT_LT(p.norm(), 32.77);
    ASSERT_GT(p.norm(), 0.479);
  }
  ASSERT_TRUE(f.own_pose.has_value());
  // scan001.pose: -3.10605 -7.50803 156.917 / 1.35694 -0.852409 -0.56224
  const double x = degToRad(1.35694), y = degToRad(-0.852409), z = degToRad(-0.56224);
  const double sx = std::sin(x), cx = std::cos(x), sy = std::sin(y), cy = std::cos(y),
               sz = std::sin(z), cz = std::cos(z);
  // EulerToMatrix4's entries 0..10, column-major: column 0 = (cy cz, sx sy cz + cx sz, ...).
  Eigen::Matrix3d r;
  r << cy * cz, -cy * sz, sy,
       sx * sy * cz + cx * sz, -sx * sy * sz + cx * cz, -sx * cy,
       -cx * sy * cz + sx * sz, cx * sy * sz + sx * cz, cx * cy;
  EXPECT_LT((f.own_pose->linear() - r).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.own_pose->translation() - Vector3(-0.0310605, -0.0750803, 1.56917)).norm(), 1e-12);
}

// Points on one plane: the second scan's overlap fixes only three directions (it may slide and
// turn in the plane), so it is named and left out; a third far away overlaps nothing.
TEST(ScanRegistration, AScanThatCannotBeRegisteredIsNamedWithTheReason) {
  std::mt19937 random(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.0002);
  const auto plane = [&](double cx) {
    RegistrationScan s;
    for (int i = 0; i < 4000; ++i) s.points.emplace_back(cx + u(random), u(random), noise(random));
    s.initial = Rigid3::Identity();
    return s;
  };
  std::vector<RegistrationScan> scans = {plane(0.0), plane(0.2), plane(0.0)};
  scans[0].name = "wall_a";
  scans[1].name = "wall_b";
  scans[2].name = "far_away";
  scans[2].initial->translation() = Vector3(30.0, 0.0, 0.0);
  const ScanRegistrationResult r = registerScans(scans);
  EXPECT_TRUE(r.registered[0]);
  EXPECT_FALSE(r.registered[1]);
  EXPECT_NE(r.why_not[1].find("fixes only 3 of the 6 directions"), std::string::npos) << r.why_not[1];
  EXPECT_FALSE(r.registered[2]);
  EXPECT_NE(r.why_not[2].find("overlaps no other scan"), std::string::npos) << r.why_not[2];
}

TEST(ScanRegistration, BadScansAreRefusedNamingThem) {
  RegistrationScan a, b;
  a.name = "a.ply";
  b.name = "b.ply";
  for (int i = 0; i < 200; ++i) {
    a.points.emplace_back(i * 0.01, 0.0, 0.0);
    b.points.emplace_back(i * 0.01, 0.1, 0.0);
  }
  EXPECT_THROW(registerScans({a}), std::invalid_argument);
  b.points[17].y() = std::nan("");
  try {
    registerScans({a, b});
    ADD_FAILURE() << "a NaN point was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'b.ply' has a point that is not finite"), std::string::npos)
        << e.what();
  }
  RegistrationScan empty;
  empty.name = "empty.ply";
  EXPECT_THROW(registerScans({a, empty}), std::invalid_argument);
  EXPECT_THROW(loadScanFile(kReal + "/3dtk_scans/config.ini"), std::runtime_error);
  EXPECT_THROW(loadScanFile(kReal + "/stanford_bunny/scans/UPSTREAM_README"), std::runtime_error);
}

}  // namespace
}  // namespace scanner
