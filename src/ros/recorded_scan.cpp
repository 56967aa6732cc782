#include "scanner/ros/recorded_scan.h"

#include <map>
#include <set>

#include "scanner/core/bag_file.h"
#include "scanner/ros/topics.h"

namespace scanner {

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
  BagStreamOptions options;
  options.decode_threads = 1;
  options.max_chunks_ahead = 2;
  BagMessageStream stream(
      bag_path,
      [&](const BagConnection& c, double, const uint8_t* data,
          uint32_t size) -> std::shared_ptr<void> {
        if (!wanted.count(c.topic)) return nullptr;
        return std::make_shared<std::string>(
            stringMessage(std::vector<uint8_t>(data, data + size)));
      },
      options);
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
