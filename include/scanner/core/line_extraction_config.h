// The line extractor's options from YAML (config/line_extractor*.yaml): the keys mirror
// LineExtractorOptions, every one optional with the struct's default. ROS-free.
#pragma once

#include <string>

#include "scanner/core/coded_decoding.h"
#include "scanner/core/line_extraction.h"

namespace scanner {

// Parses line extractor YAML text; `source` names it in errors. Throws ConfigError (a
// std::runtime_error, yaml_strict.h) naming the key and the fix for an unknown key, a value of
// the wrong type or an impossible value.
LineExtractorOptions parseLineExtractorOptions(const std::string& yaml_text,
                                               const std::string& source);
// Loads and validates a line extractor file (see parseLineExtractorOptions); a missing or
// unreadable file is a ConfigError naming it.
LineExtractorOptions loadLineExtractorOptions(const std::string& path);

// The coded projector's decoder options from YAML (config/coded_decoder_sim.yaml): decoder
// (dp or paper), hues_deg (a hue per colour name), min_saturation, max_hue_distance_deg; every key
// optional. Throws ConfigError naming the key, as parseLineExtractorOptions does.
CodedLineExtractorOptions parseCodedLineExtractorOptions(const std::string& yaml_text,
                                                         const std::string& source);
CodedLineExtractorOptions loadCodedLineExtractorOptions(const std::string& path);
// The options as YAML that parseCodedLineExtractorOptions reads back (hues to 0.1 degree),
// `comment` first as # lines (calibrate_lasers --hues-out says where its hues come from).
std::string codedLineExtractorOptionsToYaml(const CodedLineExtractorOptions& options,
                                            const std::string& comment);

}  // namespace scanner
