// Pairing of camera frames with trigger events by stamp (include/scanner/core/frame_pairing.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <stdexcept>
#include <vector>

#include "scanner/core/frame_pairing.h"

namespace scanner {
namespace {

// The simulator's timing: exposure 0.4 ms, image stamped 15 ms after the exposure ends.
constexpr double kExposure_s = 0.0004;
constexpr double kLatency_s = 0.015;

class FramePairingTest : public ::testing::Test {
 protected:
  FramePairingTest() { options_.max_latency_s = 0.05; }

  static TriggerRecord trigger(uint64_t sequence, double start_s) {
    return TriggerRecord{sequence, start_s, sequence};
  }
  // A frame of the trigger starting at start_s, received when it is stamped.
  static FrameRecord frameOf(uint64_t id, double start_s) {
    const double stamp = start_s + kExposure_s + kLatency_s;
    return FrameRecord{id, stamp, stamp};
  }
  // Appends `more` to `all_`.
  void collect(const std::vector<PairedFrame>& more) {
    all_.insert(all_.end(), more.begin(), more.end());
  }

  FramePairingOptions options_;
  std::vector<PairedFrame> all_;
};

TEST_F(FramePairingTest, TriggerFirstIsPairedOnceTheNextTriggerComes) {
  FramePairing pairing(options_);
  const double period = 0.1;
  for (uint64_t k = 0; k < 5; ++k) {
    collect(pairing.addTrigger(trigger(k, 1.0 + k * period)));
    collect(pairing.addFrame(frameOf(k, 1.0 + k * period)));
    // Not final yet: a later trigger could still start before the frame's stamp.
    EXPECT_EQ(all_.size(), k);
  }
  collect(pairing.addTrigger(trigger(5, 1.5)));
  ASSERT_EQ(all_.size(), 5u);
  for (uint64_t k = 0; k < 5; ++k) {
    EXPECT_EQ(all_[k].frame.id, k);
    ASSERT_TRUE(all_[k].trigger.has_value());
    EXPECT_EQ(all_[k].trigger->sequence, k);
    EXPECT_EQ(all_[k].decision, PairingDecision::kFinal);
  }
  EXPECT_EQ(pairing.stats().paired, 5u);
  EXPECT_EQ(pairing.stats().paired_final, 5u);
  EXPECT_EQ(pairing.stats().unknown, 0u);
  EXPECT_EQ(pairing.stats().triggers_unmatched, 0u);
  EXPECT_EQ(pairing.queuedTriggers(), 1u);  // trigger 5, waiting for its frame
}

TEST_F(FramePairingTest, FrameBeforeItsTriggerWaitsForIt) {
  FramePairing pairing(options_);
  collect(pairing.addFrame(frameOf(7, 2.0)));
  collect(pairing.addTrigger(trigger(70, 2.0)));
  EXPECT_TRUE(all_.empty());
  collect(pairing.addTrigger(trigger(71, 2.1)));
  ASSERT_EQ(all_.size(), 1u);
  ASSERT_TRUE(all_[0].trigger.has_value());
  EXPECT_EQ(all_[0].trigger->sequence, 70u);
  // Already final when it arrives: the trigger after it is known.
  collect(pairing.addFrame(frameOf(8, 2.1)));
  collect(pairing.addTrigger(trigger(72, 2.2)));
  ASSERT_EQ(all_.size(), 2u);
  EXPECT_EQ(all_[1].trigger->sequence, 71u);
}

TEST_F(FramePairingTest, TakesTheLatestTriggerInTheWindow) {
  // 41 fps: the previous exposure started 24 ms before this one, inside the 50 ms window.
  FramePairing pairing(options_);
  const double period = 1.0 / 41.0;
  collect(pairing.addTrigger(trigger(0, 5.0)));
  collect(pairing.addTrigger(trigger(1, 5.0 + period)));
  const FrameRecord f1 = frameOf(1, 5.0 + period);  // frame 0 was lost
  ASSERT_GE(5.0, f1.stamp_s - options_.max_latency_s) << "both triggers must be candidates";
  collect(pairing.addFrame(f1));
  collect(pairing.addTrigger(trigger(2, 5.0 + 2 * period)));
  ASSERT_EQ(all_.size(), 1u);
  ASSERT_TRUE(all_[0].trigger.has_value());
  EXPECT_EQ(all_[0].trigger->sequence, 1u);
  EXPECT_EQ(pairing.stats().triggers_unmatched, 1u);  // trigger 0, whose frame was lost
}

TEST_F(FramePairingTest, WindowBoundsAreInclusiveAndLaterTriggersNeverMatch) {
  FramePairing pairing(options_);
  // Exposure start exactly max_latency before the stamp: a candidate.
  collect(pairing.addTrigger(trigger(0, 10.0)));
  collect(pairing.addFrame(FrameRecord{0, 10.05, 10.05}));
  collect(pairing.addTrigger(trigger(1, 10.06)));
  ASSERT_EQ(all_.size(), 1u);
  ASSERT_TRUE(all_[0].trigger.has_value());
  EXPECT_EQ(all_[0].trigger->sequence, 0u);
  // Exposure start equal to the stamp: a candidate; starting after the stamp: never.
  collect(pairing.addFrame(FrameRecord{1, 10.06, 10.06}));
  collect(pairing.addTrigger(trigger(2, 10.0601)));
  ASSERT_EQ(all_.size(), 2u);
  ASSERT_TRUE(all_[1].trigger.has_value());
  EXPECT_EQ(all_[1].trigger->sequence, 1u);
  // Just outside the window: unknown, although it is the only trigger there is.
  FramePairing narrow(options_);
  narrow.addTrigger(trigger(0, 20.0));
  const auto out = narrow.addFrame(FrameRecord{0, 20.0501, 20.0501});
  EXPECT_TRUE(out.empty());
  const auto late = narrow.addTrigger(trigger(1, 20.1));
  ASSERT_EQ(late.size(), 1u);
  EXPECT_FALSE(late[0].trigger.has_value());
  EXPECT_EQ(narrow.stats().unknown, 1u);
}

TEST_F(FramePairingTest, ALostTriggerLeavesItsFrameUnknownNotTheOlderTrigger) {
  FramePairing pairing(options_);
  const double period = 1.0 / 41.0;  // the previous trigger lies inside the window
  collect(pairing.addTrigger(trigger(0, 3.0)));
  collect(pairing.addFrame(frameOf(0, 3.0)));
  // Trigger 1 is lost; frame 1 arrives, then trigger 2.
  collect(pairing.addFrame(frameOf(1, 3.0 + period)));
  collect(pairing.addTrigger(trigger(2, 3.0 + 2 * period)));
  collect(pairing.addFrame(frameOf(2, 3.0 + 2 * period)));
  collect(pairing.addTrigger(trigger(3, 3.0 + 3 * period)));
  ASSERT_EQ(all_.size(), 3u);
  EXPECT_EQ(all_[0].trigger->sequence, 0u);
  EXPECT_FALSE(all_[1].trigger.has_value()) << "trigger 0 is already paired";
  ASSERT_TRUE(all_[2].trigger.has_value());
  EXPECT_EQ(all_[2].trigger->sequence, 2u);
}

TEST_F(FramePairingTest, WithoutTriggersFramesTimeOutAsUnknown) {
  options_.max_wait_s = 0.5;
  FramePairing pairing(options_);
  collect(pairing.addFrame(FrameRecord{0, 1.0, 100.0}));
  collect(pairing.addFrame(FrameRecord{1, 1.1, 100.1}));
  collect(pairing.expire(100.49));
  EXPECT_TRUE(all_.empty());
  collect(pairing.expire(100.5));
  ASSERT_EQ(all_.size(), 1u);
  EXPECT_EQ(all_[0].frame.id, 0u);
  EXPECT_FALSE(all_[0].trigger.has_value());
  EXPECT_EQ(all_[0].decision, PairingDecision::kTimeout);
  collect(pairing.expire(101.0));
  ASSERT_EQ(all_.size(), 2u);
  EXPECT_EQ(pairing.stats().unknown, 2u);
  EXPECT_EQ(pairing.stats().timeouts, 2u);
  EXPECT_EQ(pairing.waitingFrames(), 0u);
}

TEST_F(FramePairingTest, TimeoutTakesTheBestCandidateWhenTriggersStop) {
  FramePairing pairing(options_);
  collect(pairing.addTrigger(trigger(9, 4.0)));
  collect(pairing.addFrame(FrameRecord{0, 4.02, 50.0}));
  collect(pairing.expire(50.0 + options_.max_wait_s));
  ASSERT_EQ(all_.size(), 1u);
  ASSERT_TRUE(all_[0].trigger.has_value());
  EXPECT_EQ(all_[0].trigger->sequence, 9u);
  EXPECT_EQ(all_[0].decision, PairingDecision::kTimeout);
  EXPECT_EQ(pairing.stats().paired, 1u);
  EXPECT_EQ(pairing.stats().paired_final, 0u);
}

TEST_F(FramePairingTest, QueuesAreBounded) {
  options_.max_frames = 2;
  options_.max_triggers = 3;
  FramePairing pairing(options_);
  collect(pairing.addFrame(FrameRecord{0, 1.0, 1.0}));
  collect(pairing.addFrame(FrameRecord{1, 1.1, 1.1}));
  EXPECT_TRUE(all_.empty());
  collect(pairing.addFrame(FrameRecord{2, 1.2, 1.2}));
  ASSERT_EQ(all_.size(), 1u);
  EXPECT_EQ(all_[0].frame.id, 0u);
  EXPECT_EQ(all_[0].decision, PairingDecision::kOverflow);
  EXPECT_EQ(pairing.waitingFrames(), 2u);

  FramePairing triggers_only(options_);
  for (uint64_t k = 0; k < 5; ++k) triggers_only.addTrigger(trigger(k, 1.0 + 0.1 * k));
  EXPECT_EQ(triggers_only.queuedTriggers(), 3u);
  EXPECT_EQ(triggers_only.stats().triggers_unmatched, 2u);
}

TEST_F(FramePairingTest, ATriggerStampedBeforeThePreviousOneRestartsTheTimeLine) {
  FramePairing pairing(options_);
  pairing.addTrigger(trigger(0, 10.0));
  pairing.addTrigger(trigger(1, 10.1));
  pairing.addTrigger(trigger(0, 1.0));  // the simulator restarted
  EXPECT_EQ(pairing.stats().trigger_restarts, 1u);
  EXPECT_EQ(pairing.stats().triggers_unmatched, 2u);
  collect(pairing.addFrame(frameOf(0, 1.0)));
  collect(pairing.addTrigger(trigger(1, 1.1)));
  ASSERT_EQ(all_.size(), 1u);
  ASSERT_TRUE(all_[0].trigger.has_value());
  EXPECT_EQ(all_[0].trigger->exposure_start_s, 1.0);
}

TEST_F(FramePairingTest, FlushDecidesEverything) {
  FramePairing pairing(options_);
  pairing.addTrigger(trigger(0, 1.0));
  pairing.addFrame(frameOf(0, 1.0));
  pairing.addFrame(frameOf(1, 1.1));
  const auto out = pairing.flush();
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].trigger.has_value());
  EXPECT_FALSE(out[1].trigger.has_value());
  EXPECT_EQ(out[1].decision, PairingDecision::kFlush);
}

TEST_F(FramePairingTest, RejectsImpossibleOptions) {
  FramePairingOptions o;
  o.max_latency_s = 0.0;
  EXPECT_THROW(FramePairing{o}, std::invalid_argument);
  o = FramePairingOptions();
  o.max_wait_s = -1.0;
  EXPECT_THROW(FramePairing{o}, std::invalid_argument);
  o = FramePairingOptions();
  o.max_frames = 0;
  EXPECT_THROW(FramePairing{o}, std::invalid_argument);
}

// 41 fps with jittered exposure, readout latency and trigger delivery, frames and triggers lost
// at random, frames sometimes arriving before their trigger event: every frame whose trigger
// arrived gets exactly that trigger, every other frame is unknown, and all leave in order.
TEST_F(FramePairingTest, RandomStreamIsPairedExactly) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> exposure(0.0002, 0.004), latency(0.006, 0.012),
      trigger_delay(0.0, 0.03), unit(0.0, 1.0);
  const double period = 1.0 / 41.0;
  options_.max_latency_s = 0.02;  // exposure + latency <= 16 ms; the previous trigger is outside
  options_.max_wait_s = 0.2;
  FramePairing pairing(options_);

  struct Event {
    double arrival_s;
    bool is_trigger;
    uint64_t k;
    double stamp_s;
  };
  std::vector<Event> events;
  std::vector<bool> trigger_lost, frame_lost;
  double last_trigger_arrival = 0.0;
  uint64_t frames_first = 0;  // frames that arrive before their trigger event
  const uint64_t n = 2000;
  for (uint64_t k = 0; k < n; ++k) {
    const double start = 100.0 + k * period;
    trigger_lost.push_back(unit(rng) < 0.05);
    frame_lost.push_back(unit(rng) < 0.05);
    // Trigger events arrive in stamp order, up to 30 ms late (after their frame, often).
    last_trigger_arrival = std::max(last_trigger_arrival, start + trigger_delay(rng));
    if (!trigger_lost.back()) events.push_back({last_trigger_arrival, true, k, start});
    const double stamp = start + exposure(rng) + latency(rng);
    if (!frame_lost.back()) events.push_back({stamp + 0.001, false, k, stamp});
    const bool both = !trigger_lost.back() && !frame_lost.back();
    frames_first += both && stamp + 0.001 < last_trigger_arrival;
  }
  ASSERT_GT(frames_first, n / 10) << "the stream must exercise frames that come first";
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.arrival_s < b.arrival_s; });
  for (const Event& e : events) {
    if (e.is_trigger) {
      collect(pairing.addTrigger(TriggerRecord{e.k, e.stamp_s, e.k}));
    } else {
      collect(pairing.addFrame(FrameRecord{e.k, e.stamp_s, e.arrival_s}));
    }
    collect(pairing.expire(e.arrival_s));
  }
  collect(pairing.flush());

  uint64_t expected_frames = 0, expected_paired = 0;
  for (uint64_t k = 0; k < n; ++k) {
    if (frame_lost[k]) continue;
    ++expected_frames;
    if (!trigger_lost[k]) ++expected_paired;
  }
  ASSERT_EQ(all_.size(), expected_frames);
  uint64_t wrong = 0;
  for (size_t i = 0; i < all_.size(); ++i) {
    if (i > 0) {
      EXPECT_GT(all_[i].frame.id, all_[i - 1].frame.id) << "frames leave in order";
    }
    const uint64_t k = all_[i].frame.id;
    const bool right = trigger_lost[k] ? !all_[i].trigger.has_value()
                                       : all_[i].trigger.has_value() && all_[i].trigger->id == k;
    if (!right) ++wrong;
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(pairing.stats().paired, expected_paired);
  EXPECT_EQ(pairing.stats().unknown, expected_frames - expected_paired);
  EXPECT_EQ(pairing.stats().timeouts, 0u) << "the next trigger always came within max_wait_s";
  // Every trigger is paired, dropped or still queued; the dropped and queued ones are exactly
  // those whose frame was lost.
  uint64_t lonely_triggers = 0;
  for (uint64_t k = 0; k < n; ++k) lonely_triggers += !trigger_lost[k] && frame_lost[k];
  const FramePairingStats& s = pairing.stats();
  EXPECT_EQ(s.triggers, s.paired + s.triggers_unmatched + pairing.queuedTriggers());
  EXPECT_EQ(s.triggers_unmatched + pairing.queuedTriggers(), lonely_triggers);
}

}  // namespace
}  // namespace scanner
