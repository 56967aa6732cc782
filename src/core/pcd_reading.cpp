// PCD scans through PCL's own reader (ascii, binary and binary_compressed), kept to this file:
// its headers are heavy.
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "scanner/core/types.h"

namespace scanner {

std::vector<Point3> loadPcdPoints(const std::string& path, size_t* dropped) {
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path, blob) < 0) {
    throw std::runtime_error("scan '" + path + "' is not a PCD file PCL can read");
  }
  bool has_xyz[3] = {false, false, false};
  for (const auto& field : blob.fields) {
    if (field.name == "x") has_xyz[0] = true;
    if (field.name == "y") has_xyz[1] = true;
    if (field.name == "z") has_xyz[2] = true;
  }
  if (!has_xyz[0] || !has_xyz[1] || !has_xyz[2]) {
    throw std::runtime_error("scan '" + path + "' has no x, y and z fields");
  }
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  std::vector<Point3> points;
  points.reserve(cloud.size());
  for (const auto& p : cloud) {
    const Point3 q(p.x, p.y, p.z);
    if (q.allFinite()) {
      points.push_back(q);
    } else if (dropped) {
      ++*dropped;
    }
  }
  return points;
}

}  // namespace scanner
