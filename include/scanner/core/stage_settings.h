// The settings of each stage of the pipeline that decide which points come out, and where: each
// node publishes its own, latched, with the scan, the recorder keeps them in the bag, and the
// offline reconstruction starts from them, so that a bag alone rebuilds the cloud the scan made,
// or a better one with settings overridden, saying what differs. ROS-free.
//
// A stage's settings are YAML, a flat map whose keys are the node's parameter names (the same
// key is a launch argument, a node parameter, a reconstruct_bag --set and a recorded value), and
// the build that made them (scanner_version, scanner_commit). Reading is strict: an unknown key,
// a value of the wrong type (a queue size of 2.7) or out of range is an error naming the key.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/build_info.h"
#include "scanner/core/calibration.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/coded_decoding.h"
#include "scanner/core/encoder_track.h"
#include "scanner/core/frame_pairing.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/navigation_watch.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/core/triangulation.h"

namespace scanner {

// The line extractor's: the extraction's thresholds, filters and Steger options (for a coded
// projector, its coloured extraction's), the coded decoder's options, and the pairing of frames
// with trigger events (which laser a frame's points belong to).
struct LineExtractionSettings {
  LineExtractorOptions extractor;
  CodedLineExtractorOptions coded;  // extraction.{min_signal, high_pass_sigma_px, steger} unused:
                                    // `extractor`'s are the coded extraction's
  FramePairingOptions pairing;
};

// The defaults: the cross-line extraction's, or the coded extraction's own thresholds.
LineExtractionSettings defaultLineExtractionSettings(ProjectorKind projector);

// The accumulator's: where each frame's points land, which are left out, and which a save drops.
struct AccumulatorSettings {
  AccumulatorOptions accumulator;   // revolutions, voxel_m, standstill_deg
  EncoderTrackOptions encoder;      // encoder_latency_s, encoder_smoothing_s, encoder_max_gap_s
  OutlierFilterOptions outliers;    // outlier_mean_k, outlier_stddev_mul (applied on save)
  std::string joint_name = "scanner_joint";
  double max_wait_s = 2.0;          // a frame waits this long for encoder samples
  // A moving base (mobile mapping): each frame placed in world_frame through tf at its moment,
  // the navigation watched (nav_max_gap_s, nav_max_speed_m_s); "" places frames in scanner_base
  // (a static scan).
  std::string world_frame;
  std::string vehicle_frame = "vehicle";  // the mount's parent: vehicle -> scanner_base
  NavigationWatchOptions navigation;
};
AccumulatorSettings defaultAccumulatorSettings();

// The frame extractor the settings describe for this calibration's projector: the cross-line
// LineExtractor, or the CodedLineExtractor with the tunables of `settings.extractor`. The one
// place the nodes and the offline reconstruction build it. Throws std::invalid_argument for
// impossible options.
std::unique_ptr<FrameLineExtractor> makeFrameLineExtractor(const Calibration& calibration,
                                                           const LineExtractionSettings& settings);

// One stage's settings as YAML text, with this build's version and commit.
std::string toYaml(const LineExtractionSettings& settings);
std::string toYaml(const TriangulationOptions& settings);
std::string toYaml(const AccumulatorSettings& settings);

// Reads the keys of `yaml` (a map; `source` names it in errors) over `base`: a key absent keeps
// base's value, so a recording made before a key existed keeps its default, and a layer of
// overrides changes only what it names. Throws ConfigError naming the key, its source and the fix.
LineExtractionSettings readLineExtractionSettings(const std::string& yaml, const std::string& source,
                                                  const LineExtractionSettings& base);
TriangulationOptions readTriangulationSettings(const std::string& yaml, const std::string& source,
                                               const TriangulationOptions& base);
AccumulatorSettings readAccumulatorSettings(const std::string& yaml, const std::string& source,
                                            const AccumulatorSettings& base);

// The build recorded with settings (empty fields for a recording made before builds were).
BuildInfo recordedBuild(const std::string& yaml);

// The keys whose values differ between two settings texts of one stage, as "key: a -> b"; the
// build is not compared.
std::vector<std::string> settingsChanges(const std::string& before_yaml,
                                         const std::string& after_yaml);

// The keys a stage's settings have, for telling them from a node's other parameters.
std::vector<std::string> settingsKeys(const std::string& yaml);

// A layer of a stage's settings: some or all of its keys, and what it is, for errors and the log
// ("scan.bag (/scan_settings)", "parameters of /line_extractor", "--set").
struct SettingsLayer {
  std::string yaml;
  std::string source;
};

template <class Settings>
struct ResolvedSettings {
  Settings settings;
  std::string origin;                // a recording and the build that made it, or the defaults
  std::vector<std::string> changes;  // what the later layers changed: "min_signal: 25 -> 10 (...)"
};

template <class Settings>
using SettingsReader = Settings (*)(const std::string& yaml, const std::string& source,
                                    const Settings& base);

// A stage's settings from its layers: the recording when there is one (its missing keys from
// `recorded_base`, the values a recording made before they existed had), else the defaults; then
// each layer given now, overriding the keys it names. Throws what `read` throws.
template <class Settings>
ResolvedSettings<Settings> resolveSettings(const Settings& defaults,
                                           const std::optional<SettingsLayer>& recorded,
                                           const Settings& recorded_base,
                                           const std::vector<SettingsLayer>& layers,
                                           SettingsReader<Settings> read) {
  ResolvedSettings<Settings> r;
  if (recorded) {
    r.settings = read(recorded->yaml, recorded->source, recorded_base);
    r.origin = "as recorded in " + recorded->source + " by " +
               describeBuild(recordedBuild(recorded->yaml));
  } else {
    r.settings = defaults;
    r.origin = "the defaults";
  }
  for (const SettingsLayer& layer : layers) {
    if (layer.yaml.empty()) continue;
    const std::string before = toYaml(r.settings);
    r.settings = read(layer.yaml, layer.source, r.settings);
    for (const std::string& change : settingsChanges(before, toYaml(r.settings))) {
      r.changes.push_back(change + " (" + layer.source + ")");
    }
  }
  return r;
}

// "<origin>" or "<origin>, with <change>; <change>", for the log.
template <class Settings>
std::string describeSettings(const ResolvedSettings<Settings>& r) {
  std::string text = r.origin;
  for (size_t i = 0; i < r.changes.size(); ++i) text += (i ? "; " : ", changed: ") + r.changes[i];
  return text;
}

// The line extractor's tunable ranges, which its dynamic_reconfigure config must also have (a
// test compares them): key -> [lo, hi].
const std::map<std::string, std::pair<double, double>>& lineExtractorTunableRanges();

}  // namespace scanner
