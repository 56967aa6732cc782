// The accumulator's settings that decide where each point lands, as YAML text: published latched
// with the scan (scan_settings), recorded in bags, and read back by the offline reconstruction so
// that it assembles the cloud exactly as the live scan did.
#pragma once

#include <string>

#include "scanner/core/encoder_track.h"
#include "scanner/core/scan_accumulator.h"

namespace scanner {

struct ScanSettings {
  AccumulatorOptions accumulator;  // revolutions, voxel_m, standstill_rad
  EncoderTrackOptions encoder;     // latency_s, smoothing_window_s, max_gap_s
  std::string joint_name = "scanner_joint";
};

// YAML with 17 significant digits: revolutions, voxel_m, standstill_deg (optional: absent in bags
// recorded before it, which kept every frame, so 0), encoder_latency_s, encoder_smoothing_s,
// encoder_max_gap_s, joint_name (the accumulator's parameter names).
std::string scanSettingsToYaml(const ScanSettings& settings);
// Parses scanSettingsToYaml's text; throws ConfigError naming a missing or unknown key.
ScanSettings parseScanSettings(const std::string& yaml_text, const std::string& source);

}  // namespace scanner
