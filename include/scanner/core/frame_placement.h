// Placing each frame's points at the joint angle of its exposure, by the rules the accumulator
// node and the offline reconstruction both follow, here once (docs/design.md, "Time"). ROS-free; not
// thread-safe (the node serialises its callbacks).
//
// A frame waits for the encoder samples after its moment (with smoothing, up to the end of its
// window), and for its camera's pose when that comes from elsewhere (tf). It is then placed:
// base_T_camera = rotation about z by (encoder angle - the calibration's offset) * rotor_T_camera,
// and its points go to the ScanAccumulator, which leaves out those that repeat a view from a still
// joint. Otherwise it is
//   - left out, when taken before the first encoder sample (the camera started first);
//   - dropped and counted, when the encoder stalled (no sample after it within max_wait_s of
//     the clock its arrivals are given in), when the samples around it are too far apart, when
//     it is older than the encoder history, when its pose does not come within max_wait_s, or
//     when it is stamped like a frame already taken (a duplicate);
//   - ignored, once the requested revolutions are done or end() was called.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/encoder_track.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/core/stage_settings.h"
#include "scanner/core/types.h"

namespace scanner {

enum class FrameOutcome {
  kPlaced,
  kBeforeEncoder,   // taken before the first encoder sample: left out
  kEncoderStalled,  // dropped: no encoder sample after its moment within max_wait_s
  kEncoderGap,      // dropped: the samples around its moment are more than encoder_max_gap_s apart
  kTooOld,          // dropped: before the encoder history kept
  kNoPose,          // dropped: its frame's pose did not come within max_wait_s
  kDuplicate,       // dropped: stamped like a frame already taken
  kAfterEnd,        // ignored: the scan was complete or ended
  // Mobile mapping, where the base stood comes from the navigation:
  kBeforeNavigation,  // taken before the navigation's first sample: left out
  kNavigationLate,    // dropped: no navigation after its moment within max_wait_s (stopped?)
  kNavigationFault,   // dropped: its moment falls in a gap, a jump or a backwards stretch
};

// What became of one frame, for the owner's log and progress.
struct FramePlacement {
  FrameOutcome outcome = FrameOutcome::kPlaced;
  double time_s = 0.0;  // the frame's moment
};

struct FramePlacementCounters {
  uint64_t frames = 0;  // offered to addFrame
  uint64_t before_encoder = 0, encoder_stalled = 0, encoder_gap = 0, too_old = 0, no_pose = 0,
           duplicates = 0, after_end = 0;
  uint64_t out_of_order = 0;  // placed, but stamped before a frame placed earlier
  uint64_t before_navigation = 0, navigation_late = 0, navigation_fault = 0;  // mobile
  uint64_t dropped() const {
    return encoder_stalled + encoder_gap + too_old + no_pose + duplicates + navigation_late +
           navigation_fault;
  }
};

// Mobile mapping: where the scanner's base stood at a moment (world_T_base, the world being
// the navigation's frame, e.g. odom), or why it is not known.
struct WorldPose {
  enum class Status { kOk, kWait, kBefore, kFault };
  Status status = Status::kOk;
  Rigid3 world_T_base = Rigid3::Identity();
};


class FramePlacer {
 public:
  // The pose of a frame's points in scanner_rotor (rotor_T_frame) for its frame id; empty while
  // it is not known (yet).
  using PoseLookup = std::function<std::optional<Rigid3>(const std::string& frame_id)>;

  using WorldLookup = std::function<WorldPose(double time_s)>;

  // Throws std::invalid_argument for impossible settings (EncoderTrack, ScanAccumulator).
  // world: empty for a static scan (points in scanner_base); for a moving one the base's pose at
  // each frame's moment, and the points go into the world's frame.
  FramePlacer(const AccumulatorSettings& settings, double encoder_offset_rad, PoseLookup pose,
              WorldLookup world = {});

  // An encoder reading (radians, any range) published at stamp_s; false when the track drops it
  // (a duplicate or out of order).
  bool addEncoderSample(double stamp_s, double reading_rad);

  // A frame's points, in frame_id, taken at time_s and received at arrival_s (in the clock of
  // process()'s now_s). A duplicate is decided at once: the returned placement; else it waits.
  std::optional<FramePlacement> addFrame(double time_s, double arrival_s, std::string frame_id,
                                         std::vector<ScanPoint> points);

  // Decides every waiting frame that can be decided at now_s, oldest first: placed, or dropped
  // once it has waited max_wait_s. `final`: nothing more will come; every frame is decided now.
  std::vector<FramePlacement> process(double now_s, bool final = false);

  // No frame is taken any more (the scan ended early); the waiting ones are ignored.
  void end();

  const ScanAccumulator& accumulator() const { return accumulator_; }
  // The accumulator's progress, with the frames dropped here.
  AccumulationProgress progress() const;
  const FramePlacementCounters& counters() const { return counters_; }
  const EncoderTrack& track() const { return track_; }
  // Mobile: the base's pose of every placed frame, in the order they were placed.
  const std::vector<PathPose>& path() const { return path_; }
  size_t waiting() const { return waiting_.size(); }
  bool ended() const { return ended_ || accumulator_.progress().complete; }

 private:
  struct Waiting {
    double time_s;
    double arrival_s;
    std::string frame_id;
    std::vector<ScanPoint> points;
  };
  // Decides the oldest waiting frame at now_s, or returns empty when it must wait longer.
  std::optional<FramePlacement> decideFront(double now_s, bool final);

  const AccumulatorSettings settings_;
  const double encoder_offset_rad_;
  const PoseLookup pose_;
  const WorldLookup world_;
  std::vector<PathPose> path_;
  EncoderTrack track_;
  ScanAccumulator accumulator_;
  std::deque<Waiting> waiting_;
  std::deque<double> recent_;  // moments of the frames placed last, for the duplicate check
  std::optional<double> first_encoder_s_;
  double newest_placed_s_ = -1e300;
  bool ended_ = false;
  FramePlacementCounters counters_;
};

}  // namespace scanner
