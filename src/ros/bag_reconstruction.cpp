#include "scanner/ros/bag_reconstruction.h"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <condition_variable>
#include <mutex>
#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <thread>

#include <lz4frame.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include "scanner/TriggerEvent.h"
#include "scanner/core/encoder_track.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/topics.h"

namespace scanner {

namespace {

// Topic names as recorded: the nodes' relative names resolved in the root namespace.
std::string rooted(const char* name) { return std::string("/") + name; }

std::optional<std::string> firstString(rosbag::Bag& bag, const std::string& topic) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    if (auto s = m.instantiate<std_msgs::String>()) return s->data;
  }
  return std::nullopt;
}

// The value of field `name` in a bag record header (bag format 2.0: length-prefixed name=value
// fields); "" when absent.
std::string recordField(const std::string& header, const std::string& name) {
  size_t p = 0;
  while (p + 4 <= header.size()) {
    uint32_t len;
    std::memcpy(&len, header.data() + p, 4);
    p += 4;
    if (p + len > header.size()) break;
    if (len > name.size() && header.compare(p, name.size(), name) == 0 &&
        header[p + name.size()] == '=') {
      return header.substr(p + name.size() + 1, len - name.size() - 1);
    }
    p += len;
  }
  return "";
}

struct Frame {
  sensor_msgs::ImageConstPtr image;
  TriggerEvent::ConstPtr trigger;
  LineDetections detections;
  std::string problem;  // the image cannot be read
};

std::string recordedString(const std::string& bag_path, const char* topic) {
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot read bag '" + bag_path + "': " + e.what());
  }
  auto text = firstString(bag, rooted(topic));
  if (!text) {
    throw std::runtime_error("bag '" + bag_path + "' holds no /" + topic +
                             " (it was recorded without the accumulator running); give a file");
  }
  return *text;
}

}  // namespace

Calibration loadCalibrationSource(const std::string& source) {
  if (source.rfind("bag:", 0) == 0) {
    const std::string bag = source.substr(4);
    return parseCalibration(recordedString(bag, topics::kCalibration), bag + " (/calibration)");
  }
  return loadCalibration(source);
}

ScanSettings loadScanSettingsSource(const std::string& source) {
  if (source.rfind("bag:", 0) == 0) {
    const std::string bag = source.substr(4);
    return parseScanSettings(recordedString(bag, topics::kScanSettings),
                             bag + " (/scan_settings)");
  }
  return parseScanSettings(readTextFile(source, "scan settings"), source);
}

BagReconstructionResult reconstructBag(const BagReconstructionOptions& options,
                                       const ReconstructionProgress& progress) {
  BagReconstructionResult result;
  std::string path = options.bag_path;
  rosbag::Bag bag;
  auto isBag = [](const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    char magic[13] = {};
    in.read(magic, 12);
    return std::string(magic) == "#ROSBAG V2.0";
  };
  try {
    try {
      bag.open(path, rosbag::bagmode::Read);
    } catch (const rosbag::BagException&) {
      bag.close();
      if (!isBag(path)) throw;
      throw rosbag::BagUnindexedException();  // a bag whose index is missing or cut off
    }
  } catch (const rosbag::BagUnindexedException&) {
    // Cut off before its index was written (the recorder was killed, the disk filled): rebuild
    // the index in a copy, never in the user's file, and read what is there.
    const std::string dir = "/tmp/scanner_reindex_" + std::to_string(::getpid());
    const std::string copy = dir + "/" + std::filesystem::path(path).filename().string();
    std::filesystem::create_directories(dir);
    const std::string command = "rosbag reindex --output-dir='" + dir + "' '" + path +
                                "' >/dev/null 2>&1";
    if (std::system(command.c_str()) != 0 || !std::filesystem::exists(copy)) {
      throw std::runtime_error("bag '" + path + "' has no index (it was cut off) and `rosbag "
                               "reindex` could not rebuild it; try it by hand");
    }
    try {
      bag.open(copy, rosbag::bagmode::Read);
    } catch (const rosbag::BagException& e) {
      throw std::runtime_error("bag '" + path + "' was cut off and its reindexed copy cannot "
                               "be read either: " + e.what());
    }
    result.problem = "bag '" + path + "' was cut off (no index): reindexed a copy at " + copy +
                     "; the cloud holds the frames it had";
    path = copy;
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot read bag '" + path + "': " + e.what() +
                             "; is it a ROS bag (rosbag info " + path + ")?");
  }
  const std::string image_topic = rooted(topics::kImage),
                    trigger_topic = rooted(topics::kTriggerEvents),
                    joint_topic = rooted(topics::kJointStates);
  {
    rosbag::View all(bag);
    std::set<std::string> present;
    for (const auto* c : all.getConnections()) present.insert(c->topic);
    std::string missing;
    for (const std::string& t : {image_topic, trigger_topic, joint_topic}) {
      if (!present.count(t)) missing += (missing.empty() ? "" : ", ") + t;
    }
    if (!missing.empty()) {
      throw std::runtime_error("bag '" + path + "' has no " + missing +
                               "; record the raw topics (rotate_scan.launch record:=FILE records "
                               "them all)");
    }
  }

  // Calibration and settings: the recorded ones unless given.
  if (!options.calibration_path.empty()) {
    result.calibration = loadCalibration(options.calibration_path);
  } else if (auto text = firstString(bag, rooted(topics::kCalibration))) {
    result.calibration = parseCalibration(*text, path + " (topic /calibration)");
  } else {
    throw std::runtime_error("bag '" + path + "' holds no /calibration (it was recorded without "
                             "the accumulator running); give one with --calibration FILE");
  }
  if (auto text = firstString(bag, rooted(topics::kScanSettings))) {
    result.settings = parseScanSettings(*text, path + " (topic /scan_settings)");
  }
  if (options.revolutions) result.settings.accumulator.revolutions = *options.revolutions;
  const Calibration& cal = result.calibration;

  // The encoder, read with the frames in one pass: all of it is kept, offline nothing is forgotten.
  EncoderTrackOptions track_options = result.settings.encoder;
  track_options.history_s = 1e12;
  EncoderTrack track(track_options);

  // The rotor-to-camera mount as the accumulator node has it: through tf's message.
  const Rigid3 rotor_T_camera = toRigid3(toTransformMsg(cal.rotor_T_camera, "rotor", "camera",
                                                        ros::Time(0)));
  const std::unique_ptr<const FrameLineExtractor> extractor =
      makeFrameLineExtractor(cal, options.extractor, options.coded);
  const Triangulator triangulator(cal, options.triangulation);
  ScanAccumulator accumulator(result.settings.accumulator);
  FramePairing pairing(options.pairing);
  std::deque<TriggerEvent::ConstPtr> recent_triggers;  // ids first_trigger_id..
  uint64_t first_trigger_id = 0, next_frame_id = 0;
  std::map<uint64_t, sensor_msgs::ImageConstPtr> waiting;
  std::deque<Frame> ready;
  std::deque<double> recent_stamps;
  bool have_first = false, stop = false;
  double first_s = 0, last_s = 0;

  auto takeDecided = [&](const std::vector<PairedFrame>& decided) {
    for (const PairedFrame& d : decided) {
      const auto image = waiting.find(d.frame.id);
      if (image == waiting.end()) continue;
      Frame f;
      f.image = image->second;
      waiting.erase(image);
      if (d.trigger && d.trigger->id >= first_trigger_id &&
          d.trigger->id - first_trigger_id < recent_triggers.size()) {
        f.trigger = recent_triggers[d.trigger->id - first_trigger_id];
      }
      ready.push_back(std::move(f));
    }
  };

  // Extracts the ready frames on the threads, then places them in order.
  // Triangulated frames wait here for the encoder samples after them, as in the accumulator.
  struct Placement {
    double time_s;
    std::vector<ScanPoint> points;
  };
  std::deque<Placement> to_place;
  auto placeReady = [&](bool all) {
    while (!to_place.empty() && !result.complete) {
      const Placement& p = to_place.front();
      const double t = p.time_s;
      const EncoderTrack::Query q = track.at(t);
      if (q.status == EncoderTrack::Status::kWait && !all) return;
      // As the accumulator node: duplicates and frames without an encoder angle are dropped;
      // those before the first encoder sample (all history is kept here) are left out.
      const bool duplicate =
          std::find(recent_stamps.begin(), recent_stamps.end(), t) != recent_stamps.end();
      if (duplicate || q.status != EncoderTrack::Status::kOk) {
        ++(!duplicate && q.status == EncoderTrack::Status::kTooOld ? result.before_encoder
                                                                   : result.dropped);
        to_place.pop_front();
        continue;
      }
      const double joint = q.angle_rad - cal.encoder_offset_rad;
      accumulator.addFrame(p.points, rotationAboutZ(joint) * rotor_T_camera, joint, q.travel_rad);
      result.standstill = accumulator.progress().repeated_frames;
      recent_stamps.push_back(t);
      if (recent_stamps.size() > 256) recent_stamps.pop_front();
      if (!have_first) {
        have_first = true;
        first_s = t;
      }
      last_s = t;
      ++result.frames;
      to_place.pop_front();
      if (accumulator.progress().complete) {
        result.complete = true;
        stop = true;
      }
    }
  };
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a) {
    return std::chrono::duration<double>(Clock::now() - a).count();
  };
  auto processReady = [&](bool all) {
    const auto started = Clock::now();
    const size_t batch = static_cast<size_t>(std::max(1, options.threads)) * 4;
    while (!stop && (ready.size() >= batch || (all && !ready.empty()))) {
      const size_t n = std::min(batch, ready.size());
      std::vector<std::thread> workers;
      const int threads = std::max(1, options.threads);
      for (int w = 0; w < threads; ++w) {
        workers.emplace_back([&, w] {
          for (size_t i = static_cast<size_t>(w); i < n; i += static_cast<size_t>(threads)) {
            Frame& f = ready[i];
            f.problem = imageProblem(*f.image);
            if (!f.problem.empty()) continue;
            try {
              f.detections = extractor->extract(toImageMatrix(*f.image), f.image->encoding);
            } catch (const std::invalid_argument& e) {
              f.problem = e.what();
            }
          }
        });
      }
      for (auto& w : workers) w.join();
      for (size_t i = 0; i < n && !stop; ++i) {
        const Frame& f = ready[i];
        const sensor_msgs::Image& image = *f.image;
        if (static_cast<int>(image.width) != cal.camera.width ||
            static_cast<int>(image.height) != cal.camera.height) {
          result.problem = "the bag's images are " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " but the calibration is for " +
                           std::to_string(cal.camera.width) + "x" +
                           std::to_string(cal.camera.height) +
                           "; give the calibration of the camera that recorded it";
          stop = true;
          break;
        }
        if (!f.problem.empty()) continue;  // the line extractor drops such images too
        const LaserLine lines = toFrameLaserLine(f.detections, image, f.trigger.get());
        if (const int32_t missing = laserMissingFrom(lines, cal); missing >= 0) {
          result.problem = "the bag's frames come from laser " + std::to_string(missing) +
                           " but the calibration has no such laser; give the projector's "
                           "calibration";
          stop = true;
          break;
        }
        const ros::Time mid = midExposure(lines);
        Placement p;
        p.time_s = mid.toSec();
        if (lacksLaser(lines)) ++result.unknown_laser;
        triangulateLaserLine(triangulator, lines, p.time_s, &p.points, &result.undecoded);
        to_place.push_back(std::move(p));
      }
      placeReady(false);
      ready.erase(ready.begin(), ready.begin() + static_cast<std::ptrdiff_t>(n));
      if (progress) progress(result.frames + result.dropped + result.before_encoder, result.images);
    }
    result.process_s += seconds(started);
  };

  // One pass in the order the messages were recorded. Decoding the bag costs as much as the line
  // extraction, and rosbag's own reader decodes at about half of liblz4's speed (its LZ4 and
  // checksum code), so the chunks are read here: one thread reads them in file order, two decode
  // them with liblz4 and deserialise their messages, and the main thread takes them in order,
  // pairs, extracts on the workers and places. The order is the file's, which is the order the
  // recorder received them in. At most a few chunks are held decoded at once.
  struct Item {
    enum Kind { kImage, kTrigger, kJoint } kind;
    sensor_msgs::ImageConstPtr image;
    TriggerEvent::ConstPtr trigger;
    sensor_msgs::JointStateConstPtr joint;
    double bag_time_s = 0;
  };
  std::map<uint32_t, Item::Kind> wanted;  // connection id -> what it carries
  {
    rosbag::View all(bag);
    result.images = rosbag::View(bag, rosbag::TopicQuery(image_topic)).size();
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      if (c->topic == image_topic) wanted[c->id] = Item::kImage;
      if (c->topic == trigger_topic) wanted[c->id] = Item::kTrigger;
      if (c->topic == joint_topic) wanted[c->id] = Item::kJoint;
    }
  }
  bag.close();
  struct Chunk {
    std::string compression;
    uint32_t size = 0;
    std::vector<char> data;
  };
  std::mutex queue_mutex;
  std::condition_variable queue_cv;
  std::deque<std::pair<size_t, std::shared_ptr<Chunk>>> raw;  // read, not yet decoded
  std::map<size_t, std::deque<Item>> decoded;                 // chunk -> its messages
  size_t next_chunk = 0;        // the one the main thread takes next
  size_t chunks_read = 0;       // by the reading thread
  bool reading_done = false, reader_stop = false;
  std::string reader_error;
  size_t reader_error_chunk = SIZE_MAX;
  double last_good_time_s = 0;
  const size_t max_ahead = 8;
  auto fail_at = [&](size_t k, const std::string& what) {
    std::lock_guard<std::mutex> lock(queue_mutex);
    if (k < reader_error_chunk) {
      reader_error_chunk = k;
      reader_error = what;
    }
    queue_cv.notify_all();
  };
  const auto read_started = Clock::now();
  std::vector<std::thread> reader_pool;
  // The file, record by record (bag format 2.0): chunks are handed on, the rest skipped.
  reader_pool.emplace_back([&] {
    std::ifstream in(path, std::ios::binary);
    std::string magic(13, '\0');
    in.read(&magic[0], 13);
    size_t k = 0;
    for (;;) {
      uint32_t header_len = 0, data_len = 0;
      if (!in.read(reinterpret_cast<char*>(&header_len), 4)) break;  // the end
      std::string header(header_len, '\0');
      if (header_len > (64u << 20) || !in.read(&header[0], header_len) ||
          !in.read(reinterpret_cast<char*>(&data_len), 4)) {
        fail_at(k, "a record header is cut off");
        break;
      }
      const std::string op = recordField(header, "op");
      if (op.size() != 1 || op[0] != 0x05) {
        in.seekg(data_len, std::ios::cur);
        continue;
      }
      auto chunk = std::make_shared<Chunk>();
      chunk->compression = recordField(header, "compression");
      const std::string size = recordField(header, "size");
      if (size.size() != 4) {
        fail_at(k, "a chunk header has no size");
        break;
      }
      std::memcpy(&chunk->size, size.data(), 4);
      chunk->data.resize(data_len);
      if (!in.read(chunk->data.data(), data_len)) {
        fail_at(k, "the file ends inside a chunk (it was cut off)");
        break;
      }
      std::unique_lock<std::mutex> lock(queue_mutex);
      queue_cv.wait(lock, [&] { return reader_stop || k < next_chunk + max_ahead; });
      if (reader_stop) break;
      raw.emplace_back(k++, std::move(chunk));
      chunks_read = k;
      queue_cv.notify_all();
    }
    std::lock_guard<std::mutex> lock(queue_mutex);
    reading_done = true;
    queue_cv.notify_all();
  });
  for (int w = 0; w < 2; ++w) {
    reader_pool.emplace_back([&] {
      LZ4F_dctx* dctx = nullptr;
      LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION);
      std::vector<char> plain;
      for (;;) {
        size_t k;
        std::shared_ptr<Chunk> chunk;
        {
          std::unique_lock<std::mutex> lock(queue_mutex);
          queue_cv.wait(lock, [&] { return reader_stop || !raw.empty() || reading_done; });
          if (reader_stop || raw.empty()) break;
          k = raw.front().first;
          chunk = std::move(raw.front().second);
          raw.pop_front();
        }
        const char* data = chunk->data.data();
        size_t size = chunk->data.size();
        if (chunk->compression == "lz4") {
          plain.resize(chunk->size);
          LZ4F_decompressOptions_t opt{};
          opt.skipChecksums = 0;  // a damaged chunk must be found, not read as garbage
          size_t dst = plain.size(), src = chunk->data.size();
          LZ4F_resetDecompressionContext(dctx);
          const size_t r = LZ4F_decompress(dctx, plain.data(), &dst, data, &src, &opt);
          if (LZ4F_isError(r) || dst != plain.size()) {
            fail_at(k, std::string("LZ4: ") + (LZ4F_isError(r) ? LZ4F_getErrorName(r)
                                                                 : "the chunk is short"));
            break;
          }
          data = plain.data();
          size = plain.size();
        } else if (chunk->compression != "none") {
          fail_at(k, "chunks compressed with " + chunk->compression + " are not read here; "
                     "`rosbag compress --lz4` or `rosbag decompress` the bag first");
          break;
        }
        std::deque<Item> out;
        std::string problem;
        for (size_t p = 0; p + 4 <= size;) {
          uint32_t header_len, data_len;
          std::memcpy(&header_len, data + p, 4);
          if (p + 4 + header_len + 4 > size) { problem = "a message record is cut off"; break; }
          const std::string header(data + p + 4, header_len);
          std::memcpy(&data_len, data + p + 4 + header_len, 4);
          const char* body = data + p + 8 + header_len;
          p += 8 + header_len + data_len;
          if (p > size) { problem = "a message record is cut off"; break; }
          const std::string op = recordField(header, "op"), conn = recordField(header, "conn"),
                            time = recordField(header, "time");
          if (op.size() != 1 || op[0] != 0x02 || conn.size() != 4 || time.size() != 8) continue;
          uint32_t id, sec, nsec;
          std::memcpy(&id, conn.data(), 4);
          std::memcpy(&sec, time.data(), 4);
          std::memcpy(&nsec, time.data() + 4, 4);
          const auto kind = wanted.find(id);
          if (kind == wanted.end()) continue;
          Item item;
          item.kind = kind->second;
          item.bag_time_s = ros::Time(sec, nsec).toSec();
          ros::serialization::IStream stream(
              reinterpret_cast<uint8_t*>(const_cast<char*>(body)), data_len);
          try {
            if (item.kind == Item::kImage) {
              auto m = boost::make_shared<sensor_msgs::Image>();
              ros::serialization::deserialize(stream, *m);
              item.image = m;
            } else if (item.kind == Item::kTrigger) {
              auto m = boost::make_shared<TriggerEvent>();
              ros::serialization::deserialize(stream, *m);
              item.trigger = m;
            } else {
              auto m = boost::make_shared<sensor_msgs::JointState>();
              ros::serialization::deserialize(stream, *m);
              item.joint = m;
            }
          } catch (const ros::Exception& e) {
            problem = std::string("a message does not deserialise: ") + e.what();
            break;
          }
          out.push_back(std::move(item));
        }
        if (!problem.empty()) {
          fail_at(k, problem);
          break;
        }
        std::lock_guard<std::mutex> lock(queue_mutex);
        decoded.emplace(k, std::move(out));
        queue_cv.notify_all();
      }
      LZ4F_freeDecompressionContext(dctx);
    });
  }
  std::deque<Item> current;  // the chunk being consumed
  auto nextItem = [&](Item* item) {
    while (current.empty()) {
      std::unique_lock<std::mutex> lock(queue_mutex);
      queue_cv.wait(lock, [&] {
        return decoded.count(next_chunk) > 0 || next_chunk >= reader_error_chunk ||
               (reading_done && next_chunk >= chunks_read);
      });
      if (decoded.count(next_chunk) == 0) return false;  // the end, or damage here
      current = std::move(decoded[next_chunk]);
      decoded.erase(next_chunk);
      ++next_chunk;
      queue_cv.notify_all();
    }
    *item = std::move(current.front());
    current.pop_front();
    last_good_time_s = item->bag_time_s;
    return true;
  };
  for (;;) {
    Item item;
    if (stop || !nextItem(&item)) break;
    if (item.kind == Item::kJoint) {
      const auto& js = item.joint;
      const auto it = std::find(js->name.begin(), js->name.end(), result.settings.joint_name);
      if (it == js->name.end() || js->position.size() < js->name.size()) continue;
      track.add(js->header.stamp.toSec(), js->position[static_cast<size_t>(it - js->name.begin())]);
      ++result.encoder_samples;
      placeReady(false);
    } else if (item.kind == Item::kTrigger) {
      const auto& trigger = item.trigger;
      ++result.triggers;
      const uint64_t id = first_trigger_id + recent_triggers.size();
      recent_triggers.push_back(trigger);
      while (recent_triggers.size() > options.pairing.max_triggers) {
        recent_triggers.pop_front();
        ++first_trigger_id;
      }
      takeDecided(pairing.addTrigger(
          TriggerRecord{id, trigger->header.stamp.toSec(), trigger->sequence}));
    } else {
      const uint64_t id = next_frame_id++;
      waiting.emplace(id, item.image);
      takeDecided(
          pairing.addFrame(FrameRecord{id, item.image->header.stamp.toSec(), item.bag_time_s}));
      takeDecided(pairing.expire(item.bag_time_s));
    }
    processReady(false);
  }
  {
    std::lock_guard<std::mutex> lock(queue_mutex);
    reader_stop = true;
    queue_cv.notify_all();
  }
  for (auto& r : reader_pool) r.join();
  result.read_s = seconds(read_started);
  if (!stop) takeDecided(pairing.flush());
  processReady(true);
  placeReady(true);
  if (!reader_error.empty() && result.problem.empty() && next_chunk >= reader_error_chunk) {
    std::ostringstream m;
    m << "the bag is damaged in chunk " << reader_error_chunk << ", after the message recorded at "
      << std::fixed << std::setprecision(3) << last_good_time_s << " s (" << reader_error
      << "); the cloud holds the " << result.frames << " frames before it";
    result.problem = m.str();
  }
  if (result.encoder_samples == 0 && result.problem.empty()) {
    result.problem = "the bag has no joint states for joint '" + result.settings.joint_name +
                     "': no frame could be placed";
  }

  const auto snapshot = accumulator.snapshot();
  result.points = snapshot.flatten();
  result.scan_duration_s = have_first ? last_s - first_s : 0.0;
  return result;
}

}  // namespace scanner
