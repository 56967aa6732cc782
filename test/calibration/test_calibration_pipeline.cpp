// The whole calibration in the simulator, run as a user runs it (scripts/calibrate_sim.sh: the
// render_calibration_views images, then calibrate_camera, calibrate_port, calibrate_lasers,
// calibrate_axis and calibration_merge), measured against the simulator's truth with the
// calibration issue's figures.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "scanner/core/calibration.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

TEST(CalibrationPipeline, EveryEstimateMeetsItsFigureAgainstTheTruth) {
  const fs::path out = fs::temp_directory_path() / "scanner_test_calibration_pipeline";
  fs::remove_all(out);
  const std::string command = "SCANNER_BIN='" + std::string(SCANNER_TOOLS_DIR) + "' bash '" +
                              std::string(SCANNER_SOURCE_DIR) + "/scripts/calibrate_sim.sh' '" +
                              out.string() + "' --no-scan > '" + out.string() + ".log' 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "see " << out.string() << ".log";
  const Calibration truth = loadCalibration((out / "lasers" / "truth_calibration.yaml").string());
  const Calibration refractive = loadCalibration((out / "calibration_refractive.yaml").string());
  const CalibrationErrors e = calibrationErrors(refractive, truth);
  std::cout << calibrationErrorsTable(e);
  // The figures: focal lengths within 0.1 %, principal point within 1 px, laser normals
  // within 0.05 degrees and offsets within 0.5 mm, camera-to-rotor within 1 mm and 0.05 degrees.
  EXPECT_LT(std::abs(e.fx_percent), 0.1);
  EXPECT_LT(std::abs(e.fy_percent), 0.1);
  EXPECT_LT(std::abs(e.cx_px), 1.0);
  EXPECT_LT(std::abs(e.cy_px), 1.0);
  ASSERT_TRUE(e.port_compared);
  EXPECT_LT(e.port_normal_deg, 0.05);
  EXPECT_LT(std::abs(e.port_distance_mm), 1.0);
  ASSERT_EQ(e.lasers.size(), 2u);
  for (const auto& laser : e.lasers) {
    EXPECT_LT(laser.normal_deg, 0.05) << laser.id;
    EXPECT_LT(std::abs(laser.offset_mm), 0.5) << laser.id;
  }
  EXPECT_LT(e.rotor_translation_mm, 1.0);
  EXPECT_LT(e.rotor_rotation_deg, 0.05);
  EXPECT_LT(std::abs(e.encoder_offset_deg), 0.05);
  // The seed's in-water pinhole runs through the same tools to a usable file.
  const Calibration pinhole = loadCalibration((out / "calibration_pinhole.yaml").string());
  EXPECT_FALSE(pinhole.port.has_value());
  EXPECT_GT(pinhole.camera.fx, truth.camera.fx * 1.25);  // the view narrows by about n_water
}

}  // namespace
}  // namespace scanner
