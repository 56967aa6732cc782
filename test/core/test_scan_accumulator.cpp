// The 360-degree cloud: placement in scanner_base, voxel filter, progress, and reading the cloud
// while it grows.
#include <malloc.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "scanner/core/geometry.h"
#include "scanner/core/scan_accumulator.h"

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
  for (int i = 0; i < 5; ++i) acc.addFrame(frame, Rigid3::Identity(), 0.01 * i);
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

}  // namespace
}  // namespace scanner
