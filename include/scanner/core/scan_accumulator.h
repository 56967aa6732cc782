// The 360-degree cloud: per-frame points in camera_optical, moved into scanner_base with the joint
// angle at the frame's exposure, appended to a compact cloud that can be read while it grows.
// Optional voxel down-sampling as the points come (the first point in each voxel is kept), so the
// live stream never waits for a filter. The camera runs while the joint stands still, before and
// after a sweep: a laser's points from a still joint, where that laser's last accumulated points
// were taken, repeat that view and are left out, so that a cloud's point count says how much
// surface it measured.
// ROS-free; not thread-safe by itself (the node serialises).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "scanner/core/scan_cloud.h"
#include "scanner/core/types.h"

namespace scanner {

struct AccumulatorOptions {
  double voxel_m = 0.0;      // 0: keep every point; else the edge of the down-sampling voxels
  double revolutions = 1.0;  // the scan is complete after this many; 0: never
  // The joint stands still when it travelled at most this far over the encoder's travel window
  // (0.25 s); a laser's points then repeat a view when they lie within it of that laser's last
  // accumulated ones. 0: every frame is kept. The default, 0.1 degrees, is over a count of a
  // 12-bit encoder (a still one flickers by a count) and far below a scan's 0.25 s of travel
  // (5 degrees at 20 deg/s, 0.25 at 1 deg/s); below 0.4 deg/s a laser's points are kept every
  // 0.1 degrees.
  double standstill_rad = 0.1 * 3.14159265358979323846 / 180.0;
};

// How far the scan has come, for the progress topic and the log.
struct AccumulationProgress {
  double fraction = 0.0;         // of the requested revolutions, 0..1 (0 when revolutions = 0)
  double turned_rad = 0.0;       // joint angle turned since the first frame, absolute
  uint64_t points = 0;           // in the cloud
  uint64_t frames = 0;           // frames accumulated
  uint64_t repeated_frames = 0;  // frames left out whole: the joint had not moved (see above)
  uint64_t repeated_points = 0;  // points left out for that, in those frames and others
  uint64_t dropped_frames = 0;   // frames that could not be placed: the owner's count (the
                                 // accumulator never sees them), for progressSummary
  uint64_t voxel_rejected = 0;   // points dropped by the voxel filter
  bool complete = false;
};

// A frame as it entered the cloud: the time field its points carry (the triangulator stamps every
// point of a frame with its exposure's middle), its continuous joint angle, the pose its points
// were placed with, and how many points it added. The cloud's record of how it was made, saved
// beside it (scan_frames.h): with it an evaluation finds each point's camera ray.
struct PlacedFrame {
  double time_s = 0.0;
  double joint_angle_rad = 0.0;
  Rigid3 base_T_camera = Rigid3::Identity();
  uint32_t points = 0;
};

// Mobile mapping: where the scanner's base stood at a moment (world_T_base), one per placed
// frame; the trajectory a mobile scan saves beside its cloud (scan_frames.h).
struct PathPose {
  double time_s = 0.0;
  Rigid3 world_T_base = Rigid3::Identity();
};

class ScanAccumulator {
 public:
  // Throws std::invalid_argument for a negative voxel or revolutions.
  explicit ScanAccumulator(const AccumulatorOptions& options);

  // Adds one frame's points (camera_optical) at base_T_camera; joint_angle_rad is the continuous
  // (unwrapped) joint angle of the frame, for the progress and the standstill test, and
  // joint_travel_rad how far the joint travelled just before it (EncoderTrack::Query's
  // travel_rad; infinity: turning). Returns the points added. A frame that adds any is recorded
  // in frames().
  size_t addFrame(const std::vector<ScanPoint>& camera_points, const Rigid3& base_T_camera,
                  double joint_angle_rad,
                  double joint_travel_rad = std::numeric_limits<double>::infinity());

  const AccumulationProgress& progress() const { return progress_; }
  BlockCloud::Snapshot snapshot() const { return cloud_.snapshot(); }
  size_t size() const { return cloud_.size(); }
  // Every frame that added points, in the order they came.
  const std::vector<PlacedFrame>& frames() const { return frames_; }
  const AccumulatorOptions& options() const { return options_; }

 private:
  AccumulatorOptions options_;
  BlockCloud cloud_;
  std::vector<PlacedFrame> frames_;
  std::unordered_set<uint64_t> voxels_;  // occupied voxel keys when voxel_m > 0
  std::unordered_map<int32_t, double> laser_angle_;  // each laser's last accumulated angle
  bool have_first_angle_ = false;
  double first_angle_ = 0.0;
  bool have_last_angle_ = false;
  double last_angle_ = 0.0;
  AccumulationProgress progress_;
};

// One line of summary: "N points from F frames (D dropped, S at a standstill), T% of R
// revolution(s)"; the standstill part only when there were any.
std::string progressSummary(const AccumulationProgress& progress, double revolutions);

}  // namespace scanner
