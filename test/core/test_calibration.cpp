#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "scanner/core/calibration.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

const std::string kTruthFile = std::string(SCANNER_SOURCE_DIR) + "/config/calibration_sim_truth.yaml";

class CalibrationFile : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ifstream in(kTruthFile);
    ASSERT_TRUE(in.good()) << kTruthFile;
    std::stringstream buffer;
    buffer << in.rdbuf();
    text_ = buffer.str();
  }
  // The error text of parsing the shipped file with `from` replaced by `to` (once).
  std::string errorAfterEdit(const std::string& from, const std::string& to) const {
    std::string edited = text_;
    const size_t at = edited.find(from);
    EXPECT_NE(at, std::string::npos) << "the test's edit does not apply: " << from;
    if (at == std::string::npos) return "";
    edited.replace(at, from.size(), to);
    try {
      parseCalibration(edited, "edited.yaml");
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  }
  std::string text_;
};

TEST_F(CalibrationFile, ShippedFileLoads) {
  const Calibration cal = loadCalibration(kTruthFile);
  EXPECT_EQ(cal.camera.width, 1920);
  EXPECT_EQ(cal.camera.height, 1200);
  ASSERT_TRUE(cal.port.has_value());
  EXPECT_DOUBLE_EQ(cal.port->n_water, 1.333);
  ASSERT_EQ(cal.lasers.size(), 2u);
  EXPECT_NE(cal.laser(1), nullptr);
  EXPECT_EQ(cal.laser(7), nullptr);
  for (const Laser& l : cal.lasers) EXPECT_NEAR(l.plane.normal.norm(), 1.0, 1e-12);
}

TEST_F(CalibrationFile, YamlRoundTripIsExact) {
  const Calibration cal = parseCalibration(text_, "truth");
  const Calibration back = parseCalibration(calibrationToYaml(cal), "round trip");
  EXPECT_EQ(back.camera.fx, cal.camera.fx);
  EXPECT_EQ(back.camera.distortion, cal.camera.distortion);
  EXPECT_EQ(back.port->thickness_m, cal.port->thickness_m);
  for (size_t i = 0; i < cal.lasers.size(); ++i) {
    EXPECT_EQ(back.lasers[i].plane.normal, cal.lasers[i].plane.normal);
    EXPECT_EQ(back.lasers[i].plane.d, cal.lasers[i].plane.d);
    EXPECT_EQ(back.lasers[i].name, cal.lasers[i].name);
  }
  EXPECT_TRUE(back.rotor_T_camera.isApprox(cal.rotor_T_camera, 1e-15));
  // Without a port it says so explicitly and reads back without one.
  Calibration no_port = cal;
  no_port.port.reset();
  EXPECT_FALSE(parseCalibration(calibrationToYaml(no_port), "no port").port.has_value());
}

TEST_F(CalibrationFile, MissingKeyIsNamed) {
  const std::string e = errorAfterEdit("  fy: ", "  fy_missing: ");
  EXPECT_NE(e.find("'camera.fy' is missing"), std::string::npos) << e;
}

TEST_F(CalibrationFile, UnknownKeyIsNamedWithItsLine) {
  const std::string e = errorAfterEdit("encoder_offset_rad: 0", "encoder_offset_rad: 0\nencoder_ofset: 1");
  EXPECT_NE(e.find("unknown key 'encoder_ofset'"), std::string::npos) << e;
  EXPECT_NE(e.find("line 38"), std::string::npos) << e;
}

TEST_F(CalibrationFile, NonUnitNormalIsRejected) {
  const std::string e = errorAfterEdit("normal: [-0.69631062382279141, 0.69631062382279141",
                                       "normal: [-0.9, 0.69631062382279141");
  EXPECT_NE(e.find("'lasers[0].plane.normal'"), std::string::npos) << e;
  EXPECT_NE(e.find("unit vector"), std::string::npos) << e;
}

TEST_F(CalibrationFile, ImpossibleValuesAreRejected) {
  EXPECT_NE(errorAfterEdit("fx: 2133", "fx: -2133").find("'camera.fx'"), std::string::npos);
  EXPECT_NE(errorAfterEdit("width: 1920", "width: 0").find("'camera.width'"), std::string::npos);
  EXPECT_NE(errorAfterEdit("cx: 959.5", "cx: 5000").find("'camera.cx'"), std::string::npos);
  EXPECT_NE(errorAfterEdit("refractive_index_water: 1.333", "refractive_index_water: 0.5")
                .find("'port.refractive_index_water'"),
            std::string::npos);
  EXPECT_NE(errorAfterEdit("color: green", "color: infrared").find("'lasers[0].color'"),
            std::string::npos);
  EXPECT_NE(errorAfterEdit("  - id: 1", "  - id: 0").find("repeats id 0"), std::string::npos);
  EXPECT_NE(errorAfterEdit("distortion: [0, 0, 0, 0, 0]", "distortion: [0, 0, 0, 0]")
                .find("'camera.distortion'"),
            std::string::npos);
  EXPECT_NE(errorAfterEdit("quaternion_xyzw: [0.56", "quaternion_xyzw: [0.96")
                .find("unit quaternion"),
            std::string::npos);
  EXPECT_NE(errorAfterEdit("distortion_model: plumb_bob", "distortion_model: fisheye")
                .find("plumb_bob"),
            std::string::npos);
}

TEST_F(CalibrationFile, SyntaxErrorsGiveTheLine) {
  const std::string e = errorAfterEdit("  width: 1920", "  width: [1920");
  EXPECT_NE(e.find("not valid YAML at line"), std::string::npos) << e;
}

TEST(CalibrationLoad, MissingFileSaysSo) {
  try {
    loadCalibration("/nonexistent/calibration.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace scanner
