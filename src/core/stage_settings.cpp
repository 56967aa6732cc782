#include "scanner/core/stage_settings.h"

#include <charconv>
#include <cmath>
#include <set>
#include <sstream>

#include "scanner/core/yaml_strict.h"
#include "settings_keys.h"

namespace scanner {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

// "key: value" lines; numbers in the shortest text that reads back to the same double, so that a
// recording rebuilds its cloud byte for byte.
class SettingsWriter {
 public:
  explicit SettingsWriter(const std::string& stage) {
    out_ << "# scanner " << stage << " settings (include/scanner/core/stage_settings.h)\n";
    const BuildInfo& build = thisBuild();
    text("scanner_version", build.version);
    text("scanner_commit", build.commit);
  }
  void number(const char* key, double value) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof(buf), value);
    out_ << key << ": " << std::string(buf, r.ptr) << "\n";
  }
  void integer(const char* key, long long value) { out_ << key << ": " << value << "\n"; }
  void text(const char* key, const std::string& value) {
    YAML::Emitter e;
    e << YAML::DoubleQuoted << value;
    out_ << key << ": " << e.c_str() << "\n";
  }
  void numbers(const char* key, const std::map<std::string, double>& values) {
    out_ << key << ": {";
    bool first = true;
    for (const auto& [name, v] : values) {
      char buf[64];
      const auto r = std::to_chars(buf, buf + sizeof(buf), v);
      out_ << (first ? "" : ", ") << name << ": " << std::string(buf, r.ptr);
      first = false;
    }
    out_ << "}\n";
  }
  std::string str() const { return out_.str(); }

 private:
  std::ostringstream out_;
};

// The root map of a settings text; the build keys are read (and so allowed) here.
StrictMap settingsMap(const YAML::Node& root, const std::string& source) {
  StrictMap m(root.IsNull() ? YAML::Node(YAML::NodeType::Map) : root, source, "");
  m.text("scanner_version", "");
  m.text("scanner_commit", "");
  return m;
}

double tunable(StrictMap& m, const std::string& key, double fallback) {
  const auto& [lo, hi] = lineExtractorTunableRanges().at(key);
  return m.inRange(key, lo, hi, fallback);
}

int tunableInteger(StrictMap& m, const std::string& key, int fallback) {
  const auto& [lo, hi] = lineExtractorTunableRanges().at(key);
  return m.integerInRange(key, static_cast<int>(lo), static_cast<int>(hi), fallback);
}

}  // namespace

std::string describeBuild(const BuildInfo& build) {
  if (build.version.empty() && build.commit.empty()) return "an unrecorded build";
  return "scanner " + build.version + " (" + build.commit + ")";
}

const std::map<std::string, std::pair<double, double>>& lineExtractorTunableRanges() {
  static const std::map<std::string, std::pair<double, double>> ranges{
      {"min_signal", {0.5, 255.0}},       {"high_pass_sigma_px", {0.0, 200.0}},
      {"sample_step", {1.0, 8.0}},        {"sigma_px", {0.5, 10.0}},
      {"min_strength", {0.01, 255.0}},    {"min_anisotropy", {1.0, 100.0}},
      {"max_link_distance_px", {1.0, 10.0}}, {"max_link_angle_deg", {1.0, 90.0}},
      {"min_points", {1.0, 10000.0}}};
  return ranges;
}

LineExtractionSettings defaultLineExtractionSettings(ProjectorKind projector) {
  LineExtractionSettings s;
  if (projector == ProjectorKind::kCoded) {
    const CodedExtractionOptions coded;
    s.extractor.segmentation.min_signal = coded.min_signal;
    s.extractor.segmentation.high_pass_sigma_px = coded.high_pass_sigma_px;
    s.extractor.steger = coded.steger;
  }
  return s;
}

AccumulatorSettings defaultAccumulatorSettings() {
  AccumulatorSettings s;
  // A 40 ms line fit halves the cloud's error against interpolation for a 12-bit encoder at
  // 200 Hz (README, "The scan"); frames wait 20 ms longer for it.
  s.encoder.smoothing_window_s = 0.04;
  return s;
}

std::unique_ptr<FrameLineExtractor> makeFrameLineExtractor(const Calibration& calibration,
                                                           const LineExtractionSettings& s) {
  if (calibration.projector != ProjectorKind::kCoded) {
    return std::make_unique<LineExtractor>(s.extractor);
  }
  CodedLineExtractorOptions coded = s.coded;
  coded.extraction.min_signal = s.extractor.segmentation.min_signal;
  coded.extraction.high_pass_sigma_px = s.extractor.segmentation.high_pass_sigma_px;
  coded.extraction.steger = s.extractor.steger;
  return std::make_unique<CodedLineExtractor>(codedProjectorOf(calibration), coded);
}

std::string toYaml(const LineExtractionSettings& s) {
  SettingsWriter w("line_extractor");
  const SegmentationOptions& seg = s.extractor.segmentation;
  const StegerOptions& st = s.extractor.steger;
  w.text("color", laserColorName(seg.color));
  w.number("min_signal", seg.min_signal);
  w.number("high_pass_sigma_px", seg.high_pass_sigma_px);
  w.integer("sample_step", seg.sample_step);
  w.number("sigma_px", st.sigma_px);
  w.number("min_strength", st.min_strength);
  w.number("min_anisotropy", st.min_anisotropy);
  w.number("max_link_distance_px", st.max_link_distance_px);
  w.number("max_link_angle_deg", st.max_link_angle_deg);
  w.integer("min_points", st.min_points);
  w.number("max_latency_s", s.pairing.max_latency_s);
  w.number("max_wait_s", s.pairing.max_wait_s);
  w.integer("trigger_queue_size", static_cast<long long>(s.pairing.max_triggers));
  w.integer("frame_queue_size", static_cast<long long>(s.pairing.max_frames));
  w.text("decoder", s.coded.decoding.decoder == CodedDecoder::kDp ? "dp" : "paper");
  w.integer("row_step", s.coded.decoding.row_step);
  w.numbers("hues_deg", s.coded.hues_deg);
  w.number("min_saturation", s.coded.extraction.min_saturation);
  w.number("max_hue_distance_deg", s.coded.extraction.max_hue_distance_deg);
  w.integer("min_color_run", s.coded.extraction.min_color_run);
  w.number("max_step_px", s.coded.extraction.max_step_px);
  w.number("max_brightness_ratio", s.coded.extraction.max_brightness_ratio);
  w.number("ambiguous_hue_deg", s.coded.extraction.ambiguous_hue_deg);
  w.integer("min_rows", s.coded.decoding.min_rows);
  w.number("min_agreement", s.coded.decoding.min_agreement);
  w.number("edge_step_px", s.coded.decoding.edge_step_px);
  w.number("edge_strength_ratio", s.coded.decoding.edge_strength_ratio);
  w.number("min_color_confidence", s.coded.decoding.min_color_confidence);
  w.integer("follow_hue_passes", s.coded.follow_hue_passes);
  w.integer("follow_min_centres", s.coded.follow_min_centres);
  w.number("follow_min_shift_deg", s.coded.follow_min_shift_deg);
  w.number("band_min_m", s.coded.band.min_m);
  w.number("band_max_m", s.coded.band.max_m);
  return w.str();
}

std::string toYaml(const TriangulationOptions& t) {
  SettingsWriter w("triangulator");
  w.number("min_range_m", t.min_range_m);
  w.number("max_range_m", t.max_range_m);
  w.number("min_ray_plane_angle_deg", t.min_ray_plane_angle_deg);
  w.number("strength_scale", t.strength_scale);
  w.number("max_sharp_width_px", t.max_sharp_width_px);
  w.number("width_scale_px", t.width_scale_px);
  return w.str();
}

std::string toYaml(const AccumulatorSettings& s) {
  SettingsWriter w("accumulator");
  w.number("revolutions", s.accumulator.revolutions);
  w.number("voxel_m", s.accumulator.voxel_m);
  w.number("standstill_deg", s.accumulator.standstill_rad * kDegPerRad);
  w.number("encoder_latency_s", s.encoder.latency_s);
  w.number("encoder_smoothing_s", s.encoder.smoothing_window_s);
  w.number("encoder_max_gap_s", s.encoder.max_gap_s);
  w.integer("outlier_mean_k", s.outliers.mean_k);
  w.number("outlier_stddev_mul", s.outliers.stddev_mul);
  w.text("joint_name", s.joint_name);
  w.number("max_wait_s", s.max_wait_s);
  w.text("world_frame", s.world_frame);
  w.text("vehicle_frame", s.vehicle_frame);
  w.number("nav_max_gap_s", s.navigation.max_gap_s);
  w.number("nav_max_speed_m_s", s.navigation.max_speed_m_s);
  return w.str();
}

void readSegmentationKeys(StrictMap& m, SegmentationOptions* seg) {
  seg->color = laserColorFromName(
      m.choice("color", {"green", "red", "blue", "white"}, laserColorName(seg->color)));
  seg->min_signal = tunable(m, "min_signal", seg->min_signal);
  seg->high_pass_sigma_px = tunable(m, "high_pass_sigma_px", seg->high_pass_sigma_px);
  seg->sample_step = tunableInteger(m, "sample_step", seg->sample_step);
}

void readStegerKeys(StrictMap& m, StegerOptions* st) {
  st->sigma_px = tunable(m, "sigma_px", st->sigma_px);
  st->min_strength = tunable(m, "min_strength", st->min_strength);
  st->min_anisotropy = tunable(m, "min_anisotropy", st->min_anisotropy);
  st->max_link_distance_px = tunable(m, "max_link_distance_px", st->max_link_distance_px);
  st->max_link_angle_deg = tunable(m, "max_link_angle_deg", st->max_link_angle_deg);
  st->min_points = tunableInteger(m, "min_points", st->min_points);
}

void readPairingKeys(StrictMap& m, FramePairingOptions* p) {
  p->max_latency_s = m.inRange("max_latency_s", 0.001, 2.0, p->max_latency_s);
  p->max_wait_s = m.inRange("max_wait_s", 0.0, 10.0, p->max_wait_s);
  p->max_triggers = static_cast<size_t>(
      m.integerInRange("trigger_queue_size", 1, 10000, static_cast<int>(p->max_triggers)));
  p->max_frames = static_cast<size_t>(
      m.integerInRange("frame_queue_size", 1, 100, static_cast<int>(p->max_frames)));
}

void readCodedKeys(StrictMap& m, CodedLineExtractorOptions* c) {
  const std::string decoder =
      m.choice("decoder", {"dp", "paper"}, c->decoding.decoder == CodedDecoder::kDp ? "dp" : "paper");
  c->decoding.decoder = decoder == "dp" ? CodedDecoder::kDp : CodedDecoder::kPaper;
  c->decoding.row_step = m.integerInRange("row_step", 1, 64, c->decoding.row_step);
  if (m.defined("hues_deg")) {
    StrictMap hues = m.map("hues_deg");
    c->hues_deg.clear();
    for (const CodeColor& color : sixColors()) {
      if (hues.defined(color.name)) c->hues_deg[color.name] = hues.inRange(color.name, 0.0, 360.0);
    }
    hues.finish();  // a name that is no colour of the pattern
  }
  CodedExtractionOptions& e = c->extraction;
  e.min_saturation = m.inRange("min_saturation", 0.0, 1.0, e.min_saturation);
  e.max_hue_distance_deg = m.inRange("max_hue_distance_deg", 1.0, 90.0, e.max_hue_distance_deg);
  e.min_color_run = m.integerInRange("min_color_run", 1, 1000, e.min_color_run);
  e.max_step_px = m.inRange("max_step_px", 0.0, 10.0, e.max_step_px);
  e.max_brightness_ratio = m.inRange("max_brightness_ratio", 0.0, 100.0, e.max_brightness_ratio);
  e.ambiguous_hue_deg = m.inRange("ambiguous_hue_deg", 0.0, 60.0, e.ambiguous_hue_deg);
  FrameDecodingOptions& d = c->decoding;
  d.min_rows = m.integerInRange("min_rows", 1, 1000, d.min_rows);
  d.min_agreement = m.inRange("min_agreement", 0.51, 1.0, d.min_agreement);
  d.edge_step_px = m.inRange("edge_step_px", 0.0, 10.0, d.edge_step_px);
  d.edge_strength_ratio = m.inRange("edge_strength_ratio", 1.0, 100.0, d.edge_strength_ratio);
  d.min_color_confidence = m.inRange("min_color_confidence", 0.0, 1.0, d.min_color_confidence);
  c->follow_hue_passes = m.integerInRange("follow_hue_passes", 0, 10, c->follow_hue_passes);
  c->follow_min_centres = m.integerInRange("follow_min_centres", 1, 1000000, c->follow_min_centres);
  c->follow_min_shift_deg = m.inRange("follow_min_shift_deg", 0.0, 90.0, c->follow_min_shift_deg);
  c->band.min_m = m.inRange("band_min_m", 0.0, 100.0, c->band.min_m);
  c->band.max_m = m.inRange("band_max_m", 0.0, 100.0, c->band.max_m);
  if (!(c->band.max_m > c->band.min_m)) {
    throw ConfigError("band_max_m (" + std::to_string(c->band.max_m) +
                      ") must be greater than band_min_m (" + std::to_string(c->band.min_m) +
                      "): the coded decoder's working range");
  }
}

LineExtractionSettings readLineExtractionSettings(const std::string& yaml,
                                                  const std::string& source,
                                                  const LineExtractionSettings& base) {
  StrictMap m = settingsMap(parseYaml(yaml, source), source);
  LineExtractionSettings s = base;
  readSegmentationKeys(m, &s.extractor.segmentation);
  readStegerKeys(m, &s.extractor.steger);
  readPairingKeys(m, &s.pairing);
  readCodedKeys(m, &s.coded);
  m.finish();
  // The extractors' own checks, so that a rule added there is never missed here.
  try {
    LineExtractor check(s.extractor);
    FramePairing check_pairing(s.pairing);
  } catch (const std::invalid_argument& err) {
    throw ConfigError(source + ": " + err.what());
  }
  return s;
}

TriangulationOptions readTriangulationSettings(const std::string& yaml, const std::string& source,
                                               const TriangulationOptions& base) {
  StrictMap m = settingsMap(parseYaml(yaml, source), source);
  TriangulationOptions t = base;
  t.min_range_m = m.inRange("min_range_m", 0.0, 100.0, t.min_range_m);
  t.max_range_m = m.inRange("max_range_m", 0.01, 1000.0, t.max_range_m);
  t.min_ray_plane_angle_deg = m.inRange("min_ray_plane_angle_deg", 0.0, 89.0, t.min_ray_plane_angle_deg);
  t.strength_scale = m.inRange("strength_scale", 1e-3, 1e6, t.strength_scale);
  t.max_sharp_width_px = m.inRange("max_sharp_width_px", 0.0, 100.0, t.max_sharp_width_px);
  t.width_scale_px = m.inRange("width_scale_px", 1e-3, 100.0, t.width_scale_px);
  m.finish();
  if (t.max_range_m <= t.min_range_m) {
    throw ConfigError(source + ": max_range_m (" + std::to_string(t.max_range_m) +
                      ") must be greater than min_range_m (" + std::to_string(t.min_range_m) +
                      ")");
  }
  return t;
}

AccumulatorSettings readAccumulatorSettings(const std::string& yaml, const std::string& source,
                                            const AccumulatorSettings& base) {
  StrictMap m = settingsMap(parseYaml(yaml, source), source);
  AccumulatorSettings s = base;
  s.accumulator.revolutions = m.inRange("revolutions", 0.0, 1000.0, s.accumulator.revolutions);
  s.accumulator.voxel_m = m.inRange("voxel_m", 0.0, 1.0, s.accumulator.voxel_m);
  s.accumulator.standstill_rad =
      m.inRange("standstill_deg", 0.0, 10.0, s.accumulator.standstill_rad * kDegPerRad) /
      kDegPerRad;
  s.encoder.latency_s = m.inRange("encoder_latency_s", -1.0, 1.0, s.encoder.latency_s);
  s.encoder.smoothing_window_s =
      m.inRange("encoder_smoothing_s", 0.0, 1.0, s.encoder.smoothing_window_s);
  s.encoder.max_gap_s = m.inRange("encoder_max_gap_s", 1e-4, 10.0, s.encoder.max_gap_s);
  s.outliers.mean_k = m.integerInRange("outlier_mean_k", 0, 1000, s.outliers.mean_k);
  s.outliers.stddev_mul = m.inRange("outlier_stddev_mul", 0.01, 100.0, s.outliers.stddev_mul);
  s.joint_name = m.text("joint_name", s.joint_name);
  s.max_wait_s = m.inRange("max_wait_s", 0.01, 600.0, s.max_wait_s);
  s.world_frame = m.text("world_frame", s.world_frame);
  s.vehicle_frame = m.text("vehicle_frame", s.vehicle_frame);
  s.navigation.max_gap_s = m.inRange("nav_max_gap_s", 1e-3, 60.0, s.navigation.max_gap_s);
  s.navigation.max_speed_m_s =
      m.inRange("nav_max_speed_m_s", 1e-3, 1000.0, s.navigation.max_speed_m_s);
  m.finish();
  if (s.joint_name.empty()) throw ConfigError(source + ": joint_name is empty");
  for (const auto& [key, frame] : {std::pair<const char*, const std::string*>{"world_frame",
                                                                              &s.world_frame},
                                    {"vehicle_frame", &s.vehicle_frame}}) {
    if (!frame->empty() && frame->front() == '/') {
      throw ConfigError(source + ": " + key + " '" + *frame + "' starts with '/'; tf2's frame "
                        "ids have none: write " + frame->substr(1));
    }
  }
  if (!s.world_frame.empty() && s.vehicle_frame.empty()) {
    throw ConfigError(source + ": vehicle_frame is empty; name the frame the mount hangs from");
  }
  if (s.encoder.smoothing_window_s > s.encoder.history_s / 2) {
    throw ConfigError(source + ": encoder_smoothing_s is longer than half the encoder history (" +
                      std::to_string(s.encoder.history_s) + " s)");
  }
  return s;
}

BuildInfo recordedBuild(const std::string& yaml) {
  BuildInfo b;
  const YAML::Node root = parseYaml(yaml, "settings");
  if (!root.IsMap()) return b;
  if (root["scanner_version"]) b.version = root["scanner_version"].as<std::string>();
  if (root["scanner_commit"]) b.commit = root["scanner_commit"].as<std::string>();
  return b;
}

namespace {

// key -> its value as text, in the order of the text.
std::vector<std::pair<std::string, std::string>> settingsValues(const std::string& yaml) {
  std::vector<std::pair<std::string, std::string>> out;
  const YAML::Node root = parseYaml(yaml, "settings");
  if (!root.IsMap()) return out;
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (key == "scanner_version" || key == "scanner_commit") continue;
    YAML::Emitter e;
    e << YAML::Flow << kv.second;
    out.emplace_back(key, e.c_str());
  }
  return out;
}

}  // namespace

std::vector<std::string> settingsChanges(const std::string& before_yaml,
                                         const std::string& after_yaml) {
  const auto before = settingsValues(before_yaml);
  const auto after = settingsValues(after_yaml);
  std::vector<std::string> changes;
  for (const auto& [key, value] : after) {
    std::string old = "(none)";
    for (const auto& [k, v] : before) {
      if (k == key) old = v;
    }
    if (old != value) changes.push_back(key + ": " + old + " -> " + value);
  }
  return changes;
}

std::vector<std::string> settingsKeys(const std::string& yaml) {
  std::vector<std::string> keys;
  for (const auto& kv : settingsValues(yaml)) keys.push_back(kv.first);
  return keys;
}

}  // namespace scanner
