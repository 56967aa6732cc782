// The simulated vehicle's path (sim/trajectory.h): a straight tow at constant speed with a towed
// body's sway and yaw wobble, smooth waypoints, the mount's boresight error, and files that are
// refused with a message naming what is wrong.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/navigation_model.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/trajectory.h"

namespace scanner {
namespace sim {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

double angleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return radToDeg(Eigen::AngleAxisd(a.transpose() * b).angle());
}

// The towing tank's file: 8 m at 0.1 m/s is 80 s; along x the vehicle moves at the speed, and
// across it sways by at most the amplitude, back on the line at every half period.
TEST(Trajectory, ALinearTowMovesAtItsSpeedAndSwaysAboutTheLine) {
  const Trajectory tr = loadTrajectory(kConfig + "/trajectories/towing_tank_linear.yaml");
  ASSERT_EQ(tr.type, Trajectory::Type::kLinear);
  EXPECT_NEAR(tr.durationS(), 80.0, 1e-9);
  double max_sway = 0.0;
  for (double t = 0.0; t <= 80.0; t += 0.25) {
    const Rigid3 pose = tr.odomTVehicle(t);
    EXPECT_NEAR(pose.translation().x(), 0.1 * t, 1e-9) << t;
    EXPECT_NEAR(pose.translation().z(), 0.0, 1e-12) << t;
    max_sway = std::max(max_sway, std::abs(pose.translation().y()));
    const double yaw = radToDeg(std::atan2(pose.linear()(1, 0), pose.linear()(0, 0)));
    EXPECT_NEAR(yaw, 0.5 * std::sin(2 * kPi * t / 9.0), 1e-9) << t;
  }
  EXPECT_NEAR(max_sway, 0.02, 1e-4);
  EXPECT_NEAR(tr.odomTVehicle(6.0).translation().y(), 0.0, 1e-12);   // half a period
  EXPECT_NEAR(tr.odomTVehicle(3.0).translation().y(), 0.02, 1e-12);  // a quarter
  // Held at the ends.
  EXPECT_TRUE(tr.odomTVehicle(-5.0).isApprox(tr.odomTVehicle(0.0)));
  EXPECT_TRUE(tr.odomTVehicle(100.0).isApprox(tr.odomTVehicle(80.0)));
  // The true mount is the nominal one turned by the boresight error, 1 degree about each axis.
  EXPECT_NEAR(angleDeg(tr.trueMount().linear(), tr.nominal_mount.linear()),
              radToDeg(Eigen::AngleAxisd(rigidFromRpyDeg(Vector3::Zero(), Vector3(1, 1, 1))
                                             .linear())
                           .angle()),
              1e-9);
  EXPECT_TRUE(tr.trueMount().translation().isApprox(Vector3(0, 0, -0.3)));
  EXPECT_TRUE(tr.odomTScannerBase(10.0).isApprox(tr.odomTVehicle(10.0) * tr.trueMount()));
}

// Waypoints: passed through at their times, and smooth between them (the velocity has no jump
// at a waypoint), a yaw across +-180 degrees turning the short way.
TEST(Trajectory, WaypointsArePassedAtTheirTimesAndJoinedSmoothly) {
  const Trajectory tr = parseTrajectory(R"(
type: waypoints
waypoints:
  - {t: 0, position: [0, 0, 0], rpy_deg: [0, 0, 170]}
  - {t: 10, position: [1, 0.5, 0], rpy_deg: [0, 0, -170]}
  - {t: 25, position: [2, 0, -0.5], rpy_deg: [0, 5, -160]}
  - {t: 30, position: [2.5, -0.2, -0.5]}
)", "waypoints test");
  EXPECT_NEAR(tr.durationS(), 30.0, 1e-12);
  for (const Waypoint& w : tr.waypoints) {
    EXPECT_TRUE(tr.odomTVehicle(w.t_s).translation().isApprox(w.position, 1e-9)) << w.t_s;
  }
  const double h = 1e-4;
  for (const double t : {10.0, 25.0}) {
    const Vector3 before = (tr.odomTVehicle(t).translation() - tr.odomTVehicle(t - h).translation()) / h;
    const Vector3 after = (tr.odomTVehicle(t + h).translation() - tr.odomTVehicle(t).translation()) / h;
    EXPECT_LT((before - after).norm(), 1e-3) << t;
  }
  // Halfway between yaw 170 and -170 the vehicle heads 180, not 0.
  const Rigid3 mid = tr.odomTVehicle(5.0);
  EXPECT_LT(std::abs(std::abs(radToDeg(std::atan2(mid.linear()(1, 0), mid.linear()(0, 0)))) - 180.0), 5.0);
}

// A scanner on a vehicle sees the scene in its frame (odom) from where the vehicle has carried
// it: rendered with its base at a pose, the frame is the one a static scanner renders of the
// scene moved the other way, pixel for pixel.
TEST(Trajectory, AScannerCarriedToAPoseSeesWhatAStaticOneSeesOfTheSceneMovedBack) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig.yaml");
  const Rigid3 odom_T_base = rigidFromRpyDeg(Vector3(0.3, -0.2, 0.05), Vector3(0, 0, 12));
  const Rigid3 back = odom_T_base.inverse();
  auto vec = [](const Vector3& v) {
    std::ostringstream out;
    out << std::setprecision(17) << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
    return out.str();
  };
  auto sceneText = [&](const Rigid3& t) {
    return "medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
           "ambient: [0.02, 0.03, 0.04]\n"
           "objects:\n"
           "  - {type: plane, point: " + vec(t * Point3(0, 0, -1.0)) + ", normal: " +
           vec(t.linear() * Vector3(0, 0, 1)) + ", albedo: [0.4, 0.4, 0.4]}\n"
           "  - {type: plane, point: " + vec(t * Point3(2.0, 0, 0)) + ", normal: " +
           vec(t.linear() * Vector3(-1, 0, 0)) + ", albedo: [0.7, 0.7, 0.7]}\n"
           "  - {type: sphere, center: " + vec(t * Point3(1.2, 0.3, -0.2)) +
           ", radius: 0.15, albedo: [0.8, 0.8, 0.8]}\n";
  };
  const Scene in_odom = parseScene(sceneText(Rigid3::Identity()), "odom scene", kConfig);
  const Scene moved_back = parseScene(sceneText(back), "moved back", kConfig);
  FrameSpec carried;
  carried.joint_angle_rad = degToRad(20.0);
  carried.lasers_on = {rig.lasers.front().laser.id};
  carried.scene_T_base = odom_T_base;
  FrameSpec fixed = carried;
  fixed.scene_T_base = Rigid3::Identity();
  const cv::Mat a = Renderer(in_odom, rig).render(carried, PixelFormat::kBgr8, 3, false);
  const cv::Mat b = Renderer(moved_back, rig).render(fixed, PixelFormat::kBgr8, 3, false);
  ASSERT_EQ(a.size(), b.size());
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  double worst = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1.0);  // rounding
  EXPECT_GT(cv::norm(a, Renderer(in_odom, rig).render(fixed, PixelFormat::kBgr8, 3, false),
                     cv::NORM_L1),
            1000.0);  // and the pose matters
}

// The towing tank loads, and holds what the tow passes: the wall either side of its opening, the
// objects 1.2 to 2 m to the left of the path.
TEST(Trajectory, TheTowingTankHoldsItsWallAndObjects) {
  const Scene tank = loadScene(kConfig + "/scenes/towing_tank.yaml");
  std::vector<std::string> names;
  for (const SceneObject& o : tank.objects) names.push_back(o.name);
  for (const char* want : {"floor", "wall_left_a", "wall_left_b", "pipe", "crate", "ball", "timber"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  }
}

void expectRefused(const std::string& yaml, const std::string& says) {
  try {
    parseTrajectory(yaml, "bad.yaml");
    ADD_FAILURE() << "accepted: " << yaml;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
  }
}

TEST(Trajectory, BadFilesAreRefusedNamingWhatIsWrong) {
  const std::string line = "start: [0, 0, 0]\nend: [8, 0, 0]\n";
  expectRefused("type: linear\n" + line + "speed_m_s: 0.1\nspeed: 2\n", "speed");
  expectRefused("type: linear\n" + line, "speed_m_s");
  expectRefused("type: linear\n" + line + "speed_m_s: 0\n", "speed_m_s");
  expectRefused("type: spiral\n", "type");
  expectRefused("type: linear\nstart: [1, 1, 1]\nend: [1, 1, 1]\nspeed_m_s: 0.1\n", "same point");
  expectRefused("type: linear\n" + line + "speed_m_s: 0.1\nsway_m: {amplitude: 0.1}\n", "period_s");
  expectRefused("type: waypoints\nwaypoints:\n  - {t: 0, position: [0, 0, 0]}\n", "at least two");
  expectRefused("type: waypoints\nwaypoints:\n  - {t: 0, position: [0, 0, 0]}\n"
                "  - {t: 0, position: [1, 0, 0]}\n", "time order");
  expectRefused("type: waypoints\nwaypoints:\n  - {t: 0, position: [0, 0, 0], heading: 3}\n"
                "  - {t: 1, position: [1, 0, 0]}\n", "heading");
  expectRefused("type: waypoints\nwaypoints:\n  - {t: 2, position: [0, 0, 0]}\n"
                "  - {t: 3, position: [1, 0, 0]}\n", "t must be 0");
}

// The navigation's dead reckoning: without errors it is the truth; a velocity 2 % high puts the
// end of the 8 m tow 16 cm long, a heading 0.5 degrees off puts it 7 cm to the side; and the
// random walks are the same for the same seed.
TEST(NavigationModel, DeadReckoningCarriesEachErrorAsStated) {
  Trajectory tow = loadTrajectory(kConfig + "/trajectories/towing_tank_linear.yaml");
  NavigationErrors none;
  const std::vector<NavigationSample> exact = navigationSamples(tow, none);
  ASSERT_EQ(exact.size(), 4001u);  // 80 s at 50 Hz, both ends
  double worst = 0;
  for (const NavigationSample& s : exact) {
    worst = std::max(worst, (s.odom_T_vehicle.translation() -
                             tow.odomTVehicle(s.t_s).translation()).norm());
    EXPECT_LT(angleDeg(s.odom_T_vehicle.linear(), tow.odomTVehicle(s.t_s).linear()), 1e-9);
  }
  EXPECT_LT(worst, 1e-9);
  tow.sway_m = Wobble();  // a straight line, for exact figures
  tow.yaw_wobble_deg = Wobble();
  NavigationErrors scale;
  scale.velocity_scale_error = 0.02;
  const Vector3 long_end = navigationSamples(tow, scale).back().odom_T_vehicle.translation();
  EXPECT_NEAR(long_end.x(), 8.16, 1e-9);
  EXPECT_NEAR(long_end.y(), 0.0, 1e-9);
  NavigationErrors bias;
  bias.heading_bias_deg = 0.5;
  const NavigationSample side = navigationSamples(tow, bias).back();
  EXPECT_NEAR(side.odom_T_vehicle.translation().y(), 8.0 * std::sin(degToRad(0.5)), 1e-9);
  EXPECT_NEAR(angleDeg(side.odom_T_vehicle.linear(), tow.odomTVehicle(80.0).linear()), 0.5, 1e-9);
  EXPECT_NEAR(side.velocity_m_s.norm(), 0.1, 1e-9);
  const NavigationErrors file = loadNavigationErrors(kConfig + "/navigation/dvl_ins_issue17.yaml");
  const std::vector<NavigationSample> a = navigationSamples(tow, file), b = navigationSamples(tow, file);
  EXPECT_TRUE(a.back().odom_T_vehicle.isApprox(b.back().odom_T_vehicle));
  NavigationErrors other = file;
  other.seed = 2;
  EXPECT_FALSE(navigationSamples(tow, other).back().odom_T_vehicle.isApprox(a.back().odom_T_vehicle));
  std::printf("the issue's navigation errors over the 8 m tow: the end %.3f m off\n",
              (a.back().odom_T_vehicle.translation() - tow.odomTVehicle(80.0).translation()).norm());
}

TEST(NavigationModel, BadErrorFilesAreRefusedNamingTheKey) {
  for (const auto& [yaml, says] : std::vector<std::pair<std::string, std::string>>{
           {"rate_hz: 50\nscale_error: 0.02\n", "scale_error"},
           {"heading_walk_deg_per_sqrt_s: -1\n", "heading_walk_deg_per_sqrt_s"},
           {"rate_hz: 0\n", "rate_hz"}}) {
    try {
      parseNavigationErrors(yaml, "nav.yaml");
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace sim
}  // namespace scanner
