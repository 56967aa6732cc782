// saveScanCloud (cloud_filters.h), apart from the PCL code: saving needs none of it.
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "scanner/core/cloud_files.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/files.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"

namespace scanner {

std::string pcdPathFor(const std::string& ply_path) {
  std::filesystem::path p(ply_path);
  p.replace_extension(".pcd");
  return p.string();
}

std::string saveScanCloud(const std::string& path, std::vector<ScanPoint> points,
                          const std::vector<PlacedFrame>& frames,
                          const OutlierFilterOptions& outliers, bool pcd, size_t* saved) {
  prepareCloudOutput(path, "the cloud");
  size_t removed = 0;
  if (outliers.mean_k > 0) points = removeStatisticalOutliers(points, outliers, &removed);
  saveCloud(path, points);
  std::ostringstream m;
  m << "saved " << points.size() << " points to " << path;
  if (pcd && cloudFormatFor(path) != CloudFormat::kPcd) {
    savePcd(pcdPathFor(path), points);
    m << " and " << pcdPathFor(path);
  }
  const std::string frames_path = framesPathFor(path);
  saveFrames(frames_path, frames, std::filesystem::path(path).filename().string());
  m << ", their " << frames.size() << " frames to " << frames_path;
  if (outliers.mean_k > 0) m << " (" << removed << " statistical outliers removed)";
  if (saved) *saved = points.size();
  return m.str();
}

}  // namespace scanner
