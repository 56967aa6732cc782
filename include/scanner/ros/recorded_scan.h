// What a scan's bag recorded about how it was made, as its nodes published it (latched, each
// once): the calibration and every stage's settings (core/stage_settings.h), with the build that
// made them. Read without rosbag (core/bag_file.h), so a bag cut off still tells.
#pragma once

#include <optional>
#include <string>

#include "scanner/core/stage_settings.h"

namespace scanner {

struct RecordedScan {
  std::string bag_path;
  std::optional<SettingsLayer> calibration;     // /calibration (the YAML calibration file)
  std::optional<SettingsLayer> line_extractor;  // /line_extractor_settings
  std::optional<SettingsLayer> triangulator;    // /triangulator_settings
  std::optional<SettingsLayer> accumulator;     // /scan_settings

  // The stage whose topic (topics::kLineExtractorSettings, ...) is given.
  const std::optional<SettingsLayer>& stage(const std::string& topic) const;
};

// Reads them in one pass, stopping once all are found (they come at a scan's start). Throws
// BagFileError for a file that is no bag.
RecordedScan readRecordedScan(const std::string& bag_path);

// A calibration from a YAML file, or with "bag:PATH" the one recorded in a bag's /calibration.
// Throws ConfigError or BagFileError naming the file and what is wrong.
Calibration loadCalibrationSource(const std::string& source);

// The mount a mobile scan recorded: vehicle_frame -> base_frame in the bag's /tf_static (the
// accumulator publishes it from its mount file), looked for in the bag's first 30 s, where the
// recorder receives the latched transforms; empty when it is not there.
std::optional<Rigid3> recordedMount(const std::string& bag_path, const std::string& vehicle_frame,
                                    const std::string& base_frame);

// A mount (vehicle -> base_frame) from a file (core/vehicle_mount.h), or with "bag:PATH" the one
// recorded in a bag (recordedMount). Throws ConfigError or BagFileError naming what is missing.
Rigid3 loadMountSource(const std::string& source, const std::string& vehicle_frame,
                       const std::string& base_frame);

// The bag a "bag:PATH" source names, or "" for any other source (a file).
std::string bagOfSource(const std::string& source);

// The note for a stage whose settings a bag lacks: "PATH holds no /topic (it was recorded before
// the stages' settings were): the defaults are used".
std::string missingSettingsNote(const std::string& bag_path, const char* topic);

// Settings a recording of the accumulator lacks take the values they had before they were
// recorded: every frame kept (standstill_deg 0).
AccumulatorSettings accumulatorSettingsBeforeRecording();

}  // namespace scanner
