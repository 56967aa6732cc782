#include "scanner/core/bag_file.h"

#include <bzlib.h>
#include <lz4frame.h>

#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace scanner {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr size_t kMagicSize = 13;
constexpr uint32_t kMaxHeader = 64u << 20;  // no real record header comes near this
constexpr uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpChunk = 0x05, kOpConnection = 0x07;

// A record header's fields (bag format 2.0: each a 4-byte length, then name=value).
class RecordHeader {
 public:
  RecordHeader(const char* data, size_t size) : data_(data), size_(size) {}
  // The value of field `name`; "" when absent or the header is malformed.
  std::string field(const std::string& name) const {
    size_t p = 0;
    while (p + 4 <= size_) {
      uint32_t len;
      std::memcpy(&len, data_ + p, 4);
      p += 4;
      if (len > size_ - p) break;
      if (len > name.size() && std::memcmp(data_ + p, name.data(), name.size()) == 0 &&
          data_[p + name.size()] == '=') {
        return std::string(data_ + p + name.size() + 1, len - name.size() - 1);
      }
      p += len;
    }
    return "";
  }
  int op() const {
    const std::string v = field("op");
    return v.size() == 1 ? static_cast<uint8_t>(v[0]) : -1;
  }
  template <class T>
  std::optional<T> binary(const std::string& name) const {
    const std::string v = field(name);
    if (v.size() != sizeof(T)) return std::nullopt;
    T out;
    std::memcpy(&out, v.data(), sizeof(T));
    return out;
  }

 private:
  const char* data_;
  size_t size_;
};

// XXH32 (the xxHash specification, the content checksum of an LZ4 frame). Debian's liblz4
// verifies it at a fifth of the speed this loop reaches here (1.3 against 7 GB/s, one core), and
// a revolution's bag holds 2.6 GB of images: the checksum was the larger part of decoding it.
uint32_t xxh32(const uint8_t* p, size_t len) {
  constexpr uint32_t kP1 = 2654435761u, kP2 = 2246822519u, kP3 = 3266489917u, kP4 = 668265263u,
                     kP5 = 374761393u;
  auto rotl = [](uint32_t x, int r) { return (x << r) | (x >> (32 - r)); };
  auto read32 = [](const uint8_t* q) {
    uint32_t v;
    std::memcpy(&v, q, 4);  // little-endian, as the hosts this builds for
    return v;
  };
  const uint8_t* const end = p + len;
  uint32_t h;
  if (len >= 16) {
    uint32_t v1 = kP1 + kP2, v2 = kP2, v3 = 0, v4 = 0u - kP1;  // seed 0
    for (; p + 16 <= end; p += 16) {
      v1 = rotl(v1 + read32(p) * kP2, 13) * kP1;
      v2 = rotl(v2 + read32(p + 4) * kP2, 13) * kP1;
      v3 = rotl(v3 + read32(p + 8) * kP2, 13) * kP1;
      v4 = rotl(v4 + read32(p + 12) * kP2, 13) * kP1;
    }
    h = rotl(v1, 1) + rotl(v2, 7) + rotl(v3, 12) + rotl(v4, 18);
  } else {
    h = kP5;
  }
  h += static_cast<uint32_t>(len);
  for (; p + 4 <= end; p += 4) h = rotl(h + read32(p) * kP3, 17) * kP4;
  for (; p < end; ++p) h = rotl(h + *p * kP5, 11) * kP1;
  h ^= h >> 15;
  h *= kP2;
  h ^= h >> 13;
  h *= kP3;
  h ^= h >> 16;
  return h;
}

// Whether an LZ4 frame carries a checksum of its content and none of its blocks (as rosbag's
// roslz4 writes them): then the reader checks that one itself (xxh32) and lets liblz4 skip it.
bool contentChecksumOnly(const std::vector<char>& frame) {
  constexpr uint8_t kMagicLz4[4] = {0x04, 0x22, 0x4d, 0x18};
  if (frame.size() < 7 || std::memcmp(frame.data(), kMagicLz4, 4) != 0) return false;
  const auto flags = static_cast<uint8_t>(frame[4]);
  return (flags & 0x04) != 0 && (flags & 0x10) == 0;  // content checksum, no block checksums
}

// Opens a bag and checks its magic; throws BagFileError naming the file.
std::ifstream openBag(const std::string& path, uint64_t* size) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    throw BagFileError("cannot open the bag '" + path + "': " + std::strerror(errno) +
                       "; check the path");
  }
  *size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  char magic[kMagicSize] = {};
  in.read(magic, kMagicSize);
  if (!in || std::memcmp(magic, kMagic, kMagicSize) != 0) {
    throw BagFileError("'" + path + "' is not a ROS bag of format 2.0 (rosbag info " + path +
                       " says what it is)");
  }
  return in;
}

// A record's header and the length of its data, from a stream: false at the end of the file, or
// with *error set when the header is cut off or damaged.
bool readRecordHeader(std::istream& in, std::string* header, uint32_t* data_len,
                      std::string* error) {
  uint32_t header_len = 0;
  if (!in.read(reinterpret_cast<char*>(&header_len), 4)) return false;
  if (header_len > kMaxHeader) {
    *error = "a record header of " + std::to_string(header_len) + " bytes (the file is damaged)";
    return false;
  }
  header->resize(header_len);
  if (!in.read(&(*header)[0], header_len) || !in.read(reinterpret_cast<char*>(data_len), 4)) {
    *error = "the file ends inside a record header (it was cut off)";
    return false;
  }
  return true;
}

// A whole record; false at the end of the file or with *error set.
bool readRecord(std::istream& in, std::string* header, std::vector<char>* data,
                std::string* error) {
  uint32_t data_len = 0;
  if (!readRecordHeader(in, header, &data_len, error)) return false;
  data->resize(data_len);
  if (data_len > 0 && !in.read(data->data(), data_len)) {
    *error = "the file ends inside a record (it was cut off)";
    return false;
  }
  return true;
}

BagConnection connectionOf(const RecordHeader& header, const char* data, size_t size) {
  BagConnection c;
  c.id = header.binary<uint32_t>("conn").value_or(0);
  c.topic = header.field("topic");
  const RecordHeader fields(data, size);  // the connection's own header, in the same layout
  c.type = fields.field("type");
  c.md5sum = fields.field("md5sum");
  c.latching = fields.field("latching") == "1";
  return c;
}

}  // namespace

std::optional<std::vector<BagConnection>> indexedBagConnections(const std::string& path) {
  uint64_t size = 0;
  std::ifstream in = openBag(path, &size);
  std::string header, error;
  std::vector<char> data;
  if (!readRecord(in, &header, &data, &error)) return std::nullopt;
  const RecordHeader bag_header(header.data(), header.size());
  const auto index_pos = bag_header.binary<uint64_t>("index_pos");
  const auto count = bag_header.binary<uint32_t>("conn_count");
  if (bag_header.op() != kOpBagHeader || !index_pos || !count || *index_pos == 0 ||
      *index_pos >= size) {
    return std::nullopt;  // never closed: no index
  }
  in.seekg(static_cast<std::streamoff>(*index_pos));
  std::vector<BagConnection> connections;
  while (connections.size() < *count && readRecord(in, &header, &data, &error)) {
    const RecordHeader h(header.data(), header.size());
    if (h.op() != kOpConnection) return std::nullopt;
    connections.push_back(connectionOf(h, data.data(), data.size()));
  }
  if (connections.size() != *count) return std::nullopt;
  return connections;
}

struct BagMessageStream::Chunk {
  std::string compression;
  uint32_t size = 0;  // uncompressed
  std::vector<char> data;
};

BagMessageStream::BagMessageStream(const std::string& path, Decode decode,
                                   BagStreamOptions options)
    : path_(path), decode_(std::move(decode)), options_(options) {
  openBag(path_, &file_size_);  // throws for a file that is no bag, before any thread starts
  threads_.emplace_back([this] { readLoop(); });
  for (int i = 0; i < std::max(1, options_.decode_threads); ++i) {
    threads_.emplace_back([this] { decodeLoop(); });
  }
}

BagMessageStream::~BagMessageStream() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void BagMessageStream::fail(size_t chunk, const std::string& what, bool keep_chunk) {
  std::lock_guard<std::mutex> lock(mutex_);
  const size_t stop = keep_chunk ? chunk + 1 : chunk;
  if (stop < error_chunk_) {
    error_chunk_ = stop;
    error_at_ = chunk;
    error_ = what;
  }
  cv_.notify_all();
}

void BagMessageStream::readLoop() {
  uint64_t size = 0;
  std::ifstream in;
  try {
    in = openBag(path_, &size);
  } catch (const BagFileError& e) {
    fail(0, e.what());
    return;
  }
  size_t k = 0;
  std::string header, error;
  std::vector<char> data;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || k < next_chunk_ + options_.max_chunks_ahead; });
      if (stop_) break;
    }
    // Only chunks are read whole; the other records (the bag header, the index) are skipped.
    uint32_t data_len = 0;
    error.clear();
    if (!readRecordHeader(in, &header, &data_len, &error)) {
      if (!error.empty()) fail(k, error);
      break;  // else the end
    }
    const RecordHeader h(header.data(), header.size());
    if (h.op() != kOpChunk) {
      in.seekg(data_len, std::ios::cur);
      continue;
    }
    {
      // A buffer a decoded chunk handed back: its pages are mapped, and resizing it to a chunk of
      // about its size fills little or nothing.
      std::lock_guard<std::mutex> lock(mutex_);
      if (!spare_.empty()) {
        data.swap(spare_.back());
        spare_.pop_back();
      }
    }
    data.resize(data_len);
    if (data_len > 0 && !in.read(data.data(), data_len)) {
      fail(k, "the file ends inside a chunk (it was cut off)");
      break;
    }
    auto chunk = std::make_shared<Chunk>();
    chunk->compression = h.field("compression");
    const auto uncompressed = h.binary<uint32_t>("size");
    if (!uncompressed) {
      fail(k, "a chunk header has no size");
      break;
    }
    chunk->size = *uncompressed;
    chunk->data = std::move(data);
    data = {};
    std::lock_guard<std::mutex> lock(mutex_);
    raw_.emplace_back(k++, std::move(chunk));
    chunks_read_ = k;
    registered_.push_back(false);
    bytes_read_ = static_cast<uint64_t>(in.tellg());
    cv_.notify_all();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  reading_done_ = true;
  bytes_read_ = size;
  cv_.notify_all();
}

void BagMessageStream::decodeLoop() {
  LZ4F_dctx* lz4 = nullptr;
  LZ4F_createDecompressionContext(&lz4, LZ4F_VERSION);
  std::vector<char> plain;
  for (;;) {
    size_t k;
    std::shared_ptr<Chunk> chunk;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || !raw_.empty() || reading_done_; });
      if (stop_ || raw_.empty()) break;
      k = raw_.front().first;
      chunk = std::move(raw_.front().second);
      raw_.pop_front();
    }
    std::string problem;
    Chunk decompressed;
    const Chunk* records = chunk.get();
    if (chunk->compression == "lz4") {
      plain.resize(chunk->size);
      // A damaged chunk must be found, not read as garbage: by its checksum.
      const bool own_checksum = contentChecksumOnly(chunk->data);
      LZ4F_decompressOptions_t opt{};
      opt.skipChecksums = own_checksum ? 1 : 0;
      size_t dst = plain.size(), src = chunk->data.size();
      LZ4F_resetDecompressionContext(lz4);
      const size_t r = LZ4F_decompress(lz4, plain.data(), &dst, chunk->data.data(), &src, &opt);
      if (LZ4F_isError(r) || dst != plain.size()) {
        problem = std::string("LZ4: ") + (LZ4F_isError(r) ? LZ4F_getErrorName(r) : "the chunk is short");
      } else if (own_checksum) {
        // The frame's last four bytes (src: how much of it was read) hold its content's XXH32.
        uint32_t stored = 0;
        if (r != 0 || src < 4) {
          problem = "LZ4: the chunk's frame is not complete";
        } else {
          std::memcpy(&stored, chunk->data.data() + src - 4, 4);
          if (stored != xxh32(reinterpret_cast<const uint8_t*>(plain.data()), plain.size())) {
            problem = "LZ4: the chunk's content checksum is wrong";
          }
        }
      }
      decompressed.data.swap(plain);
      records = &decompressed;
    } else if (chunk->compression == "bz2") {
      decompressed.data.resize(chunk->size);
      unsigned int dst = chunk->size;
      const int r = BZ2_bzBuffToBuffDecompress(decompressed.data.data(), &dst,
                                               chunk->data.data(),
                                               static_cast<unsigned int>(chunk->data.size()), 0, 0);
      if (r != BZ_OK || dst != chunk->size) problem = "BZ2: error " + std::to_string(r);
      records = &decompressed;
    } else if (chunk->compression != "none") {
      problem = "its chunks are compressed with '" + chunk->compression +
                "', which is not read here; `rosbag decompress` the bag first";
    }
    std::deque<Item> items;
    const bool decompressed_ok = problem.empty();
    if (decompressed_ok) problem = decodeChunk(k, *records, &items);
    if (records == &decompressed) plain.swap(decompressed.data);  // keep the buffer
    if (!problem.empty()) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (k < registered_.size()) registered_[k] = true;  // nothing more will come of it
        while (connections_done_ < registered_.size() && registered_[connections_done_]) {
          ++connections_done_;
        }
        // A bad record inside a chunk that decompressed: the messages before it are good.
        if (decompressed_ok) decoded_.emplace(k, std::move(items));
      }
      fail(k, problem, decompressed_ok);
      continue;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    decoded_.emplace(k, std::move(items));
    if (spare_.size() < 4) spare_.push_back(std::move(chunk->data));
    cv_.notify_all();
  }
  LZ4F_freeDecompressionContext(lz4);
}

const BagConnection* BagMessageStream::connection(uint32_t id, size_t chunk) {
  std::unique_lock<std::mutex> lock(mutex_);
  // A connection's record comes in the chunk of its first message, or an earlier one, which
  // another thread may still be decoding.
  cv_.wait(lock, [&] { return stop_ || connections_.count(id) > 0 || connections_done_ >= chunk; });
  const auto it = connections_.find(id);
  return it == connections_.end() ? nullptr : it->second.get();
}

std::string BagMessageStream::decodeChunk(size_t k, const Chunk& chunk, std::deque<Item>* out) {
  const char* data = chunk.data.data();
  const size_t size = chunk.data.size();
  struct Record {
    RecordHeader header;
    const char* body;
    uint32_t length;
  };
  std::vector<Record> messages;
  std::string problem;
  {
    std::vector<BagConnection> found;
    for (size_t p = 0; p + 4 <= size;) {
      uint32_t header_len, data_len;
      std::memcpy(&header_len, data + p, 4);
      if (header_len > size - p - 4 || size - p - 4 - header_len < 4) {
        problem = "a message record is cut off";
        break;
      }
      const RecordHeader header(data + p + 4, header_len);
      std::memcpy(&data_len, data + p + 4 + header_len, 4);
      const char* body = data + p + 8 + header_len;
      if (data_len > size - p - 8 - header_len) {
        problem = "a message record is cut off";
        break;
      }
      p += 8 + header_len + data_len;
      const int op = header.op();
      if (op == kOpConnection) found.push_back(connectionOf(header, body, data_len));
      if (op == kOpMessage) messages.push_back({header, body, data_len});
    }
    std::lock_guard<std::mutex> lock(mutex_);
    for (BagConnection& c : found) {
      if (!connections_.count(c.id)) {
        connections_[c.id] = std::make_unique<BagConnection>(std::move(c));
      }
    }
    registered_[k] = true;
    while (connections_done_ < registered_.size() && registered_[connections_done_]) {
      ++connections_done_;
    }
    cv_.notify_all();
  }
  if (!problem.empty()) return problem;
  for (const Record& m : messages) {
    const auto conn = m.header.binary<uint32_t>("conn");
    const std::string time = m.header.field("time");
    if (!conn || time.size() != 8) return "a message record has no connection or time";
    uint32_t s, ns;
    std::memcpy(&s, time.data(), 4);
    std::memcpy(&ns, time.data() + 4, 4);
    const BagConnection* c = connection(*conn, k);
    if (!c) return "a message of connection " + std::to_string(*conn) + ", which the bag never "
                   "describes";
    Item item;
    item.connection = c;
    item.time_s = s + ns * 1e-9;
    try {
      item.value = decode_(*c, item.time_s, reinterpret_cast<const uint8_t*>(m.body), m.length);
    } catch (const std::exception& e) {
      return "a message on " + c->topic + " does not deserialise: " + e.what();
    }
    if (item.value) out->push_back(std::move(item));
  }
  return "";
}

bool BagMessageStream::next(Item* item) {
  while (current_.empty()) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] {
      return decoded_.count(next_chunk_) > 0 || next_chunk_ >= error_chunk_ ||
             (reading_done_ && next_chunk_ >= chunks_read_);
    });
    const auto it = decoded_.find(next_chunk_);
    if (it == decoded_.end()) return false;  // the end, or damage here
    current_ = std::move(it->second);
    decoded_.erase(it);
    ++next_chunk_;
    cv_.notify_all();
  }
  *item = std::move(current_.front());
  current_.pop_front();
  last_time_s_ = item->time_s;
  return true;
}

std::string BagMessageStream::problem() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (error_.empty() || next_chunk_ < error_chunk_) return "";
  std::ostringstream m;
  const bool cut = error_.find("cut off") != std::string::npos;
  m << "the bag " << (cut ? "ends" : "is damaged") << " in chunk " << error_at_;
  if (last_time_s_ > 0) {
    m << ", after the message recorded at " << std::fixed << std::setprecision(3)
      << last_time_s_ << " s";
  }
  m << " (" << error_ << ")";
  if (cut) m << ": the recording was stopped before the bag was closed";
  return m.str();
}

uint64_t BagMessageStream::bytesRead() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_read_;
}

std::optional<std::vector<uint8_t>> firstBagMessage(const std::string& path,
                                                    const std::string& topic) {
  if (const auto connections = indexedBagConnections(path)) {
    bool listed = false;
    for (const BagConnection& c : *connections) listed = listed || c.topic == topic;
    if (!listed) return std::nullopt;
  }
  BagStreamOptions options;
  options.decode_threads = 1;
  options.max_chunks_ahead = 2;
  BagMessageStream stream(
      path,
      [&topic](const BagConnection& c, double, const uint8_t* data,
               uint32_t size) -> std::shared_ptr<void> {
        if (c.topic != topic) return nullptr;
        return std::make_shared<std::vector<uint8_t>>(data, data + size);
      },
      options);
  BagMessageStream::Item item;
  if (!stream.next(&item)) return std::nullopt;
  return *std::static_pointer_cast<std::vector<uint8_t>>(item.value);
}

std::string stringMessage(const std::vector<uint8_t>& data) {
  uint32_t len = 0;
  if (data.size() < 4) throw BagFileError("a std_msgs/String message of " +
                                          std::to_string(data.size()) + " bytes");
  std::memcpy(&len, data.data(), 4);
  if (len != data.size() - 4) throw BagFileError("a std_msgs/String message whose length is wrong");
  return std::string(reinterpret_cast<const char*>(data.data()) + 4, len);
}

}  // namespace scanner
