#include "scanner/core/frame_pairing.h"

#include <iterator>
#include <stdexcept>

namespace scanner {

FramePairing::FramePairing(const FramePairingOptions& options) : options_(options) {
  if (!(options_.max_latency_s > 0)) {
    throw std::invalid_argument("frame pairing max_latency_s must be positive");
  }
  if (!(options_.max_wait_s >= 0)) {
    throw std::invalid_argument("frame pairing max_wait_s must not be negative");
  }
  if (options_.max_triggers < 1 || options_.max_frames < 1) {
    throw std::invalid_argument("frame pairing queue sizes must be at least 1");
  }
}

void FramePairing::dropTriggersBefore(double stamp_s) {
  while (!triggers_.empty() && triggers_.front().exposure_start_s < stamp_s) {
    triggers_.pop_front();
    ++stats_.triggers_unmatched;
  }
}

PairedFrame FramePairing::decideFront(PairingDecision decision) {
  PairedFrame out;
  out.frame = frames_.front();
  out.decision = decision;
  frames_.pop_front();
  const double t = out.frame.stamp_s;
  // The queue is in stamp order, so the latest candidate is the last one not after t.
  for (auto it = triggers_.rbegin(); it != triggers_.rend(); ++it) {
    if (it->exposure_start_s > t) continue;
    if (it->exposure_start_s >= t - options_.max_latency_s) {
      out.trigger = *it;
      // Monotonic: the triggers before the paired one can no longer have a frame.
      const auto paired = std::prev(it.base());
      const auto dropped = paired - triggers_.begin();
      stats_.triggers_unmatched += static_cast<uint64_t>(dropped);
      triggers_.erase(triggers_.begin(), std::next(paired));
    }
    break;
  }
  // Later frames have later stamps: triggers older than this frame's window are out of reach.
  dropTriggersBefore(t - options_.max_latency_s);

  if (out.trigger) {
    ++stats_.paired;
    if (decision == PairingDecision::kFinal) ++stats_.paired_final;
  } else {
    ++stats_.unknown;
  }
  if (decision == PairingDecision::kTimeout) ++stats_.timeouts;
  if (decision == PairingDecision::kOverflow) ++stats_.overflows;
  return out;
}

void FramePairing::decideFinal(std::vector<PairedFrame>* out) {
  while (!frames_.empty() && any_trigger_ && newest_trigger_s_ > frames_.front().stamp_s) {
    out->push_back(decideFront(PairingDecision::kFinal));
  }
}

std::vector<PairedFrame> FramePairing::addTrigger(const TriggerRecord& trigger) {
  ++stats_.triggers;
  if (any_trigger_ && trigger.exposure_start_s < newest_trigger_s_) {
    // A clock reset (simulator restart, bag loop): the old triggers belong to another time line.
    stats_.triggers_unmatched += triggers_.size();
    triggers_.clear();
    ++stats_.trigger_restarts;
  }
  triggers_.push_back(trigger);
  any_trigger_ = true;
  newest_trigger_s_ = trigger.exposure_start_s;
  while (triggers_.size() > options_.max_triggers) {
    triggers_.pop_front();
    ++stats_.triggers_unmatched;
  }
  std::vector<PairedFrame> out;
  decideFinal(&out);
  return out;
}

std::vector<PairedFrame> FramePairing::addFrame(const FrameRecord& frame) {
  ++stats_.frames;
  frames_.push_back(frame);
  std::vector<PairedFrame> out;
  while (frames_.size() > options_.max_frames) {
    out.push_back(decideFront(PairingDecision::kOverflow));
  }
  decideFinal(&out);
  return out;
}

std::vector<PairedFrame> FramePairing::expire(double now_s) {
  std::vector<PairedFrame> out;
  while (!frames_.empty()) {
    const double waited = now_s - frames_.front().arrival_s;
    if (waited < options_.max_wait_s && waited >= 0) break;
    out.push_back(decideFront(PairingDecision::kTimeout));
  }
  return out;
}

std::vector<PairedFrame> FramePairing::flush() {
  std::vector<PairedFrame> out;
  while (!frames_.empty()) out.push_back(decideFront(PairingDecision::kFlush));
  return out;
}

}  // namespace scanner
