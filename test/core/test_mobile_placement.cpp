// A mobile scan's placement (docs/design.md, "Mobile mapping"): the navigation's stream watched
// for what tf2 would interpolate over (core/navigation_watch.h), frames placed in the world with
// the base's pose at their moment, late, missing or faulty navigation counted and left out
// (core/frame_placement.h), and the trajectory file beside the cloud (core/scan_frames.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "scanner/core/frame_placement.h"
#include "scanner/core/geometry.h"
#include "scanner/core/navigation_watch.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/stage_settings.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

// 50 Hz along x at 0.1 m/s, from t0 to t1.
void feed(NavigationWatch* watch, double t0, double t1, double x_offset = 0.0) {
  for (double t = t0; t <= t1 + 1e-9; t += 0.02) watch->add(t, Point3(0.1 * t + x_offset, 0, 0));
}

TEST(NavigationWatch, AStreamWithoutFaultsCoversItsSpanAndMakesLaterFramesWait) {
  NavigationWatch watch;
  EXPECT_EQ(watch.at(1.0), NavigationWatch::Query::kWait);  // nothing yet
  feed(&watch, 1.0, 3.0);
  EXPECT_EQ(watch.at(0.99), NavigationWatch::Query::kBefore);
  EXPECT_EQ(watch.at(2.011), NavigationWatch::Query::kOk);
  EXPECT_EQ(watch.at(3.01), NavigationWatch::Query::kWait);
  EXPECT_EQ(watch.counters().samples, 101u);
  EXPECT_EQ(watch.counters().gaps + watch.counters().jumps + watch.counters().backwards, 0u);
}

TEST(NavigationWatch, GapsJumpsAndTimeRunningBackwardsMakeTheirStretchFaulty) {
  NavigationWatch watch;
  feed(&watch, 1.0, 2.0);
  // Stops for 0.8 s.
  EXPECT_EQ(watch.add(2.8, Point3(0.28, 0, 0)), NavigationWatch::Sample::kGap);
  feed(&watch, 2.82, 4.0);
  EXPECT_EQ(watch.at(2.4), NavigationWatch::Query::kFault);
  EXPECT_NE(watch.faultAt(2.4).find("a gap of 0.800 s"), std::string::npos) << watch.faultAt(2.4);
  EXPECT_EQ(watch.at(1.9), NavigationWatch::Query::kOk);
  EXPECT_EQ(watch.at(3.0), NavigationWatch::Query::kOk);
  // Jumps by 1 m within a sample.
  EXPECT_EQ(watch.add(4.02, Point3(1.402, 0, 0)), NavigationWatch::Sample::kJump);
  feed(&watch, 4.04, 5.0, 1.0);
  EXPECT_EQ(watch.at(4.01), NavigationWatch::Query::kFault);
  EXPECT_NE(watch.faultAt(4.01).find("a jump of 1.002 m"), std::string::npos) << watch.faultAt(4.01);
  EXPECT_EQ(watch.at(4.5), NavigationWatch::Query::kOk);
  // A sample stamped in the past: tf2 would interpolate through it.
  EXPECT_EQ(watch.add(4.71, Point3(0, 0, 0)), NavigationWatch::Sample::kBackwards);
  EXPECT_EQ(watch.at(4.705), NavigationWatch::Query::kFault);
  EXPECT_EQ(watch.at(4.715), NavigationWatch::Query::kFault);
  EXPECT_EQ(watch.at(4.65), NavigationWatch::Query::kOk);
  EXPECT_NE(watch.lastFault().find("ran backwards in time"), std::string::npos) << watch.lastFault();
  // A repeated stamp is ignored and is no fault.
  EXPECT_EQ(watch.add(watch.newestStamp(), Point3(1.5, 0, 0)), NavigationWatch::Sample::kDuplicate);
  EXPECT_EQ(watch.counters().gaps, 1u);
  EXPECT_EQ(watch.counters().jumps, 1u);
  EXPECT_EQ(watch.counters().backwards, 1u);
  EXPECT_EQ(watch.counters().duplicates, 1u);
  EXPECT_THROW(NavigationWatch(NavigationWatchOptions{0.0, 5.0, 60.0}), std::invalid_argument);
}

// The placer asks the world's pose of each frame at its moment: placed at it, waiting for it,
// and counting what it cannot have.
TEST(FramePlacement, AMovingBasePlacesEachFrameWhereTheNavigationPutsItsMoment) {
  AccumulatorSettings settings = defaultAccumulatorSettings();
  settings.accumulator.revolutions = 0;
  settings.accumulator.standstill_rad = 0;
  settings.max_wait_s = 1.0;
  double nav_newest = 2.0;  // the navigation has come up to here
  const auto world = [&](double t) {
    WorldPose w;
    if (t < 1.0) {
      w.status = WorldPose::Status::kBefore;
    } else if (t > nav_newest) {
      w.status = WorldPose::Status::kWait;
    } else if (t > 1.45 && t < 1.55) {
      w.status = WorldPose::Status::kFault;
    } else {
      w.world_T_base.translation() = Vector3(0.1 * t, 0, 0);  // 0.1 m/s along x
    }
    return w;
  };
  FramePlacer placer(settings, 0.0,
                     [](const std::string&) { return std::optional<Rigid3>(Rigid3::Identity()); },
                     world);
  for (double t = 0.0; t <= 5.0; t += 0.005) placer.addEncoderSample(t, kPi / 2);
  const auto point = [] {
    ScanPoint p;
    p.z = 2.0;  // 2 m in front of the camera
    return std::vector<ScanPoint>{p};
  };
  placer.addFrame(0.9, 0.0, "camera_optical", point());  // before the navigation
  placer.addFrame(1.2, 0.0, "camera_optical", point());  // placed
  placer.addFrame(1.5, 0.0, "camera_optical", point());  // in a fault
  placer.addFrame(2.5, 0.0, "camera_optical", point());  // waits for the navigation
  placer.process(0.5);
  EXPECT_EQ(placer.counters().before_navigation, 1u);
  EXPECT_EQ(placer.counters().navigation_fault, 1u);
  EXPECT_EQ(placer.waiting(), 1u);
  ASSERT_EQ(placer.path().size(), 1u);
  EXPECT_DOUBLE_EQ(placer.path()[0].time_s, 1.2);
  EXPECT_NEAR(placer.path()[0].world_T_base.translation().x(), 0.12, 1e-12);
  // The point: the camera is the rotor here, which the joint turns about the axis the point lies
  // on; the base stood at x = 0.12.
  const auto first = placer.accumulator().snapshot().flatten();
  ASSERT_EQ(first.size(), 1u);
  EXPECT_NEAR(first[0].x, 0.12, 1e-6);
  EXPECT_NEAR(first[0].y, 0.0, 1e-6);
  EXPECT_NEAR(first[0].z, 2.0, 1e-6);
  nav_newest = 3.0;
  placer.process(0.6);
  EXPECT_EQ(placer.path().size(), 2u);
  // A frame after the navigation stopped waits max_wait_s, then is dropped as late.
  placer.addFrame(3.5, 1.0, "camera_optical", point());
  placer.process(1.5);
  EXPECT_EQ(placer.waiting(), 1u);
  placer.process(2.1);
  EXPECT_EQ(placer.counters().navigation_late, 1u);
  EXPECT_EQ(placer.counters().dropped(), 2u);  // the fault and the late one
}

TEST(TrajectoryFile, PosesRoundTripAndABadRowIsNamed) {
  const fs::path dir = fs::temp_directory_path() / ("scanner_poses_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string cloud = (dir / "scan.ply").string();
  EXPECT_EQ(trajectoryPathFor(cloud), (dir / "scan.trajectory.csv").string());
  std::vector<PathPose> poses;
  for (int k = 0; k < 5; ++k) {
    poses.push_back({2.0 + 0.05 * k + 0.0002,
                     rigidFromRpyDeg(Vector3(0.1 * k, 0.01, -0.3), Vector3(1.0, -2.0, 30.0 + k))});
  }
  savePoses(trajectoryPathFor(cloud), poses, "a test");
  const std::vector<PathPose> back = loadPoses(trajectoryPathFor(cloud));
  ASSERT_EQ(back.size(), poses.size());
  for (size_t k = 0; k < poses.size(); ++k) {
    EXPECT_EQ(back[k].time_s, poses[k].time_s);  // every digit
    EXPECT_TRUE(back[k].world_T_base.isApprox(poses[k].world_T_base, 1e-12));
  }
  {
    std::ofstream bad(trajectoryPathFor(cloud), std::ios::app);
    bad << "2.3,1,2,3,0,0,0\n";
  }
  try {
    loadPoses(trajectoryPathFor(cloud));
    FAIL() << "a short row must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("line 8: 8 fields expected, 7 found"), std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

TEST(VehicleMount, AMountFileIsReadStrictly) {
  const Rigid3 m = parseMount("translation_m: [0, 0, -0.3]\nrpy_deg: [0, 0, 90]\n", "m.yaml");
  EXPECT_NEAR(m.translation().z(), -0.3, 1e-12);
  EXPECT_TRUE((m.linear() * Vector3::UnitX()).isApprox(Vector3::UnitY(), 1e-12));
  EXPECT_TRUE(rpyDegOf(m.linear()).isApprox(Vector3(0, 0, 90), 1e-9));
  try {
    parseMount("translation_m: [0, 0, -0.3]\nroll_deg: 1\n", "m.yaml");
    FAIL() << "an unknown key must be refused";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("roll_deg"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace scanner
