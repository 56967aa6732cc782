// Correcting a mobile scan's path from its own overlap (core/trajectory_optimization.h), on the
// towing tank's geometry: each frame's line is traced from the projector into the scene where the
// base truly stood (Renderer::laserLineOnScene, no image), kept where the camera sees it, given
// a little noise, and placed where the navigation (with the errors) and the nominal mount
// say the base stood. One shared fixture: one scan, one solve, every assertion on it.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "scanner/core/geometry.h"
#include "scanner/core/trajectory_optimization.h"
#include "scanner/sim/navigation_model.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/trajectory.h"
#include "../support/seen_laser_line.h"

namespace scanner {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";
constexpr double kFrameRate_hz = 20.0;
constexpr double kJoint_rad = kPi / 2;  // looking to the left, at the wall

// The navigation's pose at t, interpolated between its samples as tf does.
Rigid3 navigationAt(const std::vector<sim::NavigationSample>& nav, double t) {
  size_t k = 0;
  while (k + 2 < nav.size() && nav[k + 1].t_s <= t) ++k;
  const double a = std::clamp((t - nav[k].t_s) / (nav[k + 1].t_s - nav[k].t_s), 0.0, 1.0);
  const Eigen::Quaterniond q0(nav[k].odom_T_vehicle.linear()), q1(nav[k + 1].odom_T_vehicle.linear());
  Rigid3 pose = Rigid3::Identity();
  pose.linear() = q0.slerp(a, q1).toRotationMatrix();
  pose.translation() = (1 - a) * nav[k].odom_T_vehicle.translation() +
                       a * nav[k + 1].odom_T_vehicle.translation();
  return pose;
}

struct Fixture {
  sim::Scene scene;
  sim::Trajectory truth;
  MobileScan scan;
  std::vector<PathPose> true_path;
  TrajectoryOptimizationResult result;
};

// A 3 m tow past the pipe's end, the crate and into the opening of the wall: its body's yaw
// wobble, the navigation's clock ahead of the camera's by time_offset_s, and the solve's options.
std::unique_ptr<Fixture> makeFixture(double wobble_deg, double time_offset_s,
                                     const TrajectoryOptimizationOptions& options) {
  auto f = std::make_unique<Fixture>();
  f->scene = sim::loadScene(kConfig + "/scenes/towing_tank.yaml");
  const sim::RigConfig rig = sim::loadRig(kConfig + "/sim_rig.yaml");
  f->truth = sim::parseTrajectory(
      "type: linear\nstart: [2.5, 0, 0]\nend: [5.5, 0, 0]\nspeed_m_s: 0.1\n"
      "sway_m: {amplitude: 0.02, period_s: 12.0}\n"
      "yaw_wobble_deg: {amplitude: " + std::to_string(wobble_deg) + ", period_s: 9.0}\n"
      "mount: {translation_m: [0, 0, -0.3], rpy_deg: [0, 0, 0]}\n"
      "boresight_error_deg: [1.0, 1.0, 1.0]\n",
      "test trajectory");
  sim::NavigationErrors errors =
      sim::loadNavigationErrors(kConfig + "/navigation/dvl_ins_issue17.yaml");
  errors.time_offset_s = time_offset_s;
  const std::vector<sim::NavigationSample> nav = sim::navigationSamples(f->truth, errors);
  const sim::Renderer renderer(f->scene, rig);
  const Rigid3 base_T_camera = renderer.baseTCamera(kJoint_rad);
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 0.0003);
  f->scan.vehicle_T_base = f->truth.nominal_mount;
  const int frames = static_cast<int>(f->truth.durationS() * kFrameRate_hz);
  for (int k = 0; k < frames; ++k) {
    const double t = k / kFrameRate_hz + 0.0002;
    const int laser = rig.lasers[static_cast<size_t>(k % 2)].laser.id;
    sim::FrameSpec spec;
    spec.joint_angle_rad = kJoint_rad;
    spec.scene_T_base = f->truth.odomTScannerBase(t);
    // Kept where the camera sees it: its pixel's ray meets the scene there first.
    const std::vector<Point3> seen = test_support::seenLaserLine(renderer, spec, laser, 400);
    // The sample stamped t measured the vehicle at t - time_offset_s.
    const Rigid3 placed_base = navigationAt(nav, t - time_offset_s) * f->truth.nominal_mount;
    PlacedFrame frame;
    frame.time_s = t;
    frame.joint_angle_rad = kJoint_rad;
    frame.base_T_camera = placed_base * base_T_camera;
    for (const Point3& q : seen) {
      const Point3 measured = q + Vector3(noise(random), noise(random), noise(random));
      const Point3 world = frame.base_T_camera * measured;
      ScanPoint p;
      p.x = static_cast<float>(world.x());
      p.y = static_cast<float>(world.y());
      p.z = static_cast<float>(world.z());
      p.laser_id = laser;
      p.time = t;
      f->scan.points.push_back(p);
      ++frame.points;
    }
    f->scan.frames.push_back(frame);
    f->scan.path.push_back({t, placed_base});
    f->true_path.push_back({t, spec.scene_T_base});
  }
  f->result = optimizeTrajectory(f->scan, options);
  std::printf("%s", toText(f->result).c_str());
  return f;
}

// The reference tow's half-degree wobble, the navigation on the camera's clock.
const Fixture& fixture() {
  static const std::unique_ptr<Fixture> f = makeFixture(0.5, 0.0, {});
  return *f;
}

// A body that yaws 5 degrees, the navigation stamped 40 ms late; the solve told the
// navigation's stated walks (config/navigation/dvl_ins_issue17.yaml) and asked for the offset.
const Fixture& weavingFixture() {
  static const std::unique_ptr<Fixture> f = [] {
    TrajectoryOptimizationOptions o;
    o.estimate_time_offset = true;
    o.position_walk_m_per_sqrt_s = 0.0005;
    o.heading_walk_deg_per_sqrt_s = 0.01;
    o.attitude_walk_deg_per_sqrt_s = 0.005;
    return makeFixture(5.0, 0.04, o);
  }();
  return *f;
}

// RMS distance of a cloud's points, moved by `fit`, from the true surfaces nearest them, mm.
double nearestRmsMm(const sim::Scene& scene, const std::vector<ScanPoint>& cloud,
                    const Rigid3& fit = Rigid3::Identity()) {
  const sim::SceneDistance distance(scene);
  double sum = 0.0;
  for (const ScanPoint& p : cloud) {
    sum += std::pow(distance.nearest(fit * Point3(p.x, p.y, p.z)).distance_m, 2);
  }
  return 1e3 * std::sqrt(sum / cloud.size());
}

// The overlap sees the path's shape: the scan's errors, the boresight's degree and the
// navigation's drift, are taken out but for where the scan stands and how it is turned as a
// whole (the heading bias turns the path and the views alike, which no overlap can see).
TEST(TrajectoryOptimization, TheOverlapCorrectsThePathsShape) {
  const Fixture& f = fixture();
  ASSERT_GT(f.scan.points.size(), 50000u);
  ASSERT_GT(f.result.pairs, 1000u);
  const PathError before = pathError(f.scan.path, f.true_path, true);
  const PathError after = pathError(f.result.path, f.true_path, true);
  const PathError as_is = pathError(f.result.path, f.true_path);
  std::printf("path error, rigidly aligned: before %.2f mm / %.4f deg RMS, after %.2f mm / %.4f "
              "deg RMS (as it stands after: %.2f mm / %.4f deg)\n",
              1e3 * before.position_rms_m, before.attitude_rms_deg, 1e3 * after.position_rms_m,
              after.attitude_rms_deg, 1e3 * as_is.position_rms_m, as_is.attitude_rms_deg);
  EXPECT_GT(before.attitude_rms_deg, 0.5);
  EXPECT_LT(after.position_rms_m, 0.5 * before.position_rms_m);
  EXPECT_LT(after.attitude_rms_deg, 0.5 * before.attitude_rms_deg);
  EXPECT_LT(f.result.final_rms_mm, 0.1 * f.result.initial_rms_mm);
  // The scale error (the navigation reads 2 % fast) is seen along the pipe and the crate.
  EXPECT_NEAR(f.result.scale_error, 0.02, 0.005);
}

TEST(TrajectoryOptimization, TheCorrectedCloudHasTheTrueSurfacesShape) {
  const Fixture& f = fixture();
  const double before = nearestRmsMm(f.scene, f.scan.points, alignPath(f.scan.path, f.true_path));
  const double after = nearestRmsMm(f.scene, f.result.points, alignPath(f.result.path, f.true_path));
  std::printf("cloud RMS to the nearest true surface, rigidly aligned: before %.2f mm, after "
              "%.2f mm\n", before, after);
  EXPECT_LT(after, 0.3 * before);
  // A measure that a wrong cloud fails: the corrected points moved 1 cm off.
  std::vector<ScanPoint> off = f.result.points;
  for (ScanPoint& p : off) p.y += 0.01f;
  EXPECT_GT(nearestRmsMm(f.scene, off, alignPath(f.result.path, f.true_path)), after + 3.0);
}

// The mount's pitch and yaw turn what one laser sees against what the other saw from elsewhere;
// the heading bias turns everything alike, and the report must say the overlap cannot see it.
TEST(TrajectoryOptimization, TheMountIsFoundAndTheReportSaysWhatTheOverlapCannotSee) {
  const Fixture& f = fixture();
  const Vector3 left = rpyDegOf(f.result.vehicle_T_base.linear().transpose() *
                                f.truth.trueMount().linear());
  std::printf("mount error after (roll, pitch, yaw): %.3f %.3f %.3f deg\n", left.x(), left.y(),
              left.z());
  EXPECT_LT(std::abs(left.y()), 0.06);
  EXPECT_LT(std::abs(left.z()), 0.06);
  EXPECT_FALSE(f.result.heading_bias.observed())
      << f.result.heading_bias.posterior_sigma << " of " << f.result.heading_bias.prior_sigma;
  EXPECT_TRUE(f.result.mount[1].observed());
  EXPECT_TRUE(f.result.mount[2].observed());
  ASSERT_FALSE(f.result.stretches.empty());
  size_t pairs = 0;
  for (const StretchReport& s : f.result.stretches) pairs += s.pairs;
  EXPECT_EQ(pairs, f.result.pairs);
}

// The turns of a weaving body observe what a straight tow cannot: the time offset between camera
// and navigation (where the path turns, the pose of the wrong moment is turned wrong) and the
// mount's roll about the path.
TEST(TrajectoryOptimization, AWeavingTowObservesTheTimeOffsetAndTheMountsRoll) {
  const Fixture& f = weavingFixture();
  ASSERT_TRUE(f.result.time_offset_estimated);
  std::printf("time offset %.2f ms +- %.2f (true 40 ms)\n", 1e3 * f.result.time_offset_s,
              1e3 * f.result.time_offset.posterior_sigma);
  EXPECT_NEAR(f.result.time_offset_s, 0.04, 0.01);
  EXPECT_TRUE(f.result.time_offset.observed());
  const Vector3 left = rpyDegOf(f.result.vehicle_T_base.linear().transpose() *
                                f.truth.trueMount().linear());
  std::printf("mount error after (roll, pitch, yaw): %.3f %.3f %.3f deg\n", left.x(), left.y(),
              left.z());
  EXPECT_LT(left.cwiseAbs().maxCoeff(), 0.1);
  // Held, the offset is not estimated: it stays 0, and the reference tow's fixture says so.
  EXPECT_FALSE(fixture().result.time_offset_estimated);
  EXPECT_EQ(fixture().result.time_offset_s, 0.0);
}

}  // namespace
}  // namespace scanner
