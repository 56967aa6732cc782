// The line extractor's YAML options: defaults, every key read, typos and impossible values
// rejected by name, and the shipped files.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "scanner/core/line_extraction_config.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

// The ConfigError text for some YAML, or "" when it parses.
std::string errorOf(const std::string& yaml) {
  try {
    parseLineExtractorOptions(yaml, "extractor.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

void expectDefaults(const LineExtractorOptions& o) {
  const LineExtractorOptions d;
  EXPECT_EQ(o.segmentation.color, d.segmentation.color);
  EXPECT_EQ(o.segmentation.min_signal, d.segmentation.min_signal);
  EXPECT_EQ(o.segmentation.high_pass_sigma_px, d.segmentation.high_pass_sigma_px);
  EXPECT_EQ(o.segmentation.sample_step, d.segmentation.sample_step);
  EXPECT_EQ(o.steger.sigma_px, d.steger.sigma_px);
  EXPECT_EQ(o.steger.min_strength, d.steger.min_strength);
  EXPECT_EQ(o.steger.min_anisotropy, d.steger.min_anisotropy);
  EXPECT_EQ(o.steger.max_link_distance_px, d.steger.max_link_distance_px);
  EXPECT_EQ(o.steger.max_link_angle_deg, d.steger.max_link_angle_deg);
  EXPECT_EQ(o.steger.min_points, d.steger.min_points);
}

TEST(LineExtractorConfig, EveryKeyIsOptional) {
  expectDefaults(parseLineExtractorOptions("", "empty.yaml"));
  expectDefaults(parseLineExtractorOptions("# only a comment\n", "comment.yaml"));
  expectDefaults(parseLineExtractorOptions("segmentation: {}\nsteger: {}\n", "empty_maps.yaml"));
}

TEST(LineExtractorConfig, ReadsEveryKey) {
  const LineExtractorOptions o = parseLineExtractorOptions(
      "segmentation:\n"
      "  color: red\n"
      "  min_signal: 12.5\n"
      "  high_pass_sigma_px: 4\n"
      "  sample_step: 3\n"
      "steger:\n"
      "  sigma_px: 2.25\n"
      "  min_strength: 0.75\n"
      "  min_anisotropy: 3\n"
      "  max_link_distance_px: 4\n"
      "  max_link_angle_deg: 20\n"
      "  min_points: 25\n",
      "all.yaml");
  EXPECT_EQ(o.segmentation.color, LaserColor::kRed);
  EXPECT_EQ(o.segmentation.min_signal, 12.5);
  EXPECT_EQ(o.segmentation.high_pass_sigma_px, 4.0);
  EXPECT_EQ(o.segmentation.sample_step, 3);
  EXPECT_EQ(o.steger.sigma_px, 2.25);
  EXPECT_EQ(o.steger.min_strength, 0.75);
  EXPECT_EQ(o.steger.min_anisotropy, 3.0);
  EXPECT_EQ(o.steger.max_link_distance_px, 4.0);
  EXPECT_EQ(o.steger.max_link_angle_deg, 20.0);
  EXPECT_EQ(o.steger.min_points, 25);
  // A key left out keeps its default beside the ones given.
  const LineExtractorOptions partial = parseLineExtractorOptions("steger: {sigma_px: 3}", "p");
  EXPECT_EQ(partial.steger.sigma_px, 3.0);
  EXPECT_EQ(partial.steger.min_points, LineExtractorOptions().steger.min_points);
}

TEST(LineExtractorConfig, RejectsUnknownKeysByName) {
  // The file, the key path and the line.
  const std::string typo = errorOf("steger:\n  sigma: 2\n");
  EXPECT_NE(typo.find("extractor.yaml"), std::string::npos) << typo;
  EXPECT_NE(typo.find("sigma"), std::string::npos) << typo;
  EXPECT_NE(errorOf("segmentaton: {color: red}\n").find("segmentaton"), std::string::npos);
  EXPECT_NE(errorOf("segmentation: {colour: red}\n").find("colour"), std::string::npos);
  EXPECT_NE(errorOf("steger: 2\n").find("'steger'"), std::string::npos);
  EXPECT_NE(errorOf("steger: [1, 2]\n").find("'steger'"), std::string::npos);
}

TEST(LineExtractorConfig, RejectsImpossibleValuesByName) {
  struct Case {
    std::string yaml, key;
  };
  const Case cases[] = {
      {"segmentation: {color: purple}", "'segmentation.color'"},
      {"segmentation: {min_signal: 0}", "'segmentation.min_signal'"},
      {"segmentation: {min_signal: abc}", "'segmentation.min_signal'"},
      {"segmentation: {high_pass_sigma_px: -1}", "'segmentation.high_pass_sigma_px'"},
      {"segmentation: {sample_step: 0}", "'segmentation.sample_step'"},
      {"segmentation: {sample_step: 9}", "'segmentation.sample_step'"},
      {"segmentation: {sample_step: 1.5}", "'segmentation.sample_step'"},
      {"steger: {sigma_px: 0.1}", "'steger.sigma_px'"},
      {"steger: {sigma_px: 25}", "'steger.sigma_px'"},
      {"steger: {sigma_px: ~}", "'steger.sigma_px'"},
      {"steger: {min_strength: 0}", "'steger.min_strength'"},
      {"steger: {min_anisotropy: 0.5}", "'steger.min_anisotropy'"},
      {"steger: {max_link_distance_px: 0.5}", "'steger.max_link_distance_px'"},
      {"steger: {max_link_distance_px: 11}", "'steger.max_link_distance_px'"},
      {"steger: {max_link_angle_deg: 0}", "'steger.max_link_angle_deg'"},
      {"steger: {max_link_angle_deg: 91}", "'steger.max_link_angle_deg'"},
      {"steger: {min_points: 0}", "'steger.min_points'"},
      {"steger: {min_points: 99999999999}", "'steger.min_points'"},
  };
  for (const Case& c : cases) {
    const std::string error = errorOf(c.yaml);
    EXPECT_NE(error.find(c.key), std::string::npos) << c.yaml << " gave: '" << error << "'";
  }
  // A syntax error names the file too.
  EXPECT_NE(errorOf("steger: {sigma_px: 2").find("extractor.yaml"), std::string::npos);
}

TEST(LineExtractorConfig, MissingFileIsNamed) {
  try {
    loadLineExtractorOptions("/nonexistent/extractor.yaml");
    FAIL() << "a missing file loaded";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/extractor.yaml"), std::string::npos);
  }
}

// The commented default file must say what the struct says, or it misleads whoever copies it.
TEST(LineExtractorConfig, ShippedDefaultFileHoldsTheDefaults) {
  expectDefaults(loadLineExtractorOptions(kConfig + "/line_extractor.yaml"));
}

TEST(LineExtractorConfig, EveryShippedFileLoadsAndBuildsAnExtractor) {
  int loaded = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kConfig)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("line_extractor", 0) != 0 || entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(name);
    EXPECT_NO_THROW(LineExtractor(loadLineExtractorOptions(entry.path().string())));
    ++loaded;
  }
  EXPECT_GE(loaded, 4);
}

// calibrate_lasers --hues-out writes the decoder's options with the hues it measured; the file
// reads back as written, and a bad key in it is still named.
TEST(CodedLineExtractorConfig, WrittenOptionsReadBack) {
  CodedLineExtractorOptions o;
  o.decoding.decoder = CodedDecoder::kPaper;
  o.hues_deg = {{"red", 4.14}, {"magenta", 251.96}};
  o.extraction.min_saturation = 0.3;
  o.extraction.max_hue_distance_deg = 25;
  const std::string text = codedLineExtractorOptionsToYaml(o, "measured\nfrom 6 poses");
  EXPECT_EQ(text.rfind("# measured\n# from 6 poses\n", 0), 0u) << text;
  const CodedLineExtractorOptions back = parseCodedLineExtractorOptions(text, "hues.yaml");
  EXPECT_EQ(back.decoding.decoder, CodedDecoder::kPaper);
  ASSERT_EQ(back.hues_deg.size(), 2u);
  EXPECT_NEAR(back.hues_deg.at("red"), 4.1, 1e-9);
  EXPECT_NEAR(back.hues_deg.at("magenta"), 252.0, 1e-9);
  EXPECT_DOUBLE_EQ(back.extraction.min_saturation, 0.3);
  EXPECT_DOUBLE_EQ(back.extraction.max_hue_distance_deg, 25);
  EXPECT_THROW(parseCodedLineExtractorOptions("hues_deg: {violet: 270}\n", "h.yaml"), ConfigError);
}

}  // namespace
}  // namespace scanner
