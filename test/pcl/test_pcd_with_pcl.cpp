// The PCD the accumulator writes, read by PCL itself: the fields a PCL user expects are there.
// Its own target, so that test_core links the core library only and PCL's io stays out of it.
#include <gtest/gtest.h>

#include <cstring>

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "scanner/core/scan_cloud.h"

namespace scanner {
namespace {

TEST(PcdWithPcl, PclReadsTheFieldsAndValues) {
  std::vector<ScanPoint> points(5);
  for (int i = 0; i < 5; ++i) points[i] = {0.5f * i, -1.f, 2.f + i, 10.f * i, 0.2f * i, i % 2, 7.0 + i};
  const std::string path = ::testing::TempDir() + "/scanner_pcl.pcd";
  savePcd(path, points);

  pcl::PointCloud<pcl::PointXYZI> xyzi;
  ASSERT_EQ(pcl::io::loadPCDFile(path, xyzi), 0);
  ASSERT_EQ(xyzi.size(), 5u);
  EXPECT_FLOAT_EQ(xyzi[3].x, 1.5f);
  EXPECT_FLOAT_EQ(xyzi[3].z, 5.f);
  EXPECT_FLOAT_EQ(xyzi[3].intensity, 30.f);

  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPCDFile(path, blob), 0);
  std::vector<std::string> names;
  for (const auto& f : blob.fields) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "intensity", "quality", "laser_id",
                                             "time"}));
  EXPECT_EQ(blob.point_step, 32u);
  double t;
  std::memcpy(&t, blob.data.data() + 4 * 32 + 24, 8);
  EXPECT_EQ(t, 11.0);
}

}  // namespace
}  // namespace scanner
