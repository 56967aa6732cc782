// Pairs camera frames with the trigger events that exposed them, by time stamp. ROS-free.
//
// A camera driver stamps a frame when it arrives (exposure end plus readout and transfer), and
// its sequence numbers are its own, so the frame's trigger is found by time:
//
//   A frame stamped t pairs with the LATEST unpaired trigger whose exposure start lies in
//   [t - max_latency_s, t].
//
// "Latest" is only known once no later trigger can still arrive: trigger events arrive in the
// order of their stamps, so the choice is final as soon as a trigger starting after t has been
// seen. Until then the frame waits (a frame may also arrive before its own trigger event). A
// frame that has waited max_wait_s (in the clock given to expire()) takes the best candidate it
// has, or none. Pairing is monotonic: once a trigger is paired, the unpaired triggers before it
// are dropped (their frames were lost), so a later frame never takes an older trigger.
//
// The rule is right as long as exposure plus latency is shorter than the trigger period (the next
// exposure starts after the frame's stamp) and max_latency_s covers exposure plus latency.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <utility>
#include <vector>

namespace scanner {

// One camera trigger pulse, as the pairing needs it.
struct TriggerRecord {
  uint64_t id = 0;                // the caller's handle (e.g. an index into its own queue)
  double exposure_start_s = 0.0;  // the trigger's stamp, seconds, the same clock as frame stamps
  uint64_t sequence = 0;          // the trigger's own pulse counter (informative)
};

// One camera frame waiting for its trigger.
struct FrameRecord {
  uint64_t id = 0;         // the caller's handle
  double stamp_s = 0.0;    // the image's stamp, seconds
  double arrival_s = 0.0;  // when it was received, in the clock passed to expire(), seconds
};

// Why a frame left the pairing when it did.
enum class PairingDecision {
  kFinal,     // a trigger after its stamp had been seen: the choice could not change any more
  kTimeout,   // it waited max_wait_s
  kOverflow,  // the queue of waiting frames was full and it was the oldest
  kFlush,     // flush() was called
};

struct PairedFrame {
  FrameRecord frame;
  std::optional<TriggerRecord> trigger;  // empty: no trigger matches (laser unknown)
  PairingDecision decision = PairingDecision::kFinal;
};

struct FramePairingOptions {
  double max_latency_s = 0.05;  // longest image stamp - exposure start (exposure + readout), s
  double max_wait_s = 0.5;     // longest a frame waits for the choice to become final, s
  size_t max_triggers = 64;    // unpaired triggers kept; the oldest is dropped beyond
  size_t max_frames = 8;       // frames waiting; the oldest is decided at once beyond
};

// Counts since construction.
struct FramePairingStats {
  uint64_t frames = 0;              // frames added
  uint64_t triggers = 0;            // triggers added
  uint64_t paired = 0;              // frames given a trigger (any decision)
  uint64_t paired_final = 0;        // ... of which with a final choice
  uint64_t unknown = 0;             // frames given none
  uint64_t timeouts = 0;            // frames decided by timeout (paired or not)
  uint64_t overflows = 0;           // frames decided because the queue was full
  uint64_t triggers_unmatched = 0;  // triggers dropped without a frame (frame lost or late)
  uint64_t trigger_restarts = 0;    // a trigger stamped before the previous one (clock reset)
};

class FramePairing {
 public:
  // Throws std::invalid_argument for a non-positive max_latency_s or queue size, or a negative
  // max_wait_s.
  explicit FramePairing(const FramePairingOptions& options);

  // Adds a trigger; returns the frames whose choice it made final, oldest first. A trigger
  // stamped before the previous one is taken for a clock reset: the queued triggers are dropped.
  std::vector<PairedFrame> addTrigger(const TriggerRecord& trigger);

  // Adds a frame (frames must come in stamp order); returns the frames decided now, oldest first:
  // this one when its choice is already final, and the oldest waiting one when the queue is full.
  std::vector<PairedFrame> addFrame(const FrameRecord& frame);

  // Decides the frames that have waited max_wait_s at now_s (or whose arrival lies after now_s:
  // the clock went back); returns them oldest first.
  std::vector<PairedFrame> expire(double now_s);

  // Decides every waiting frame with the triggers there are; returns them oldest first.
  std::vector<PairedFrame> flush();

  const FramePairingStats& stats() const { return stats_; }
  size_t waitingFrames() const { return frames_.size(); }
  size_t queuedTriggers() const { return triggers_.size(); }
  const FramePairingOptions& options() const { return options_; }

 private:
  // Decides frames_.front() and removes it.
  PairedFrame decideFront(PairingDecision decision);
  // Moves every waiting frame whose choice is final, from the front, to `out`.
  void decideFinal(std::vector<PairedFrame>* out);
  void dropTriggersBefore(double stamp_s);

  FramePairingOptions options_;
  std::deque<TriggerRecord> triggers_;  // unpaired, in stamp order
  std::deque<FrameRecord> frames_;      // waiting, in arrival (= stamp) order
  bool any_trigger_ = false;
  double newest_trigger_s_ = 0.0;       // valid when any_trigger_
  FramePairingStats stats_;
};

// FramePairing with the caller's own frames and triggers carried along (the line extractor node's
// and the offline reconstruction's messages): the one place both pair a camera frame with the
// trigger event that exposed it. Frame and Trigger are cheap to copy (shared pointers); a
// default-constructed Trigger stands for "no trigger". Not thread-safe.
template <class Frame, class Trigger>
class FrameTriggerQueue {
 public:
  struct Decided {
    Frame frame;
    Trigger trigger;  // Trigger{} when none matches (the laser is unknown)
    PairingDecision decision = PairingDecision::kFinal;
  };

  explicit FrameTriggerQueue(const FramePairingOptions& options) : pairing_(options) {}

  // A trigger event whose exposure started at exposure_start_s; returns the frames it decided.
  std::vector<Decided> addTrigger(Trigger trigger, double exposure_start_s, uint64_t sequence) {
    const uint64_t id = first_trigger_id_ + triggers_.size();
    triggers_.push_back(std::move(trigger));
    while (triggers_.size() > pairing_.options().max_triggers) {
      triggers_.pop_front();
      ++first_trigger_id_;
    }
    return take(pairing_.addTrigger(TriggerRecord{id, exposure_start_s, sequence}));
  }

  // A frame stamped stamp_s, received at arrival_s (the clock of expire()); returns the frames
  // decided now, those that had waited max_wait_s by arrival_s included.
  std::vector<Decided> addFrame(Frame frame, double stamp_s, double arrival_s) {
    const uint64_t id = next_frame_id_++;
    frames_.emplace(id, std::move(frame));
    std::vector<Decided> out = take(pairing_.addFrame(FrameRecord{id, stamp_s, arrival_s}));
    for (Decided& d : take(pairing_.expire(arrival_s))) out.push_back(std::move(d));
    return out;
  }

  std::vector<Decided> expire(double now_s) { return take(pairing_.expire(now_s)); }
  std::vector<Decided> flush() { return take(pairing_.flush()); }

  const FramePairing& pairing() const { return pairing_; }

 private:
  std::vector<Decided> take(const std::vector<PairedFrame>& paired) {
    std::vector<Decided> out;
    for (const PairedFrame& p : paired) {
      const auto frame = frames_.find(p.frame.id);
      if (frame == frames_.end()) continue;
      Decided d{std::move(frame->second), Trigger{}, p.decision};
      frames_.erase(frame);
      // The pairing holds at most max_triggers triggers, and triggers_ the last that many.
      if (p.trigger && p.trigger->id >= first_trigger_id_ &&
          p.trigger->id - first_trigger_id_ < triggers_.size()) {
        d.trigger = triggers_[p.trigger->id - first_trigger_id_];
      }
      out.push_back(std::move(d));
    }
    return out;
  }

  FramePairing pairing_;
  std::map<uint64_t, Frame> frames_;  // waiting, by FrameRecord::id
  std::deque<Trigger> triggers_;      // TriggerRecord ids first_trigger_id_..
  uint64_t first_trigger_id_ = 0;
  uint64_t next_frame_id_ = 0;
};

}  // namespace scanner
