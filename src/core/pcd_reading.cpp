// PCD scans through PCL's own reader (ascii, binary and binary_compressed), kept to this file:
// its headers are heavy.
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "scanner/core/cloud_files.h"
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

namespace {

// A field of any of PCL's numeric types at `p`, as a double.
double fieldValue(const uint8_t* p, uint8_t type) {
  auto as = [p](auto v) {
    std::memcpy(&v, p, sizeof(v));
    return static_cast<double>(v);
  };
  switch (type) {
    case pcl::PCLPointField::INT8: return as(int8_t{});
    case pcl::PCLPointField::UINT8: return as(uint8_t{});
    case pcl::PCLPointField::INT16: return as(int16_t{});
    case pcl::PCLPointField::UINT16: return as(uint16_t{});
    case pcl::PCLPointField::INT32: return as(int32_t{});
    case pcl::PCLPointField::UINT32: return as(uint32_t{});
    case pcl::PCLPointField::FLOAT32: return as(float{});
    case pcl::PCLPointField::FLOAT64: return as(double{});
    default: return std::nan("");
  }
}

}  // namespace

std::vector<ScanPoint> loadPcdScanPoints(const std::string& path) {
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path, blob) < 0) {
    throw std::runtime_error("cloud '" + path + "' is not a PCD file PCL can read");
  }
  // The offset and type of each of ScanPoint's fields the file has (-1: absent).
  const char* names[] = {"x", "y", "z", "intensity", "quality", "laser_id", "time"};
  int offset[7];
  uint8_t type[7] = {};
  for (int k = 0; k < 7; ++k) {
    offset[k] = -1;
    for (const auto& field : blob.fields) {
      if (field.name == names[k] && field.count >= 1) {
        offset[k] = static_cast<int>(field.offset);
        type[k] = field.datatype;
      }
    }
  }
  if (offset[0] < 0 || offset[1] < 0 || offset[2] < 0) {
    throw std::runtime_error("cloud '" + path + "' has no x, y and z fields");
  }
  const size_t n = static_cast<size_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step) {
    throw std::runtime_error("cloud '" + path + "' holds fewer bytes than its points need");
  }
  std::vector<ScanPoint> points(n);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* r = blob.data.data() + i * blob.point_step;
    double v[7];
    for (int k = 0; k < 7; ++k) {
      v[k] = offset[k] < 0 ? std::nan("") : fieldValue(r + offset[k], type[k]);
    }
    ScanPoint& p = points[i];
    p.x = static_cast<float>(v[0]);
    p.y = static_cast<float>(v[1]);
    p.z = static_cast<float>(v[2]);
    if (offset[3] >= 0) p.intensity = static_cast<float>(v[3]);
    if (offset[4] >= 0) p.quality = static_cast<float>(v[4]);
    if (offset[5] >= 0) p.laser_id = static_cast<int32_t>(v[5]);
    if (offset[6] >= 0) p.time = v[6];
  }
  return points;
}

}  // namespace scanner
