// The 360-degree cloud: placement in scanner_base, voxel filter, progress, and reading the cloud
// while it grows.
#include <malloc.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "scanner/core/geometry.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/core/scan_frames.h"
#include "../support/processes.h"

namespace scanner {
namespace {

ScanPoint at(float x, float y, float z) {
  ScanPoint p;
  p.x = x;
  p.y = y;
  p.z = z;
  p.laser_id = 1;
  p.time = 3.0;
  return p;
}

TEST(ScanAccumulator, PlacesEachFrameWithItsPose) {
  ScanAccumulator acc(AccumulatorOptions{});
  const Rigid3 rotor_T_camera = rigidFromRpyDeg(Vector3(0.05, 0.25, 0), Vector3(-105, 0, -90));
  const double joint = degToRad(30);
  const Rigid3 base_T_camera = rotationAboutZ(joint) * rotor_T_camera;
  acc.addFrame({at(0.1f, -0.2f, 2.0f)}, base_T_camera, joint);
  const auto points = acc.snapshot().flatten();
  ASSERT_EQ(points.size(), 1u);
  const Point3 expected = base_T_camera * Point3(0.1, -0.2, 2.0);
  EXPECT_NEAR(points[0].x, expected.x(), 1e-6);
  EXPECT_NEAR(points[0].y, expected.y(), 1e-6);
  EXPECT_NEAR(points[0].z, expected.z(), 1e-6);
  EXPECT_EQ(points[0].laser_id, 1);
  EXPECT_EQ(points[0].time, 3.0);
}

TEST(ScanAccumulator, TheVoxelFilterKeepsOnePointPerVoxel) {
  AccumulatorOptions o;
  o.voxel_m = 0.01;
  ScanAccumulator acc(o);
  std::vector<ScanPoint> frame;
  for (int i = 0; i < 100; ++i) frame.push_back(at(0.001f * i, 0.0005f, -0.0005f));  // 0..0.099
  EXPECT_EQ(acc.addFrame(frame, Rigid3::Identity(), 0), 10u);
  EXPECT_EQ(acc.addFrame(frame, Rigid3::Identity(), 0.01), 0u);  // the same voxels again
  EXPECT_EQ(acc.progress().voxel_rejected, 190u);
  EXPECT_EQ(acc.size(), 10u);
}

// The camera runs before the joint starts and after it stops: those frames repeat a view. While
// the joint stands still (its encoder flickering by a count), each laser's points count once, so
// alternating lasers each give theirs once; once it turns, every frame is kept.
TEST(ScanAccumulator, FramesAtAStandstillAreLeftOut) {
  ScanAccumulator acc(AccumulatorOptions{});
  auto frame = [](int laser, int n) {
    std::vector<ScanPoint> f(n, at(1, 0, 0));
    for (ScanPoint& p : f) p.laser_id = laser;
    return f;
  };
  const double count = degToRad(360.0 / 4096);  // a 12-bit encoder's count
  for (int i = 0; i < 6; ++i) {
    const double flicker = (i % 3 == 2 ? 1 : 0) * count;
    acc.addFrame(frame(i % 2, 100), Rigid3::Identity(), flicker, count);
  }
  EXPECT_EQ(acc.size(), 200u);  // laser 0 once, laser 1 once
  EXPECT_EQ(acc.progress().frames, 2u);
  EXPECT_EQ(acc.progress().repeated_frames, 4u);
  EXPECT_EQ(acc.progress().repeated_points, 400u);
  // Turning, however slowly the frames step (0.02 degrees: 1 deg/s at 41 fps, lasers alternating;
  // 0.25 degrees of travel in 0.25 s): every frame is kept.
  for (int i = 1; i <= 10; ++i) {
    EXPECT_EQ(acc.addFrame(frame(i % 2, 100), Rigid3::Identity(), degToRad(0.02 * i),
                           degToRad(0.25)), 100u) << i;
  }
  // Stopped again at 0.2 degrees, a frame of both lasers: laser 0 was last kept there, laser 1
  // at 0.18, within the standstill of it too.
  std::vector<ScanPoint> both = frame(0, 50);
  for (const ScanPoint& p : frame(1, 50)) both.push_back(p);
  EXPECT_EQ(acc.addFrame(both, Rigid3::Identity(), degToRad(0.2), 0.0), 0u);
  // Creeping (0.3 deg/s, 0.075 degrees in 0.25 s, taken for standing): kept every 0.1 degrees.
  size_t kept = 0;
  for (int i = 1; i <= 20; ++i) {
    kept += acc.addFrame(frame(0, 10), Rigid3::Identity(), degToRad(0.2 + 0.015 * i),
                         degToRad(0.075)) > 0;
  }
  EXPECT_EQ(kept, 2u);  // at 0.305 and 0.41 degrees
  EXPECT_EQ(acc.progress().frames, 14u);
  EXPECT_NE(progressSummary(acc.progress(), 1.0).find("23 at a standstill"), std::string::npos)
      << progressSummary(acc.progress(), 1.0);
  // standstill_rad 0 keeps them all.
  AccumulatorOptions all;
  all.standstill_rad = 0;
  ScanAccumulator every(all);
  for (int i = 0; i < 6; ++i) every.addFrame(frame(0, 100), Rigid3::Identity(), 0.0, 0.0);
  EXPECT_EQ(every.size(), 600u);
  all.standstill_rad = -1;
  EXPECT_THROW(ScanAccumulator{all}, std::invalid_argument);
}

TEST(ScanAccumulator, ARevolutionIsCompleteAfterNFramesOf360OverNDegrees) {
  AccumulatorOptions o;
  o.revolutions = 1;
  ScanAccumulator acc(o);
  const int n = 360;
  for (int i = 0; i < n; ++i) {
    EXPECT_FALSE(acc.progress().complete) << i;
    acc.addFrame({at(1, 0, 0)}, Rigid3::Identity(), degToRad(5.0 + i * 360.0 / n));
  }
  EXPECT_TRUE(acc.progress().complete);
  EXPECT_NEAR(acc.progress().fraction, 1.0, 1e-12);
  EXPECT_EQ(acc.progress().frames, 360u);
  // Half way is half.
  ScanAccumulator half(o);
  for (int i = 0; i < 180; ++i) half.addFrame({}, Rigid3::Identity(), -degToRad(i * 1.0));
  EXPECT_NEAR(half.progress().fraction, 0.5, 1e-9);  // turning backwards counts the same
  EXPECT_FALSE(half.progress().complete);
  EXPECT_NE(progressSummary(half.progress(), 1.0).find("50.0% of 1 revolution"), std::string::npos)
      << progressSummary(half.progress(), 1.0);
}

TEST(ScanAccumulator, ASnapshotStaysAsItWasWhileTheCloudGrows) {
  AccumulatorOptions o;
  ScanAccumulator acc(o);
  std::vector<ScanPoint> frame(50000, at(1, 2, 3));
  acc.addFrame(frame, Rigid3::Identity(), 0);
  const BlockCloud::Snapshot before = acc.snapshot();
  for (int i = 0; i < 5; ++i) acc.addFrame(frame, Rigid3::Identity(), 0.01 * (i + 1));
  EXPECT_EQ(before.size, 50000u);
  EXPECT_EQ(before.flatten().size(), 50000u);
  EXPECT_EQ(acc.snapshot().flatten().size(), 300000u);
  EXPECT_THROW(ScanAccumulator(AccumulatorOptions{-1.0, 1.0}), std::invalid_argument);
}

// Resident memory of this process, bytes (Linux).
size_t residentBytes() {
  std::ifstream status("/proc/self/status");
  std::string key;
  size_t kb = 0;
  while (status >> key) {
    if (key == "VmRSS:") {
      status >> kb;
      break;
    }
  }
  return kb * 1024;
}

// Bytes the heap has handed out: unlike the resident size, it does not depend on how much freed
// memory earlier tests left for malloc to reuse.
size_t heapBytesInUse() {
  const struct mallinfo2 info = mallinfo2();
  return info.uordblks + info.hblkhd;
}

TEST(BlockCloud, TenMillionPointsTakeWellUnderAGigabyte) {
  const size_t before = residentBytes();
  const size_t heap_before = heapBytesInUse();
  ScanAccumulator acc(AccumulatorOptions{});
  std::vector<ScanPoint> frame(10000, at(1, 2, 3));
  for (int i = 0; i < 1000; ++i) acc.addFrame(frame, Rigid3::Identity(), 1e-3 * i);
  ASSERT_EQ(acc.size(), 10000000u);
  const double grown = static_cast<double>(residentBytes() - before);
  const double heap = static_cast<double>(heapBytesInUse() - heap_before);
  std::printf("10 million points: %.0f MB allocated, resident grew by %.0f MB\n", heap / 1e6,
              grown / 1e6);
  EXPECT_LT(heap, 0.4e9);   // 32 bytes a point is 320 MB
  EXPECT_GT(heap, 0.3e9);   // and the points are really there
  EXPECT_LT(grown, 0.4e9);  // nothing else grew beside them
}

// The record of how the cloud was made: each frame that added points, with the time its points
// carry and its pose; a frame left out whole (a still joint) is not in it.
TEST(ScanAccumulator, RecordsTheFramesThatAddedPoints) {
  ScanAccumulator acc(AccumulatorOptions{});
  std::vector<ScanPoint> frame = {at(0.1f, 0.0f, 1.0f), at(0.2f, 0.0f, 1.0f)};
  frame[0].time = frame[1].time = 1797133188.123456789;
  const Rigid3 pose = rotationAboutZ(0.3) * rigidFromRpyDeg(Vector3(0.1, 0, 0), Vector3(-90, 0, 0));
  acc.addFrame(frame, pose, 0.3, 0.0);
  acc.addFrame(frame, pose, 0.3, 0.0);  // the joint has not moved: a repeat, left out
  frame[0].time = frame[1].time = 1797133188.323456789;
  acc.addFrame(frame, rotationAboutZ(0.5) * pose, 0.5);
  ASSERT_EQ(acc.frames().size(), 2u);
  EXPECT_EQ(acc.frames()[0].time_s, 1797133188.123456789);
  EXPECT_EQ(acc.frames()[0].points, 2u);
  EXPECT_EQ(acc.frames()[1].joint_angle_rad, 0.5);
  EXPECT_TRUE(acc.frames()[1].base_T_camera.isApprox(rotationAboutZ(0.5) * pose));
}

// Saved with the cloud, the frames come back to the last digit; a damaged file is refused
// with its line and what is wrong.
TEST(ScanFrames, SavedBesideTheCloudAndReadBackExactly) {
  const std::string folder = test_support::freshFolder("scanner_frames");
  ASSERT_FALSE(folder.empty());
  std::vector<PlacedFrame> frames(3);
  for (int k = 0; k < 3; ++k) {
    frames[k].time_s = 1797133188.25 + 0.2 * k + 1e-9 * k;
    frames[k].joint_angle_rad = 0.1 * k - 7.0;
    frames[k].base_T_camera =
        rotationAboutZ(0.1 * k) * rigidFromRpyDeg(Vector3(0.05, 0.2, -0.1), Vector3(-105, 3, -90));
    frames[k].points = 100 + k;
  }
  std::vector<ScanPoint> points = {at(0, 0, 1), at(0, 1, 1)};
  const std::string ply = folder + "/scans/scan.ply";
  const std::string said = saveScanCloud(ply, points, frames, OutlierFilterOptions{}, false);
  EXPECT_EQ(framesPathFor(ply), folder + "/scans/scan.frames.csv");
  EXPECT_NE(said.find("their 3 frames to " + framesPathFor(ply)), std::string::npos) << said;
  const std::vector<PlacedFrame> back = loadFrames(framesPathFor(ply));
  ASSERT_EQ(back.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(back[k].time_s, frames[k].time_s);
    EXPECT_EQ(back[k].joint_angle_rad, frames[k].joint_angle_rad);
    EXPECT_EQ(back[k].points, frames[k].points);
    EXPECT_TRUE(back[k].base_T_camera.isApprox(frames[k].base_T_camera, 1e-12));
  }
  auto refused = [&](const std::string& text, const std::string& expected) {
    const std::string path = folder + "/bad.frames.csv";
    std::ofstream(path) << text;
    try {
      loadFrames(path);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  const std::string header = "time_s,joint_angle_rad,points,x,y,z,qx,qy,qz,qw\n";
  refused("", "no header line");
  refused("time,angle\n", "the header must be");
  refused(header + "1,0,5,0,0,0,0,0,0,1\n1,0,5,0,0,0,0,0,0\n", "line 3: 10 fields expected, 9");
  refused(header + "1,0,5,0,0,nan,0,0,0,1\n", "field 6 ('nan') is not a finite number");
  refused(header + "1,0,2.5,0,0,0,0,0,0,1\n", "points must be a whole number");
  refused(header + "1,0,5,0,0,0,0,0,0,2\n", "not of unit length");
  EXPECT_THROW(loadFrames(folder + "/none.frames.csv"), std::runtime_error);
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace scanner
