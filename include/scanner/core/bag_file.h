// Reads ROS bag files (format 2.0) record by record, without rosbag and without needing the bag's
// index: a bag cut off by a killed recorder or a full disk reads up to where it ends, and a
// damaged chunk is found where it is, with what came before it kept. Messages come in file order,
// the order the recorder received them; chunks may be uncompressed, LZ4 or BZ2. ROS-free: a
// message is its serialised bytes and its connection (topic, type).
//
// BagMessageStream reads on one thread and decompresses and decodes chunks on others, handing the
// messages on in order; decode() runs on those threads and makes the caller's object of a message
// (or skips it), so that deserialising costs the consumer nothing.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace scanner {

// A bag that cannot be read at all: what() names the file and the fix.
class BagFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct BagConnection {
  uint32_t id = 0;
  std::string topic;     // as recorded: "/camera/image_raw"
  std::string type;      // "sensor_msgs/Image"
  std::string md5sum;
  bool latching = false;
};

// The connections a complete bag lists in its index, read without going through the chunks;
// empty when the bag has no index (it was cut off). Throws BagFileError for a file that is no bag
// (or cannot be opened).
std::optional<std::vector<BagConnection>> indexedBagConnections(const std::string& path);

struct BagStreamOptions {
  int decode_threads = 2;
  size_t max_chunks_ahead = 8;  // chunks read or decoded and not yet taken; bounds the memory
};

class BagMessageStream {
 public:
  // What a message is to the consumer, made on a decoding thread: null skips it. Throws
  // std::exception for a message that does not deserialise (the stream then ends there, as at
  // damage).
  using Decode = std::function<std::shared_ptr<void>(const BagConnection& connection,
                                                     double time_s, const uint8_t* data,
                                                     uint32_t size)>;
  struct Item {
    const BagConnection* connection = nullptr;  // valid for the stream's life
    double time_s = 0.0;                        // when the recorder received it
    std::shared_ptr<void> value;                // decode()'s
  };

  // Opens the bag and starts reading; throws BagFileError when it is no bag version 2.0.
  BagMessageStream(const std::string& path, Decode decode, BagStreamOptions options = {});
  // Stops the threads (the messages not taken are dropped).
  ~BagMessageStream();
  BagMessageStream(const BagMessageStream&) = delete;
  BagMessageStream& operator=(const BagMessageStream&) = delete;

  // The next message decode() kept, in file order; false at the end of the file or at damage.
  bool next(Item* item);
  // After next() gave false: "" at a clean end, else where and how the bag is damaged or cut off
  // ("the bag is damaged in chunk 12, after the message recorded at 3.160 s (LZ4: ...)").
  std::string problem() const;
  // How far the reading has come, for progress: bytes read of the file's size.
  uint64_t bytesRead() const;
  uint64_t fileSize() const { return file_size_; }

 private:
  struct Chunk;
  struct Decoded;
  void readLoop();
  void decodeLoop();
  // The stream stops before `chunk`, or after it (keep_chunk: its messages before the damage are
  // handed on).
  void fail(size_t chunk, const std::string& what, bool keep_chunk = false);
  // Decodes chunk k's records: connections registered, messages decoded. "" or the damage.
  std::string decodeChunk(size_t k, const Chunk& chunk, std::deque<Item>* out);
  const BagConnection* connection(uint32_t id, size_t chunk);

  const std::string path_;
  const Decode decode_;
  const BagStreamOptions options_;
  uint64_t file_size_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::pair<size_t, std::shared_ptr<Chunk>>> raw_;  // read, not yet decoded
  std::vector<std::vector<char>> spare_;  // decoded chunks' buffers, for the next reads
  std::map<size_t, std::deque<Item>> decoded_;                 // chunk -> its messages
  std::map<uint32_t, std::unique_ptr<BagConnection>> connections_;
  size_t connections_done_ = 0;  // every chunk below this one has registered its connections
  std::vector<bool> registered_;  // chunk k's connection records registered
  size_t next_chunk_ = 0;         // the one next() takes next
  size_t chunks_read_ = 0;
  bool reading_done_ = false, stop_ = false;
  size_t error_chunk_ = SIZE_MAX;  // the first chunk not handed on
  size_t error_at_ = 0;            // the chunk the damage is in
  std::string error_;
  uint64_t bytes_read_ = 0;
  double last_time_s_ = 0.0;      // of the last message handed on
  std::deque<Item> current_;      // the chunk being taken (consumer thread only)
  std::vector<std::thread> threads_;
};

// The first message on `topic` in a bag as its raw bytes (std_msgs/String: use stringMessage),
// reading the chunks in order and stopping there; empty when the bag has none. Uses the index,
// when the bag has one, to know at once that it has none. Throws BagFileError for a file that
// is no bag.
std::optional<std::vector<uint8_t>> firstBagMessage(const std::string& path,
                                                    const std::string& topic);
// The text of a serialised std_msgs/String; throws BagFileError when it is malformed.
std::string stringMessage(const std::vector<uint8_t>& data);

}  // namespace scanner
