// core/bag_file.h against bags rosbag writes: every message back, in order, from uncompressed,
// LZ4 and BZ2 chunks on one or several threads; the index's connections; a damaged chunk found
// where it is with what came before it kept; a bag cut off read up to its end; no bag at all.
// No master: rosbag writes without one.
#include <gtest/gtest.h>

#include <filesystem>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <std_msgs/UInt32.h>

#include "scanner/core/bag_file.h"
#include "../support/processes.h"

namespace scanner {
namespace {

struct Read {
  std::vector<std::string> topics;
  std::vector<uint32_t> counts;  // the /count messages' values
  std::vector<std::string> texts;
  std::string problem;
};

// Reads a bag with the stream, deserialising std_msgs by hand (a UInt32 is its 4 bytes).
Read readBag(const std::string& path, int threads) {
  BagStreamOptions options;
  options.decode_threads = threads;
  options.max_chunks_ahead = 3;
  BagMessageStream stream(
      path,
      [](const BagConnection& c, double, const uint8_t* data,
         uint32_t size) -> std::shared_ptr<void> {
        if (c.topic == "/count") {
          uint32_t v = 0;
          if (size != 4) throw std::runtime_error("a UInt32 of " + std::to_string(size) + " bytes");
          std::memcpy(&v, data, 4);
          return std::make_shared<std::string>(std::to_string(v));
        }
        return std::make_shared<std::string>(stringMessage(std::vector<uint8_t>(data, data + size)));
      },
      options);
  Read r;
  BagMessageStream::Item item;
  while (stream.next(&item)) {
    r.topics.push_back(item.connection->topic);
    const std::string& value = *std::static_pointer_cast<std::string>(item.value);
    if (item.connection->topic == "/count") {
      r.counts.push_back(static_cast<uint32_t>(std::stoul(value)));
    } else {
      r.texts.push_back(value);
    }
  }
  r.problem = stream.problem();
  return r;
}

class BagFile : public ::testing::Test {
 protected:
  void SetUp() override {
    ros::Time::init();
    dir_ = test_support::freshFolder("scanner_bag_file");
    ASSERT_FALSE(dir_.empty());
  }
  // 2000 counts with a text every 100, in chunks of about 4 kB: many chunks.
  std::string write(const std::string& name, rosbag::CompressionType compression) {
    const std::string path = dir_ + "/" + name;
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    bag.setCompression(compression);
    bag.setChunkThreshold(4096);
    for (uint32_t i = 0; i < 2000; ++i) {
      std_msgs::UInt32 count;
      count.data = i;
      bag.write("/count", ros::Time(1.0 + i * 0.01), count);
      if (i % 100 == 0) {
        std_msgs::String text;
        text.data = "text " + std::to_string(i);
        bag.write("/text", ros::Time(1.0 + i * 0.01), text);
      }
    }
    return path;
  }
  std::string dir_;
};

TEST_F(BagFile, EveryMessageComesBackInOrderFromEveryKindOfChunk) {
  for (const auto& [name, compression] :
       {std::make_pair("plain.bag", rosbag::compression::Uncompressed),
        std::make_pair("lz4.bag", rosbag::compression::LZ4),
        std::make_pair("bz2.bag", rosbag::compression::BZ2)}) {
    const std::string path = write(name, compression);
    for (int threads : {1, 3}) {
      SCOPED_TRACE(std::string(name) + ", " + std::to_string(threads) + " decoding threads");
      const Read r = readBag(path, threads);
      EXPECT_EQ(r.problem, "");
      ASSERT_EQ(r.counts.size(), 2000u);
      for (uint32_t i = 0; i < 2000; ++i) ASSERT_EQ(r.counts[i], i);
      ASSERT_EQ(r.texts.size(), 20u);
      EXPECT_EQ(r.texts.front(), "text 0");
      EXPECT_EQ(r.texts.back(), "text 1900");
      // File order: each text right after its count.
      EXPECT_EQ(r.topics[0], "/count");
      EXPECT_EQ(r.topics[1], "/text");
    }
    const auto connections = indexedBagConnections(path);
    ASSERT_TRUE(connections.has_value());
    ASSERT_EQ(connections->size(), 2u);
    EXPECT_EQ((*connections)[0].topic, "/count");
    EXPECT_EQ((*connections)[0].type, "std_msgs/UInt32");
    EXPECT_EQ((*connections)[1].type, "std_msgs/String");
    const auto text = firstBagMessage(path, "/text");
    ASSERT_TRUE(text.has_value());
    EXPECT_EQ(stringMessage(*text), "text 0");
    EXPECT_FALSE(firstBagMessage(path, "/nothing").has_value());
  }
}

TEST_F(BagFile, ADamagedChunkEndsTheStreamThereSayingWhere) {
  const std::string path = write("lz4.bag", rosbag::compression::LZ4);
  std::string bytes = test_support::fileBytes(path);
  // Inside the compressed data of the chunk in the middle (the index after the chunks is large
  // for so many small messages, so a place in the file's middle may be in it, not in a chunk).
  std::vector<size_t> chunks;
  for (size_t at = bytes.find("compression=lz4"); at != std::string::npos;
       at = bytes.find("compression=lz4", at + 1)) {
    chunks.push_back(at);
  }
  ASSERT_GT(chunks.size(), 10u);
  const size_t middle = chunks[chunks.size() / 2];
  for (size_t i = middle + 80; i < middle + 144; ++i) bytes[i] = 'x';
  std::ofstream(dir_ + "/damaged.bag", std::ios::binary) << bytes;
  const Read r = readBag(dir_ + "/damaged.bag", 2);
  EXPECT_NE(r.problem.find("damaged in chunk"), std::string::npos) << r.problem;
  EXPECT_NE(r.problem.find("after the message recorded at"), std::string::npos) << r.problem;
  // What came before is all there, in order.
  EXPECT_GT(r.counts.size(), 500u);
  EXPECT_LT(r.counts.size(), 1500u);
  for (size_t i = 0; i < r.counts.size(); ++i) ASSERT_EQ(r.counts[i], i);
}

// The LZ4 frames' content checksums are checked (the reader checks them itself, liblz4 skips
// them): a chunk whose data decompress but whose checksum disagrees is damage, as for rosbag.
TEST_F(BagFile, AnLz4ChunkWhoseChecksumDisagreesIsDamage) {
  const std::string path = write("lz4.bag", rosbag::compression::LZ4);
  std::string bytes = test_support::fileBytes(path);
  // The records after the 13-byte magic: header length, header, data length, data.
  std::vector<std::pair<size_t, uint32_t>> chunks;  // each LZ4 chunk's data: where, how long
  for (size_t p = 13; p + 4 <= bytes.size();) {
    uint32_t header_len = 0, data_len = 0;
    std::memcpy(&header_len, bytes.data() + p, 4);
    ASSERT_LE(p + 8 + header_len, bytes.size());
    const std::string header = bytes.substr(p + 4, header_len);
    std::memcpy(&data_len, bytes.data() + p + 4 + header_len, 4);
    const size_t data_at = p + 8 + header_len;
    if (header.find("compression=lz4") != std::string::npos) chunks.emplace_back(data_at, data_len);
    p = data_at + data_len;
  }
  ASSERT_GT(chunks.size(), 10u);
  // Each frame says it carries a content checksum (FLG bit 2), in its last four bytes.
  const auto [at, length] = chunks[chunks.size() / 2];
  EXPECT_EQ(static_cast<uint8_t>(bytes[at + 4]) & 0x04, 0x04);
  bytes[at + length - 1] = static_cast<char>(bytes[at + length - 1] ^ 0x01);
  std::ofstream(dir_ + "/checksum.bag", std::ios::binary) << bytes;
  for (int threads : {1, 2}) {
    const Read r = readBag(dir_ + "/checksum.bag", threads);
    EXPECT_NE(r.problem.find("damaged in chunk"), std::string::npos) << r.problem;
    EXPECT_NE(r.problem.find("content checksum is wrong"), std::string::npos) << r.problem;
    // Everything before that chunk, in order, and nothing of it or after.
    EXPECT_GT(r.counts.size(), 500u);
    EXPECT_LT(r.counts.size(), 1500u);
    for (size_t i = 0; i < r.counts.size(); ++i) ASSERT_EQ(r.counts[i], i);
  }
  // The bag as written reads whole.
  EXPECT_EQ(readBag(path, 2).problem, "");
}

TEST_F(BagFile, ABagCutOffReadsUpToItsEnd) {
  const std::string path = write("plain.bag", rosbag::compression::Uncompressed);
  const std::string bytes = test_support::fileBytes(path);
  std::ofstream(dir_ + "/cut.bag", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_FALSE(indexedBagConnections(dir_ + "/cut.bag").has_value());  // no index
  const Read r = readBag(dir_ + "/cut.bag", 2);
  EXPECT_NE(r.problem.find("cut off"), std::string::npos) << r.problem;
  EXPECT_GT(r.counts.size(), 500u);
  EXPECT_LT(r.counts.size(), 2000u);
  for (size_t i = 0; i < r.counts.size(); ++i) ASSERT_EQ(r.counts[i], i);
  // Its messages are found without the index.
  const auto text = firstBagMessage(dir_ + "/cut.bag", "/text");
  ASSERT_TRUE(text.has_value());
  EXPECT_EQ(stringMessage(*text), "text 0");
}

TEST_F(BagFile, AFileThatIsNoBagIsNamed) {
  std::ofstream(dir_ + "/not.bag") << "hello, not a bag";
  try {
    BagMessageStream stream(dir_ + "/not.bag", [](const BagConnection&, double, const uint8_t*,
                                                  uint32_t) { return std::shared_ptr<void>(); });
    ADD_FAILURE() << "no error";
  } catch (const BagFileError& e) {
    EXPECT_NE(std::string(e.what()).find("not.bag' is not a ROS bag"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(indexedBagConnections(dir_ + "/missing.bag"), BagFileError);
}

// A message the caller cannot deserialise ends the stream there, as damage does.
TEST_F(BagFile, AMessageThatDoesNotDeserialiseEndsTheStream) {
  const std::string path = dir_ + "/mixed.bag";
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    std_msgs::UInt32 count;
    count.data = 7;
    bag.write("/count", ros::Time(1.0), count);
    std_msgs::String text;
    text.data = "not a count";
    bag.write("/count_text", ros::Time(1.1), text);
  }
  BagMessageStream stream(
      path,
      [](const BagConnection& c, double, const uint8_t*, uint32_t size) -> std::shared_ptr<void> {
        if (size != 4) throw std::runtime_error("not 4 bytes");
        return std::make_shared<std::string>(c.topic);
      });
  BagMessageStream::Item item;
  EXPECT_TRUE(stream.next(&item));
  EXPECT_FALSE(stream.next(&item));
  EXPECT_NE(stream.problem().find("does not deserialise: not 4 bytes"), std::string::npos)
      << stream.problem();
}

}  // namespace
}  // namespace scanner
