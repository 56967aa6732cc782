// The 360-degree cloud: per-frame points in camera_optical, moved into scanner_base with the joint
// angle at the frame's exposure, appended to a compact cloud that can be read while it grows.
// Optional voxel down-sampling as the points come (the first point in each voxel is kept), so the
// live stream never waits for a filter. ROS-free; not thread-safe by itself (the node serialises).
#pragma once

#include <cstdint>
#include <string>
#include <unordered_set>
#include <vector>

#include "scanner/core/scan_cloud.h"
#include "scanner/core/types.h"

namespace scanner {

struct AccumulatorOptions {
  double voxel_m = 0.0;      // 0: keep every point; else the edge of the down-sampling voxels
  double revolutions = 1.0;  // the scan is complete after this many; 0: never
};

// How far the scan has come, for the progress topic and the log.
struct AccumulationProgress {
  double fraction = 0.0;         // of the requested revolutions, 0..1 (0 when revolutions = 0)
  double turned_rad = 0.0;       // joint angle turned since the first frame, absolute
  uint64_t points = 0;           // in the cloud
  uint64_t frames = 0;           // frames accumulated
  uint64_t dropped_frames = 0;   // frames that could not be placed: the owner's count (the
                                 // accumulator never sees them), for progressSummary
  uint64_t voxel_rejected = 0;   // points dropped by the voxel filter
  bool complete = false;
};

class ScanAccumulator {
 public:
  // Throws std::invalid_argument for a negative voxel or revolutions.
  explicit ScanAccumulator(const AccumulatorOptions& options);

  // Adds one frame's points (camera_optical) at base_T_camera; joint_angle_rad is the continuous
  // (unwrapped) joint angle of the frame, for the progress. Returns the points added.
  size_t addFrame(const std::vector<ScanPoint>& camera_points, const Rigid3& base_T_camera,
                  double joint_angle_rad);

  const AccumulationProgress& progress() const { return progress_; }
  BlockCloud::Snapshot snapshot() const { return cloud_.snapshot(); }
  size_t size() const { return cloud_.size(); }
  const AccumulatorOptions& options() const { return options_; }

 private:
  AccumulatorOptions options_;
  BlockCloud cloud_;
  std::unordered_set<uint64_t> voxels_;  // occupied voxel keys when voxel_m > 0
  bool have_first_angle_ = false;
  double first_angle_ = 0.0;
  bool have_last_angle_ = false;
  double last_angle_ = 0.0;
  AccumulationProgress progress_;
};

// One line of summary: "N points from F frames (D dropped), T% of R revolution(s)".
std::string progressSummary(const AccumulationProgress& progress, double revolutions);

}  // namespace scanner
