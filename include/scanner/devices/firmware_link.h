// The host side of one channel of the scanner's microcontroller (firmware/src/protocol.h): opens
// the channel's byte link and keeps it open (retrying), sends heartbeats that feed the channel's
// watchdog and the clock sync, sends commands and waits for their replies, and hands the device's
// events to a handler. ROS-free.
//
// Threading: one link thread (start()) opens, reads, parses and sends heartbeats. The handlers
// run on that thread and should return quickly. They may call command() and request(): on the
// link thread these serve the link themselves while they wait, so further events can reach the
// event handler from inside a handler. command(), request(), status() and toHost() may be called
// from any thread, concurrently.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "protocol.h"
#include "scanner/core/clock_sync.h"
#include "scanner/devices/byte_link.h"

namespace scanner {

// A snapshot of one channel's link.
struct LinkStatus {
  bool connected = false;  // the link is open
  bool answering = false;  // connected, and a frame from the device within stale_after_s
  std::string error;  // the last connection error, or "device not answering ..."; "" while none
  double last_reply_age_s = std::numeric_limits<double>::infinity();  // since any device frame
  uint64_t heartbeats_sent = 0;
  uint64_t heartbeat_replies = 0;
  uint64_t missed_replies = 0;  // requests and heartbeats with no reply within reply_timeout_s
  uint64_t nacks = 0;
  uint64_t device_errors = 0;  // kError events from the device
  uint64_t reconnects = 0;     // opens after the first one
  uint64_t parse_errors = 0;   // bytes from the device that did not make a valid frame
  uint64_t clock_resets = 0;   // the device's clock went back (it restarted)
  uint8_t state_flags = 0;     // scanner_fw::StateFlags of the latest kHeartbeatReply/kStatus
  ClockSyncEstimate clock;     // device -> host clock
};

struct FirmwareLinkOptions {
  uint8_t channel = scanner_fw::kTriggerChannel;  // for messages: scanner_fw::Channel
  double heartbeat_period_s = 0.05;  // must be well below the firmware's watchdog (200 ms lasers)
  double reply_timeout_s = 0.25;     // a command or request with no reply this long fails
  double retry_period_s = 2.0;       // between attempts to open the link
  double stale_after_s = 0.5;        // no frame from the device this long -> "device not answering"
  // While the device does not answer after it has answered, a heartbeat only this often (a
  // probe), so that a device whose replies are lost still sees its watchdog trip (longer than
  // the firmware's watchdogs). Before its first answer it gets every heartbeat.
  double probe_period_s = 1.0;
  // Heartbeats, reply timeouts and staleness on the HostClock rather than the steady clock: the
  // simulator's device lives on simulated time, which stands still while a frame renders (a
  // coded frame takes seconds); on the wall clock it would seem not to answer.
  bool timers_on_host_clock = false;
  ClockSyncOptions clock;
};

// "trigger", "laser", "joint" ("channel 7" otherwise).
std::string channelName(uint8_t channel);
// "kTriggerStart", "kHeartbeatReply", ... ("type 0x7a" otherwise).
std::string messageTypeName(uint8_t type);

class FirmwareLink {
 public:
  // Opens the link; throws DeviceError.
  using LinkFactory = std::function<std::unique_ptr<ByteLink>()>;
  // The host's clock, seconds (ROS time in a node, so that simulated time works).
  using HostClock = std::function<double()>;
  // A device event (kTriggerEvent, kEncoderSample, kError) and the host time it was read at.
  using EventHandler = std::function<void(const scanner_fw::Frame& frame, double host_receive_s)>;
  using LogHandler = std::function<void(bool error, const std::string& message)>;

  // Does not open the link yet (start()). Throws std::invalid_argument for non-positive periods
  // or timeouts, or an unknown channel.
  FirmwareLink(LinkFactory factory, HostClock clock, FirmwareLinkOptions options);
  // Stops the thread and closes the link (the device's watchdog then makes its outputs safe).
  ~FirmwareLink();
  // The same, keeping the object: no handler runs once it returns, and commands fail. For an
  // owner whose handlers read what it is about to take down.
  void stop();
  FirmwareLink(const FirmwareLink&) = delete;
  FirmwareLink& operator=(const FirmwareLink&) = delete;

  // Handlers; set them before start(). They run on the link thread (see the top).
  void onEvent(EventHandler handler);
  void onConnect(std::function<void()> handler);  // after each successful open
  void onLog(LogHandler handler);  // connection changes; each distinct open error once

  // Starts the link thread: opens the link (retrying every retry_period_s), reads and parses, and
  // sends a heartbeat every heartbeat_period_s. Throws std::logic_error when called twice.
  void start();

  // Sends a command and waits for its kAck. False with *error otherwise, e.g. "NACK bad argument
  // for kTriggerStart", "no reply to kTriggerStart within 0.25 s", "not connected: <reason>".
  // Thread-safe; error may be null.
  bool command(uint8_t type, const uint8_t* payload, uint8_t size, std::string* error);
  // Sends a request and waits for any reply with its seq (kGetStatus -> kStatus; a kNack fails).
  bool request(uint8_t type, const uint8_t* payload, uint8_t size, scanner_fw::Frame* reply,
               std::string* error);

  // The host is shutting down: from now on command() and request() wait for their replies on
  // the wall clock, even with timers_on_host_clock (a simulated clock stops with its simulator),
  // so that the commands that leave the device safe end within reply_timeout_s; one already
  // waiting gives up reply_timeout_s of the wall clock after this call. Thread-safe.
  void stopping();

  LinkStatus status() const;
  // The host time (seconds, HostClock's) of a device instant, through the clock sync fed by the
  // heartbeat replies; empty before the first reply.
  std::optional<double> toHost(uint64_t device_us) const;
  const FirmwareLinkOptions& options() const { return options_; }

 private:
  struct Pending {
    uint8_t seq = 0;
    bool done = false;
    scanner_fw::Frame reply;
    std::string failure;  // set instead of reply when the link went down
  };
  struct HeartbeatInFlight {
    uint32_t token;
    double send_s;                               // HostClock
    std::chrono::steady_clock::time_point sent;  // for the reply timeout
  };

  void run();
  bool openLink();
  void closeLink(const std::string& reason);
  // One pass of the link thread over an open link: waits up to max_wait_s for bytes, parses them,
  // sends the heartbeat when due and expires the heartbeats left unanswered.
  void serviceOnce(double max_wait_s);
  void handleFrame(const scanner_fw::Frame& frame, double host_receive_s);
  void sendHeartbeat();
  // Writes one frame; false (and the link marked broken) when it could not be written.
  bool sendFrame(uint8_t type, uint8_t seq, const uint8_t* payload, uint8_t size,
                 std::string* error);
  bool transact(uint8_t type, const uint8_t* payload, uint8_t size, bool want_ack,
                scanner_fw::Frame* reply, std::string* error);
  void log(bool error, const std::string& message);
  std::string where() const;  // "trigger channel (serial /dev/x at 115200 baud)"
  bool onLinkThread() const;

  LinkFactory factory_;
  HostClock clock_;
  // Now on the clock the timers run on (options_.timers_on_host_clock).
  std::chrono::steady_clock::time_point timerNow() const;
  FirmwareLinkOptions options_;
  EventHandler on_event_;
  std::function<void()> on_connect_;
  LogHandler on_log_;

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> stopping_{false};
  std::atomic<int64_t> stop_deadline_ns_{0};  // steady clock: a waiting command gives up then
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;  // wakes the retry wait

  // Lock order: request_mutex_, then write_mutex_, then mutex_.
  std::mutex request_mutex_;  // one command or request in flight at a time
  std::mutex write_mutex_;    // guards link_ for writers; the link thread resets it under this
  std::unique_ptr<ByteLink> link_;
  std::string link_description_;
  // Guards everything below.
  mutable std::mutex mutex_;
  std::condition_variable replied_;
  LinkStatus status_;
  std::string broken_;           // a writer's failure, for the link thread to close the link on
  std::string last_open_error_;  // logged once until it changes
  bool stale_logged_ = false;
  bool opened_ = false;  // the link was open once: later opens are reconnects
  std::chrono::steady_clock::time_point last_frame_;  // any valid frame from the device
  bool have_frame_ = false;
  std::chrono::steady_clock::time_point next_heartbeat_;
  ClockSync clock_sync_;
  uint64_t last_device_us_ = 0;
  bool have_device_us_ = false;
  uint8_t next_seq_ = 0;
  uint32_t heartbeat_token_ = 0;
  std::deque<HeartbeatInFlight> heartbeats_in_flight_;  // oldest first
  Pending* pending_ = nullptr;      // the command or request waiting for its reply
  scanner_fw::FrameParser parser_;  // link thread only
};

}  // namespace scanner
