// The calibration tools' part files and their merge into the one calibration file.
#include <cmath>

#include <gtest/gtest.h>

#include "scanner/core/calibration.h"
#include "scanner/core/camera_calibration.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

std::string configPath(const std::string& name) {
  return std::string(SCANNER_SOURCE_DIR) + "/config/" + name;
}

TEST(CalibrationParts, MergingThePartsOfATrueCalibrationGivesItBack) {
  const Calibration truth = loadCalibration(configPath("calibration_sim_truth.yaml"));
  CalibrationParts camera, port, lasers, axis;
  camera = parseCalibrationParts(cameraInfoYaml(truth.camera, "cam"), "camera.yaml");
  port.has_port = true;
  port.port = truth.port;
  lasers.lasers = truth.lasers;
  axis.rotor_T_camera = truth.rotor_T_camera;
  axis.encoder_offset_rad = truth.encoder_offset_rad;
  std::vector<CalibrationParts> parts;
  for (const CalibrationParts& p : {camera, port, lasers, axis}) {
    // Through text, as the tools write and read them.
    parts.push_back(parseCalibrationParts(calibrationPartsToYaml(p), "part"));
  }
  const Calibration merged = mergeCalibrationParts(parts, {"a", "b", "c", "d"});
  EXPECT_EQ(calibrationToYaml(merged), calibrationToYaml(truth));
}

TEST(CalibrationParts, TheShortLaserFormAndOverrides) {
  const CalibrationParts first = parseCalibrationParts(
      "lasers:\n  - {id: 1, plane: [0, 0.6, 0.8, -1.5]}\n  - {id: 0, color: red, plane: [1, 0, 0, "
      "0.2]}\n",
      "lasers.yaml");
  ASSERT_EQ(first.lasers.size(), 2u);
  EXPECT_EQ(first.lasers[0].name, "laser_1");
  EXPECT_EQ(first.lasers[0].color, "green");
  EXPECT_DOUBLE_EQ(first.lasers[0].wavelength_nm, 525);
  EXPECT_DOUBLE_EQ(first.lasers[1].wavelength_nm, 650);
  EXPECT_DOUBLE_EQ(first.lasers[0].plane.d, -1.5);
  const CalibrationParts second =
      parseCalibrationParts("lasers:\n  - {id: 1, plane: [0, 0, 1, -2]}\n", "newer.yaml");
  const Calibration truth = loadCalibration(configPath("calibration_sim_truth.yaml"));
  CalibrationParts rest;
  rest.camera = truth.camera;
  rest.rotor_T_camera = truth.rotor_T_camera;
  rest.encoder_offset_rad = 0.1;
  const Calibration merged = mergeCalibrationParts({rest, first, second}, {"r", "f", "s"});
  ASSERT_EQ(merged.lasers.size(), 2u);
  EXPECT_EQ(merged.lasers[0].id, 0);
  EXPECT_DOUBLE_EQ(merged.lasers[1].plane.d, -2.0);
  EXPECT_FALSE(merged.port.has_value());
}

// calibrate_lasers --coded writes `projector: coded` with the sheets; the merge carries it on.
TEST(CalibrationParts, TheCodedProjectorSurvivesTheMerge) {
  const Calibration coded = loadCalibration(configPath("calibration_sim_truth_coded.yaml"));
  CalibrationParts sheets;
  sheets.projector = ProjectorKind::kCoded;
  sheets.lasers = coded.lasers;
  const CalibrationParts read = parseCalibrationParts(calibrationPartsToYaml(sheets), "l.yaml");
  ASSERT_TRUE(read.projector.has_value());
  EXPECT_EQ(*read.projector, ProjectorKind::kCoded);
  ASSERT_EQ(read.lasers.size(), 54u);
  EXPECT_EQ(read.lasers[5].color, coded.lasers[5].color);
  CalibrationParts rest;
  rest.camera = coded.camera;
  rest.rotor_T_camera = coded.rotor_T_camera;
  rest.encoder_offset_rad = 0.0;
  EXPECT_EQ(mergeCalibrationParts({rest, read}, {"r", "l"}).projector, ProjectorKind::kCoded);
  EXPECT_EQ(mergeCalibrationParts({rest, sheets}, {"r", "l"}).lasers.size(), 54u);
  // Without the key the merge is a cross-line calibration, and the sheets are no longer decoded.
  sheets.projector.reset();
  EXPECT_EQ(mergeCalibrationParts({rest, sheets}, {"r", "l"}).projector, ProjectorKind::kCrossLine);
}

TEST(CalibrationParts, BadPartsAndMissingSectionsSayWhat) {
  try {
    parseCalibrationParts("lasers:\n  - {id: 0, plane: [0, 0, 2, -1]}\n", "l.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unit length"), std::string::npos) << e.what();
  }
  try {
    parseCalibrationParts("laserz: []\n", "typo.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("laserz"), std::string::npos) << e.what();
  }
  const CalibrationParts lasers =
      parseCalibrationParts("lasers:\n  - {id: 0, plane: [0, 0, 1, -1]}\n", "l.yaml");
  try {
    mergeCalibrationParts({lasers}, {"l.yaml"});
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("calibrate_camera"), std::string::npos) << e.what();
  }
}

TEST(CalibrationErrors, MeasureKnownPerturbations) {
  const Calibration truth = loadCalibration(configPath("calibration_sim_truth.yaml"));
  Calibration e = truth;
  e.camera.fx *= 1.001;
  e.camera.cy += 0.5;
  e.lasers[0].plane.normal = -e.lasers[0].plane.normal;  // the same plane
  e.lasers[0].plane.d = -e.lasers[0].plane.d;
  e.lasers[1].plane.d += 0.0004;
  e.rotor_T_camera.linear() =
      e.rotor_T_camera.linear() * Eigen::AngleAxisd(0.05 * M_PI / 180, Vector3::UnitY());
  e.rotor_T_camera.translation().x() += 0.0007;
  e.encoder_offset_rad = -0.001;
  const CalibrationErrors errors = calibrationErrors(e, truth);
  EXPECT_NEAR(errors.fx_percent, 0.1, 1e-9);
  EXPECT_NEAR(errors.cy_px, 0.5, 1e-12);
  ASSERT_EQ(errors.lasers.size(), 2u);
  EXPECT_NEAR(errors.lasers[0].normal_deg, 0.0, 1e-6);
  EXPECT_NEAR(errors.lasers[0].offset_mm, 0.0, 1e-9);
  EXPECT_NEAR(errors.lasers[1].offset_mm, 0.4, 1e-9);
  EXPECT_NEAR(errors.rotor_rotation_deg, 0.05, 1e-9);
  EXPECT_NEAR(errors.rotor_translation_mm, 0.7, 1e-9);
  EXPECT_NEAR(errors.encoder_offset_deg, -0.001 * 180 / M_PI, 1e-9);
  EXPECT_NE(calibrationErrorsTable(errors).find("laser 1"), std::string::npos);
}

}  // namespace
}  // namespace scanner
