#include "scanner/core/frame_placement.h"

#include <algorithm>

#include "scanner/core/geometry.h"

namespace scanner {
namespace {
constexpr size_t kRecentFrames = 256;  // the duplicate check looks this far back
}

FramePlacer::FramePlacer(const AccumulatorSettings& settings, double encoder_offset_rad,
                         PoseLookup pose, WorldLookup world)
    : settings_(settings),
      encoder_offset_rad_(encoder_offset_rad),
      pose_(std::move(pose)),
      world_(std::move(world)),
      track_(settings.encoder),
      accumulator_(settings.accumulator) {}

bool FramePlacer::addEncoderSample(double stamp_s, double reading_rad) {
  const bool added = track_.add(stamp_s, reading_rad);
  if (added && !first_encoder_s_) first_encoder_s_ = track_.oldestStamp();
  return added;
}

std::optional<FramePlacement> FramePlacer::addFrame(double time_s, double arrival_s,
                                                    std::string frame_id,
                                                    std::vector<ScanPoint> points) {
  ++counters_.frames;
  if (ended()) {
    ++counters_.after_end;
    return FramePlacement{FrameOutcome::kAfterEnd, time_s};
  }
  const bool duplicate =
      std::find(recent_.begin(), recent_.end(), time_s) != recent_.end() ||
      std::any_of(waiting_.begin(), waiting_.end(),
                  [time_s](const Waiting& w) { return w.time_s == time_s; });
  if (duplicate) {
    ++counters_.duplicates;
    return FramePlacement{FrameOutcome::kDuplicate, time_s};
  }
  waiting_.push_back({time_s, arrival_s, std::move(frame_id), std::move(points)});
  return std::nullopt;
}

std::optional<FramePlacement> FramePlacer::decideFront(double now_s, bool final) {
  const Waiting& f = waiting_.front();
  const bool expired = final || now_s - f.arrival_s > settings_.max_wait_s;
  const EncoderTrack::Query q = track_.at(f.time_s);
  if (q.status == EncoderTrack::Status::kWait) {
    if (!expired) return std::nullopt;
    ++counters_.encoder_stalled;
    return FramePlacement{FrameOutcome::kEncoderStalled, f.time_s};
  }
  if (q.status == EncoderTrack::Status::kTooOld && first_encoder_s_ &&
      f.time_s < *first_encoder_s_) {
    // The camera started before the encoder: the frame has no angle, and the joint had not
    // turned yet. Left out, not lost.
    ++counters_.before_encoder;
    return FramePlacement{FrameOutcome::kBeforeEncoder, f.time_s};
  }
  if (q.status == EncoderTrack::Status::kGap) {
    ++counters_.encoder_gap;
    return FramePlacement{FrameOutcome::kEncoderGap, f.time_s};
  }
  if (q.status != EncoderTrack::Status::kOk) {
    ++counters_.too_old;
    return FramePlacement{FrameOutcome::kTooOld, f.time_s};
  }
  const std::optional<Rigid3> rotor_T_frame = pose_(f.frame_id);
  if (!rotor_T_frame) {
    if (!expired) return std::nullopt;
    ++counters_.no_pose;
    return FramePlacement{FrameOutcome::kNoPose, f.time_s};
  }
  Rigid3 world_T_base = Rigid3::Identity();
  if (world_) {
    const WorldPose w = world_(f.time_s);
    switch (w.status) {
      case WorldPose::Status::kOk:
        world_T_base = w.world_T_base;
        break;
      case WorldPose::Status::kWait:
        if (!expired) return std::nullopt;
        ++counters_.navigation_late;
        return FramePlacement{FrameOutcome::kNavigationLate, f.time_s};
      case WorldPose::Status::kBefore:
        ++counters_.before_navigation;
        return FramePlacement{FrameOutcome::kBeforeNavigation, f.time_s};
      case WorldPose::Status::kFault:
        ++counters_.navigation_fault;
        return FramePlacement{FrameOutcome::kNavigationFault, f.time_s};
    }
  }
  if (f.time_s < newest_placed_s_) ++counters_.out_of_order;
  newest_placed_s_ = std::max(newest_placed_s_, f.time_s);
  const double joint = q.angle_rad - encoder_offset_rad_;
  accumulator_.addFrame(f.points, world_T_base * rotationAboutZ(joint) * *rotor_T_frame, joint,
                        q.travel_rad);
  if (world_) path_.push_back({f.time_s, world_T_base});
  recent_.push_back(f.time_s);
  if (recent_.size() > kRecentFrames) recent_.pop_front();
  return FramePlacement{FrameOutcome::kPlaced, f.time_s};
}

std::vector<FramePlacement> FramePlacer::process(double now_s, bool final) {
  std::vector<FramePlacement> out;
  while (!waiting_.empty()) {
    if (ended()) {
      counters_.after_end += waiting_.size();
      for (const Waiting& w : waiting_) out.push_back({FrameOutcome::kAfterEnd, w.time_s});
      waiting_.clear();
      break;
    }
    const std::optional<FramePlacement> decided = decideFront(now_s, final);
    if (!decided) break;
    out.push_back(*decided);
    waiting_.pop_front();
  }
  return out;
}

void FramePlacer::end() { ended_ = true; }

AccumulationProgress FramePlacer::progress() const {
  AccumulationProgress p = accumulator_.progress();
  p.dropped_frames = counters_.dropped();
  return p;
}

}  // namespace scanner
