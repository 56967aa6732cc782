#include "scanner/ros/recorded_scan.h"

#include <algorithm>
#include <map>
#include <set>

#include <tf2_msgs/TFMessage.h>

#include "scanner/core/bag_file.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/topics.h"

namespace scanner {
namespace {

// For the few messages a scan records at its start: one decoding thread, little read ahead.
BagStreamOptions startOfBagStream() {
  BagStreamOptions options;
  options.decode_threads = 1;
  options.max_chunks_ahead = 2;
  return options;
}

}  // namespace

RecordedScan readRecordedScan(const std::string& bag_path) {
  RecordedScan r;
  r.bag_path = bag_path;
  const std::map<std::string, std::optional<SettingsLayer>*> wanted{
      {std::string("/") + topics::kCalibration, &r.calibration},
      {std::string("/") + topics::kLineExtractorSettings, &r.line_extractor},
      {std::string("/") + topics::kTriangulatorSettings, &r.triangulator},
      {std::string("/") + topics::kScanSettings, &r.accumulator}};
  // A complete bag lists its topics: the ones it lacks are not looked for.
  std::set<std::string> looking;
  if (const auto connections = indexedBagConnections(bag_path)) {
    for (const BagConnection& c : *connections) {
      if (wanted.count(c.topic)) looking.insert(c.topic);
    }
  } else {
    for (const auto& w : wanted) looking.insert(w.first);
  }
  if (looking.empty()) return r;
  BagMessageStream stream(
      bag_path,
      [&](const BagConnection& c, double, const uint8_t* data,
          uint32_t size) -> std::shared_ptr<void> {
        if (!wanted.count(c.topic)) return nullptr;
        return std::make_shared<std::string>(
            stringMessage(std::vector<uint8_t>(data, data + size)));
      },
      startOfBagStream());
  BagMessageStream::Item item;
  while (!looking.empty() && stream.next(&item)) {
    std::optional<SettingsLayer>* slot = wanted.at(item.connection->topic);
    if (*slot) continue;  // the first one is the scan's
    *slot = SettingsLayer{*std::static_pointer_cast<std::string>(item.value),
                          bag_path + " (" + item.connection->topic + ")"};
    looking.erase(item.connection->topic);
  }
  return r;
}

Calibration loadCalibrationSource(const std::string& source) {
  const std::string bag = bagOfSource(source);
  if (bag.empty()) return loadCalibration(source);
  const std::string topic = std::string("/") + topics::kCalibration;
  const auto message = firstBagMessage(bag, topic);
  if (!message) {
    throw BagFileError("bag '" + bag + "' holds no " + topic + " (it was recorded without the "
                       "accumulator running); give the calibration file instead");
  }
  return parseCalibration(stringMessage(*message), bag + " (" + topic + ")");
}

std::optional<Rigid3> recordedMount(const std::string& bag_path, const std::string& vehicle_frame,
                                    const std::string& base_frame) {
  const std::string topic = "/tf_static";
  if (const auto connections = indexedBagConnections(bag_path)) {
    if (std::none_of(connections->begin(), connections->end(),
                     [&](const BagConnection& c) { return c.topic == topic; })) {
      return std::nullopt;
    }
  }
  BagMessageStream stream(
      bag_path,
      [&](const BagConnection& c, double, const uint8_t* data,
          uint32_t size) -> std::shared_ptr<void> {
        static const auto other = std::make_shared<int>(0);  // its time ends the search
        if (c.topic != topic) return other;
        auto m = std::make_shared<tf2_msgs::TFMessage>();
        ros::serialization::IStream in(const_cast<uint8_t*>(data), size);
        ros::serialization::deserialize(in, *m);
        return m;
      },
      startOfBagStream());
  BagMessageStream::Item item;
  double first_s = -1.0;
  while (stream.next(&item)) {
    if (first_s < 0) first_s = item.time_s;
    if (item.time_s > first_s + 30.0) break;
    if (item.connection->topic != topic) continue;
    for (const auto& t : std::static_pointer_cast<tf2_msgs::TFMessage>(item.value)->transforms) {
      if (t.header.frame_id == vehicle_frame && t.child_frame_id == base_frame) return toRigid3(t);
    }
  }
  return std::nullopt;
}

Rigid3 loadMountSource(const std::string& source, const std::string& vehicle_frame,
                       const std::string& base_frame) {
  const std::string bag = bagOfSource(source);
  if (bag.empty()) return loadMount(source);
  if (const auto mount = recordedMount(bag, vehicle_frame, base_frame)) return *mount;
  throw BagFileError("bag '" + bag + "' holds no mount " + vehicle_frame + " -> " + base_frame +
                     " in /tf_static (the accumulator publishes it when given its mount file); "
                     "give the mount file (config/mounts/): reconstruct_bag --mount FILE, "
                     "offline_reconstruct.launch mount:=FILE, or the accumulator's parameter "
                     "mount");
}

const std::optional<SettingsLayer>& RecordedScan::stage(const std::string& topic) const {
  if (topic == topics::kLineExtractorSettings) return line_extractor;
  if (topic == topics::kTriangulatorSettings) return triangulator;
  if (topic == topics::kScanSettings) return accumulator;
  throw std::invalid_argument("no stage's settings are recorded on " + topic);
}

std::string bagOfSource(const std::string& source) {
  return source.rfind("bag:", 0) == 0 ? source.substr(4) : "";
}

std::string missingSettingsNote(const std::string& bag_path, const char* topic) {
  return bag_path + " holds no /" + topic +
         " (it was recorded before the stages' settings were): the defaults are used";
}

AccumulatorSettings accumulatorSettingsBeforeRecording() {
  AccumulatorSettings s = defaultAccumulatorSettings();
  s.accumulator.standstill_rad = 0.0;
  return s;
}

}  // namespace scanner
