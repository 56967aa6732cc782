#include "scanner/core/line_extraction_config.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "scanner/core/yaml_strict.h"
#include "settings_keys.h"

namespace scanner {

LineExtractorOptions parseLineExtractorOptions(const std::string& yaml_text,
                                               const std::string& source) {
  const YAML::Node root_node = parseYaml(yaml_text, source);
  LineExtractorOptions options;
  // A file of comments only is all defaults.
  if (root_node.IsNull()) return options;
  StrictMap root(root_node, source, "");
  if (root.defined("segmentation")) {
    StrictMap m = root.map("segmentation");
    readSegmentationKeys(m, &options.segmentation);
    m.finish();
  }
  if (root.defined("steger")) {
    StrictMap m = root.map("steger");
    readStegerKeys(m, &options.steger);
    m.finish();
  }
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
  readCodedKeys(root, &options);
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
  out << "decoder: " << (options.decoding.decoder == CodedDecoder::kDp ? "dp" : "paper") << "\n";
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
