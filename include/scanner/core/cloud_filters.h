// Filters over a finished (or snapshot) cloud, run off the live stream: by the saver, never in a
// point callback. PCL does the work inside the .cpp; this header keeps PCL out of its includers.
#pragma once

#include <cstddef>
#include <vector>

#include "scanner/core/scan_cloud.h"

namespace scanner {

struct OutlierFilterOptions {
  int mean_k = 0;              // neighbours per point; 0 turns the filter off
  double stddev_mul = 2.0;     // a point whose mean neighbour distance exceeds the cloud's mean
                               // by this many standard deviations is removed
};

// PCL's StatisticalOutlierRemoval over x y z; the kept points keep every field. *removed (when
// given) is how many were taken out. Throws std::invalid_argument for mean_k < 0 or a
// non-positive stddev_mul.
std::vector<ScanPoint> removeStatisticalOutliers(const std::vector<ScanPoint>& points,
                                                 const OutlierFilterOptions& options,
                                                 size_t* removed = nullptr);

struct PlacedFrame;

// A scan's cloud as the accumulator node and the offline reconstruction save it: the outliers
// removed (options.mean_k > 0), at `path` in the format its extension says (.ply, .pcd or .las:
// cloud_files.h) and, with pcd, a PCD beside it (unless it is one), and the frames that made it
// in the frames file beside them (scan_frames.h), the folder made first. Returns what it did, for
// the log ("saved N points to A and B, their F frames to C (M statistical outliers removed)").
// Throws std::invalid_argument for an extension it cannot write (before writing anything), or
// std::runtime_error naming the file and the reason.
std::string saveScanCloud(const std::string& path, std::vector<ScanPoint> points,
                          const std::vector<PlacedFrame>& frames,
                          const OutlierFilterOptions& outliers, bool pcd, size_t* saved = nullptr);
// The PCD beside a cloud file: the same name ending .pcd.
std::string pcdPathFor(const std::string& path);

}  // namespace scanner
