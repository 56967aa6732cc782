#include "scanner/core/line_extraction_config.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

// An integer in [lo, hi], or the fallback when the key is absent. Read as a number first, so
// that a huge value is reported as out of range rather than wrapped into an int.
int integerInRange(StrictMap& m, const std::string& key, int lo, int hi, int fallback) {
  if (!m.defined(key)) return fallback;
  const double v = m.number(key);
  if (v != std::floor(v)) m.fail(key, "must be a whole number");
  if (v < lo || v > hi) {
    std::ostringstream msg;
    msg.precision(15);
    msg << "must lie in " << lo << ".." << hi << ", not " << v;
    m.fail(key, msg.str());
  }
  return static_cast<int>(v);
}

SegmentationOptions readSegmentation(StrictMap m) {
  SegmentationOptions s;
  s.color = laserColorFromName(m.choice("color", {"green", "red", "blue", "white"},
                                        laserColorName(s.color)));
  s.min_signal = m.positive("min_signal", s.min_signal);
  s.high_pass_sigma_px = m.nonNegative("high_pass_sigma_px", s.high_pass_sigma_px);
  s.sample_step = integerInRange(m, "sample_step", 1, 8, s.sample_step);
  m.finish();
  return s;
}

StegerOptions readSteger(StrictMap m) {
  StegerOptions s;
  // The ranges are LineExtractor's own, checked here so that the error names the key and line.
  s.sigma_px = m.inRange("sigma_px", 0.5, 20.0, s.sigma_px);
  s.min_strength = m.positive("min_strength", s.min_strength);
  s.min_anisotropy = m.number("min_anisotropy", s.min_anisotropy);
  if (s.min_anisotropy < 1.0) {
    m.fail("min_anisotropy", "must be at least 1 (the ratio of the Hessian's eigenvalues)");
  }
  s.max_link_distance_px = m.inRange("max_link_distance_px", 1.0, 10.0, s.max_link_distance_px);
  s.max_link_angle_deg = m.number("max_link_angle_deg", s.max_link_angle_deg);
  if (!(s.max_link_angle_deg > 0.0 && s.max_link_angle_deg <= 90.0)) {
    m.fail("max_link_angle_deg", "must lie in (0, 90] degrees");
  }
  s.min_points = integerInRange(m, "min_points", 1, 1000000, s.min_points);
  m.finish();
  return s;
}

}  // namespace

LineExtractorOptions parseLineExtractorOptions(const std::string& yaml_text,
                                               const std::string& source) {
  const YAML::Node root_node = parseYaml(yaml_text, source);
  LineExtractorOptions options;
  // A file of comments only is all defaults.
  if (root_node.IsNull()) return options;
  StrictMap root(root_node, source, "");
  if (root.defined("segmentation")) {
    options.segmentation = readSegmentation(root.map("segmentation"));
  }
  if (root.defined("steger")) options.steger = readSteger(root.map("steger"));
  root.finish();
  // The extractor's own check, so that a rule added there is never missed here.
  try {
    LineExtractor check(options);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return options;
}

LineExtractorOptions loadLineExtractorOptions(const std::string& path) {
  return parseLineExtractorOptions(readTextFile(path, "line extractor file"), path);
}

CodedLineExtractorOptions parseCodedLineExtractorOptions(const std::string& yaml_text,
                                                         const std::string& source) {
  const YAML::Node root_node = parseYaml(yaml_text, source);
  CodedLineExtractorOptions options;
  if (root_node.IsNull()) return options;
  StrictMap root(root_node, source, "");
  options.decoder = root.choice("decoder", {"dp", "paper"}, "dp") == "dp" ? CodedDecoder::kDp
                                                                           : CodedDecoder::kPaper;
  if (root.defined("hues_deg")) {
    StrictMap hues = root.map("hues_deg");
    for (const CodeColor& c : sixColors()) {
      if (hues.defined(c.name)) options.hues_deg[c.name] = hues.inRange(c.name, 0.0, 360.0);
    }
    hues.finish();  // a name that is no colour of the pattern
  }
  CodedExtractionOptions& e = options.extraction;
  e.min_saturation = root.inRange("min_saturation", 0.0, 1.0, e.min_saturation);
  e.max_hue_distance_deg = root.inRange("max_hue_distance_deg", 1.0, 90.0, e.max_hue_distance_deg);
  root.finish();
  return options;
}

CodedLineExtractorOptions loadCodedLineExtractorOptions(const std::string& path) {
  return parseCodedLineExtractorOptions(readTextFile(path, "coded line extractor file"), path);
}

std::string codedLineExtractorOptionsToYaml(const CodedLineExtractorOptions& options,
                                            const std::string& comment) {
  std::ostringstream out;
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) out << "# " << line << "\n";
  out << "decoder: " << (options.decoder == CodedDecoder::kDp ? "dp" : "paper") << "\n";
  if (!options.hues_deg.empty()) {
    out << "hues_deg: {";
    bool first = true;
    for (const CodeColor& c : sixColors()) {  // in the wheel's order
      const auto it = options.hues_deg.find(c.name);
      if (it == options.hues_deg.end()) continue;
      char hue[32];
      std::snprintf(hue, sizeof(hue), "%.1f", it->second);
      out << (first ? "" : ", ") << c.name << ": " << hue;
      first = false;
    }
    out << "}\n";
  }
  out << "min_saturation: " << options.extraction.min_saturation << "\n"
      << "max_hue_distance_deg: " << options.extraction.max_hue_distance_deg << "\n";
  return out.str();
}

}  // namespace scanner
