#include "scanner/core/cloud_filters.h"

#include <stdexcept>

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace scanner {

std::vector<ScanPoint> removeStatisticalOutliers(const std::vector<ScanPoint>& points,
                                                 const OutlierFilterOptions& options,
                                                 size_t* removed) {
  if (options.mean_k < 0) throw std::invalid_argument("outlier filter: mean_k must be >= 0");
  if (!(options.stddev_mul > 0)) {
    throw std::invalid_argument("outlier filter: stddev_mul must be > 0");
  }
  if (options.mean_k == 0 || points.size() <= static_cast<size_t>(options.mean_k)) {
    if (removed) *removed = 0;
    return points;
  }
  auto xyz = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  xyz->resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    (*xyz)[i] = pcl::PointXYZ(points[i].x, points[i].y, points[i].z);
  }
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(xyz);
  sor.setMeanK(options.mean_k);
  sor.setStddevMulThresh(options.stddev_mul);
  pcl::Indices kept;
  sor.filter(kept);
  std::vector<ScanPoint> out;
  out.reserve(kept.size());
  for (const auto i : kept) out.push_back(points[static_cast<size_t>(i)]);
  if (removed) *removed = points.size() - out.size();
  return out;
}

}  // namespace scanner
