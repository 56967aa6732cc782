#include "scanner/devices/firmware_link.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "scanner/devices/device_commands.h"

namespace scanner {
namespace {

using SteadyClock = std::chrono::steady_clock;

// The link this thread serves, if it is a link thread: command() on it must serve the link itself.
thread_local const FirmwareLink* tl_link = nullptr;

double secondsBetween(SteadyClock::time_point from, SteadyClock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

SteadyClock::duration toDuration(double seconds) {
  return std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(seconds));
}

// The parser's inter-byte timeout runs on the steady clock: the host clock may be simulated.
uint64_t steadyMicros() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(SteadyClock::now().time_since_epoch())
          .count());
}

std::string formatSeconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", s);
  return text;
}

bool isReply(uint8_t type) {
  return type == scanner_fw::kAck || type == scanner_fw::kNack || type == scanner_fw::kStatus ||
         type == scanner_fw::kHeartbeatReply;
}

}  // namespace

std::string channelName(uint8_t channel) {
  switch (channel) {
    case scanner_fw::kTriggerChannel:
      return "trigger";
    case scanner_fw::kLaserChannel:
      return "laser";
    case scanner_fw::kJointChannel:
      return "joint";
    default:
      return "channel " + std::to_string(channel);
  }
}

std::string messageTypeName(uint8_t type) {
  switch (type) {
    case scanner_fw::kHeartbeat:
      return "kHeartbeat";
    case scanner_fw::kGetStatus:
      return "kGetStatus";
    case scanner_fw::kSetWatchdog:
      return "kSetWatchdog";
    case scanner_fw::kTriggerStart:
      return "kTriggerStart";
    case scanner_fw::kTriggerStop:
      return "kTriggerStop";
    case scanner_fw::kLaserSchedule:
      return "kLaserSchedule";
    case scanner_fw::kLaserPower:
      return "kLaserPower";
    case scanner_fw::kLaserEnable:
      return "kLaserEnable";
    case scanner_fw::kLaserDisable:
      return "kLaserDisable";
    case scanner_fw::kJointVelocity:
      return "kJointVelocity";
    case scanner_fw::kJointPosition:
      return "kJointPosition";
    case scanner_fw::kJointStop:
      return "kJointStop";
    case scanner_fw::kJointHome:
      return "kJointHome";
    case scanner_fw::kJointLimits:
      return "kJointLimits";
    case scanner_fw::kAck:
      return "kAck";
    case scanner_fw::kHeartbeatReply:
      return "kHeartbeatReply";
    case scanner_fw::kStatus:
      return "kStatus";
    case scanner_fw::kNack:
      return "kNack";
    case scanner_fw::kTriggerEvent:
      return "kTriggerEvent";
    case scanner_fw::kEncoderSample:
      return "kEncoderSample";
    case scanner_fw::kError:
      return "kError";
    default: {
      char text[16];
      std::snprintf(text, sizeof(text), "type 0x%02x", type);
      return text;
    }
  }
}

FirmwareLink::FirmwareLink(LinkFactory factory, HostClock clock, FirmwareLinkOptions options)
    : factory_(std::move(factory)),
      clock_(std::move(clock)),
      options_(std::move(options)),
      clock_sync_(options_.clock) {
  if (!factory_ || !clock_) throw std::invalid_argument("FirmwareLink: no link factory or clock");
  if (options_.channel >= scanner_fw::kChannelCount) {
    throw std::invalid_argument("FirmwareLink: unknown channel " +
                                std::to_string(options_.channel) +
                                " (0 trigger, 1 laser, 2 joint)");
  }
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("FirmwareLink: ") + name +
                                  " must be a positive number of seconds, got " + formatSeconds(v));
    }
  };
  positive(options_.heartbeat_period_s, "heartbeat_period_s");
  positive(options_.reply_timeout_s, "reply_timeout_s");
  positive(options_.retry_period_s, "retry_period_s");
  positive(options_.stale_after_s, "stale_after_s");
  positive(options_.probe_period_s, "probe_period_s");
}

FirmwareLink::~FirmwareLink() { stop(); }

void FirmwareLink::stopping() {
  const auto deadline = SteadyClock::now() + toDuration(options_.reply_timeout_s);
  stop_deadline_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          deadline.time_since_epoch()).count();
  stopping_ = true;
}

void FirmwareLink::stop() {
  {
    std::lock_guard<std::mutex> lock(stop_mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (link_) closeLink("the link was shut down");
}

void FirmwareLink::onEvent(EventHandler handler) { on_event_ = std::move(handler); }
void FirmwareLink::onConnect(std::function<void()> handler) { on_connect_ = std::move(handler); }
void FirmwareLink::onLog(LogHandler handler) { on_log_ = std::move(handler); }

void FirmwareLink::start() {
  if (thread_.joinable()) throw std::logic_error("FirmwareLink::start() called twice");
  thread_ = std::thread([this] { run(); });
}

bool FirmwareLink::onLinkThread() const { return tl_link == this; }

std::string FirmwareLink::where() const {
  std::string text = channelName(options_.channel) + " channel";
  if (!link_description_.empty()) text += " (" + link_description_ + ")";
  return text;
}

void FirmwareLink::log(bool error, const std::string& message) {
  if (on_log_) on_log_(error, message);
}

void FirmwareLink::run() {
  tl_link = this;
  while (!stop_) {
    if (!link_) {
      if (!openLink()) {
        std::unique_lock<std::mutex> lock(stop_mutex_);
        stop_cv_.wait_for(lock, toDuration(options_.retry_period_s),
                          [this] { return stop_.load(); });
      }
      continue;
    }
    double wait_s;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      wait_s = secondsBetween(timerNow(), next_heartbeat_);
    }
    serviceOnce(std::min(std::max(wait_s, 0.0), options_.heartbeat_period_s));
  }
}

SteadyClock::time_point FirmwareLink::timerNow() const {
  if (!options_.timers_on_host_clock) return SteadyClock::now();
  return SteadyClock::time_point(toDuration(clock_()));
}

bool FirmwareLink::openLink() {
  std::unique_ptr<ByteLink> link;
  try {
    link = factory_();
    if (!link) throw DeviceError("the link factory returned no link");
  } catch (const std::exception& e) {
    bool first;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      status_.error = e.what();
      first = last_open_error_ != e.what();
      last_open_error_ = e.what();
    }
    // Each distinct error once: a missing port would otherwise log every retry_period_s.
    if (first) {
      log(true, "cannot open the " + channelName(options_.channel) + " channel: " + e.what() +
                    " (retrying every " + formatSeconds(options_.retry_period_s) + " s)");
    }
    return false;
  }
  {
    std::lock_guard<std::mutex> write_lock(write_mutex_);
    std::lock_guard<std::mutex> lock(mutex_);
    link_ = std::move(link);
    link_description_ = link_->describe();
    if (opened_) ++status_.reconnects;
    opened_ = true;
    status_.connected = true;
    status_.answering = false;
    status_.error.clear();
    last_open_error_.clear();
    broken_.clear();
    stale_logged_ = false;
    heartbeats_in_flight_.clear();
    parser_ = scanner_fw::FrameParser();
    // The first heartbeat at once: it arms the device's watchdog and starts the clock sync.
    next_heartbeat_ = timerNow();
    last_frame_ = timerNow();  // the staleness clock starts at the open
  }
  log(false, "connected the " + where());
  if (on_connect_) on_connect_();
  return true;
}

void FirmwareLink::closeLink(const std::string& reason) {
  {
    std::lock_guard<std::mutex> write_lock(write_mutex_);
    std::lock_guard<std::mutex> lock(mutex_);
    link_.reset();
    status_.connected = false;
    status_.answering = false;
    status_.error = reason;
    heartbeats_in_flight_.clear();
    if (pending_ && !pending_->done) {
      pending_->done = true;
      pending_->failure = "the link went down: " + reason;
    }
  }
  replied_.notify_all();
}

void FirmwareLink::serviceOnce(double max_wait_s) {
  std::string broken;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    broken = broken_;
  }
  if (!broken.empty()) {
    log(true, "lost the " + where() + ": " + broken + "; reconnecting");
    closeLink(broken);
    return;
  }

  uint8_t buffer[256];
  size_t n = 0;
  try {
    // Only this thread resets link_, so reading without the write lock is safe.
    n = link_->read(buffer, sizeof(buffer), max_wait_s);
  } catch (const DeviceError& e) {
    log(true, "lost the " + where() + ": " + e.what() + "; reconnecting");
    closeLink(e.what());
    return;
  }
  const double receive_s = clock_();
  const uint64_t now_us = steadyMicros();
  for (size_t i = 0; i < n; ++i) {
    const auto result = parser_.feed(buffer[i], now_us);
    if (result == scanner_fw::FrameParser::kFrame) {
      handleFrame(parser_.frame(), receive_s);
      if (!link_) return;  // a handler's command found the link gone
    } else if (result == scanner_fw::FrameParser::kErrorResult) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.parse_errors;
    }
  }
  if (parser_.poll(now_us) == scanner_fw::FrameParser::kErrorResult) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.parse_errors;
  }

  const auto now = timerNow();
  bool due = false;
  std::string stale_message, waiting_message;
  bool answering_again = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    while (!heartbeats_in_flight_.empty() &&
           secondsBetween(heartbeats_in_flight_.front().sent, now) > options_.reply_timeout_s) {
      heartbeats_in_flight_.pop_front();
      ++status_.missed_replies;
    }
    const double silent_s = secondsBetween(last_frame_, now);
    if (silent_s > options_.stale_after_s) {
      status_.answering = false;
      if (!stale_logged_) {
        stale_logged_ = true;
        if (have_frame_) {
          stale_message = "device not answering on the " + where() + ": no reply for " +
                          formatSeconds(options_.stale_after_s) +
                          " s; is the firmware running? (power-cycle the board)";
        } else {
          // Not an error yet: the device (or the simulator) may still be starting.
          waiting_message = "waiting for the device to answer on the " + where();
        }
        status_.error = have_frame_ ? stale_message : waiting_message;
      }
    } else if (stale_logged_ && have_frame_) {
      stale_logged_ = false;
      answering_again = true;
      status_.answering = true;
      status_.error.clear();
      next_heartbeat_ = now;  // back from probes to heartbeats at once
    }
    due = now >= next_heartbeat_;
    if (due) {
      // A device that stopped answering gets a probe now and then instead of the heartbeat: if
      // only its replies are lost, its watchdog trips and it makes its outputs safe (lasers off).
      // One that has not answered yet has never been armed: it gets the heartbeats, so that its
      // watchdog does not trip while both ends are still starting.
      next_heartbeat_ += toDuration(stale_logged_ && have_frame_ ? options_.probe_period_s
                                                                 : options_.heartbeat_period_s);
      // After a stall (a slow handler) the schedule restarts instead of bursting to catch up.
      if (next_heartbeat_ < now) next_heartbeat_ = now + toDuration(options_.heartbeat_period_s);
    }
  }
  if (!stale_message.empty()) log(true, stale_message);
  if (!waiting_message.empty()) log(false, waiting_message);
  if (answering_again) log(false, "the device answers again on the " + where());
  if (due) sendHeartbeat();
}

void FirmwareLink::sendHeartbeat() {
  uint8_t payload[4];
  scanner_fw::PayloadWriter writer(payload);
  uint8_t seq;
  uint32_t token;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    token = ++heartbeat_token_;
    seq = next_seq_++;
  }
  writer.u32(token);
  const double send_s = clock_();
  const auto sent = timerNow();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    heartbeats_in_flight_.push_back({token, send_s, sent});
    ++status_.heartbeats_sent;
  }
  sendFrame(scanner_fw::kHeartbeat, seq, payload, writer.size(), nullptr);
}

bool FirmwareLink::sendFrame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t size,
                             std::string* error) {
  uint8_t frame[scanner_fw::kMaxFrame];
  const uint16_t length = scanner_fw::encodeFrame(type, seq, payload, size, frame);
  if (length == 0) {
    if (error) {
      *error = messageTypeName(type) + ": payload of " + std::to_string(size) +
               " bytes is longer than the protocol's " + std::to_string(scanner_fw::kMaxPayload);
    }
    return false;
  }
  std::lock_guard<std::mutex> write_lock(write_mutex_);
  if (!link_) {
    if (error) *error = "not connected: the link went down";
    return false;
  }
  try {
    link_->write(frame, length);
  } catch (const DeviceError& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (broken_.empty()) broken_ = e.what();
    if (error) *error = std::string("not connected: ") + e.what();
    return false;
  }
  return true;
}

void FirmwareLink::handleFrame(const scanner_fw::Frame& frame, double host_receive_s) {
  bool reset_clock_log = false;
  uint64_t previous_us = 0, device_us = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_frame_ = timerNow();
    have_frame_ = true;
    if (!stale_logged_) status_.answering = true;
    if (frame.type == scanner_fw::kHeartbeatReply) {
      scanner_fw::PayloadReader reader(frame.payload, frame.size);
      const uint32_t token = reader.u32();
      device_us = reader.u64();
      const uint8_t flags = reader.u8();
      if (reader.ok()) {
        ++status_.heartbeat_replies;
        status_.state_flags = flags;
        // Replies come in order: the heartbeats before this one lost theirs. A token no longer in
        // flight is a reply that came after its timeout: already counted missed.
        bool in_flight = false;
        for (const HeartbeatInFlight& h : heartbeats_in_flight_) in_flight |= h.token == token;
        while (in_flight && heartbeats_in_flight_.front().token != token) {
          heartbeats_in_flight_.pop_front();
          ++status_.missed_replies;
        }
        if (in_flight) {
          const double send_s = heartbeats_in_flight_.front().send_s;
          heartbeats_in_flight_.pop_front();
          if (have_device_us_ && device_us < last_device_us_) {
            // The device restarted: the old map says nothing about its new clock.
            clock_sync_.reset();
            ++status_.clock_resets;
            reset_clock_log = true;
            previous_us = last_device_us_;
          }
          last_device_us_ = device_us;
          have_device_us_ = true;
          clock_sync_.addExchange(send_s, device_us, host_receive_s);
        }
      } else {
        ++status_.parse_errors;
      }
    } else if (isReply(frame.type)) {
      if (frame.type == scanner_fw::kStatus && frame.size >= 1)
        status_.state_flags = frame.payload[0];
      if (frame.type == scanner_fw::kNack) ++status_.nacks;
      // A reply that nobody waits for (it came after its timeout) is dropped.
      if (pending_ && !pending_->done && pending_->seq == frame.seq) {
        pending_->reply = frame;
        pending_->done = true;
        replied_.notify_all();
      }
    } else if (frame.type == scanner_fw::kError) {
      ++status_.device_errors;
    }
  }
  if (reset_clock_log) {
    log(true, "the device on the " + where() + " restarted (its clock went back from " +
                  formatSeconds(previous_us * 1e-6) + " s to " + formatSeconds(device_us * 1e-6) +
                  " s): clock sync restarted");
  }
  if (!isReply(frame.type) && on_event_) on_event_(frame, host_receive_s);
}

bool FirmwareLink::transact(uint8_t type, const uint8_t* payload, uint8_t size, bool want_ack,
                            scanner_fw::Frame* reply, std::string* error) {
  std::string local_error;
  if (!error) error = &local_error;
  std::lock_guard<std::mutex> request_lock(request_mutex_);
  Pending pending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!status_.connected) {
      *error = "not connected: " +
               (status_.error.empty() ? std::string("the link is not open yet") : status_.error);
      return false;
    }
    pending.seq = next_seq_++;
    pending_ = &pending;
  }
  // Clears pending_ on every way out: the reply may otherwise land in a dead frame.
  struct Clear {
    FirmwareLink* self;
    ~Clear() {
      std::lock_guard<std::mutex> lock(self->mutex_);
      self->pending_ = nullptr;
    }
  } clear{this};

  if (!sendFrame(type, pending.seq, payload, size, error)) return false;

  // Once the host is stopping, its simulated clock may have stopped with the simulator: the
  // reply is then awaited on the wall clock, so that the node's last commands cannot hang it.
  const bool wall = stopping_ || !options_.timers_on_host_clock;
  auto now = [&] { return wall ? SteadyClock::now() : timerNow(); };
  const auto deadline = now() + toDuration(options_.reply_timeout_s);
  // A command that began on the simulated clock gives up once the host is stopping.
  auto given_up = [this] {
    return stopping_ && SteadyClock::now().time_since_epoch() >=
                            std::chrono::nanoseconds(stop_deadline_ns_.load());
  };
  if (onLinkThread()) {
    // A handler's command: nobody else reads the link, so serve it here until the reply.
    while (true) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (pending.done) break;
      }
      const auto t = now();
      if (t >= deadline || !link_ || stop_ || given_up()) break;
      serviceOnce(std::min(secondsBetween(t, deadline), options_.heartbeat_period_s));
    }
  }
  std::unique_lock<std::mutex> lock(mutex_);
  while (!pending.done) {
    const auto t = now();
    if (t >= deadline || given_up()) break;
    // The timers' clock may be simulated: wait in wall-clock slices and read it again.
    replied_.wait_for(lock, std::min<SteadyClock::duration>(
                                deadline - t, toDuration(options_.heartbeat_period_s)));
  }
  if (!pending.done) {
    ++status_.missed_replies;
    *error = "no reply to " + messageTypeName(type) + " within " +
             formatSeconds(options_.reply_timeout_s) + " s on the " + where() +
             "; is the firmware running?";
    return false;
  }
  if (!pending.failure.empty()) {
    *error = "not connected: " + pending.failure;
    return false;
  }
  const scanner_fw::Frame& frame = pending.reply;
  if (frame.type == scanner_fw::kNack) {
    scanner_fw::PayloadReader reader(frame.payload, frame.size);
    reader.u8();
    const uint8_t code = reader.u8();
    *error = "NACK " + errorCodeName(code) + " for " + messageTypeName(type);
    return false;
  }
  if (want_ack) {
    scanner_fw::PayloadReader reader(frame.payload, frame.size);
    const uint8_t acked = reader.u8();
    if (frame.type != scanner_fw::kAck || !reader.ok() || acked != type) {
      *error = "unexpected reply " + messageTypeName(frame.type) + " to " + messageTypeName(type) +
               " on the " + where();
      return false;
    }
  }
  if (reply) *reply = frame;
  return true;
}

bool FirmwareLink::command(uint8_t type, const uint8_t* payload, uint8_t size, std::string* error) {
  return transact(type, payload, size, true, nullptr, error);
}

bool FirmwareLink::request(uint8_t type, const uint8_t* payload, uint8_t size,
                           scanner_fw::Frame* reply, std::string* error) {
  return transact(type, payload, size, false, reply, error);
}

LinkStatus FirmwareLink::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  LinkStatus s = status_;
  if (have_frame_) s.last_reply_age_s = secondsBetween(last_frame_, timerNow());
  s.clock = clock_sync_.estimate();
  return s;
}

std::optional<double> FirmwareLink::toHost(uint64_t device_us) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return clock_sync_.toHost(device_us);
}

}  // namespace scanner
