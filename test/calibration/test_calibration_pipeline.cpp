// The whole calibration in the simulator, run as a user runs it (scripts/calibrate_sim.sh: the
// render_calibration_views images, then calibrate_camera, calibrate_port, calibrate_lasers,
// calibrate_axis and calibration_merge), measured against the simulator's truth with the
// calibration issue's figures.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "scanner/core/calibration.h"
#include "scanner/core/line_extraction_config.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;

// The cross-line rig's whole calibration, run once for the tests that read it: its folder, or
// empty when calibrate_sim.sh failed (its log beside the folder says why).
const fs::path& crossLineRun() {
  static const fs::path run = [] {
    const fs::path out = fs::temp_directory_path() / "scanner_test_calibration_pipeline";
    fs::remove_all(out);
    const std::string command = "SCANNER_BIN='" + std::string(SCANNER_TOOLS_DIR) + "' bash '" +
                                std::string(SCANNER_SOURCE_DIR) + "/scripts/calibrate_sim.sh' '" +
                                out.string() + "' --no-scan > '" + out.string() + ".log' 2>&1";
    return std::system(command.c_str()) == 0 ? out : fs::path();
  }();
  return run;
}

TEST(CalibrationPipeline, EveryEstimateMeetsItsFigureAgainstTheTruth) {
  const fs::path out = crossLineRun();
  ASSERT_FALSE(out.empty()) << "see " << fs::temp_directory_path().string()
                            << "/scanner_test_calibration_pipeline.log";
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

// The same chain for the coded projector (SCANNER_RIG=config/sim_rig_coded.yaml): all 54 sheets
// from views of the L target with every sheet on, decoded against a design whose planes are off
// by half a degree and 5 mm (they only say which line is which sheet), to the same figures. The
// rig's camera, port and mount are the cross-line rig's, so the camera's and the fixture's views
// and calibrations are that run's (SCANNER_VIEWS_FROM; the script checks one view renders the
// same).
TEST(CalibrationPipeline, EveryCodedSheetMeetsTheLaserFigures) {
  const fs::path views = crossLineRun();
  ASSERT_FALSE(views.empty()) << "the cross-line rig's calibration failed (its test says why)";
  const fs::path out = fs::temp_directory_path() / "scanner_test_calibration_pipeline_coded";
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string config = std::string(SCANNER_SOURCE_DIR) + "/config/";
  Calibration design = loadCalibration(config + "calibration_sim_truth_coded.yaml");
  const Eigen::Matrix3d off = Eigen::AngleAxisd(0.5 * M_PI / 180, Vector3::UnitY()).matrix();
  for (Laser& l : design.lasers) {
    l.plane.normal = off * l.plane.normal;
    l.plane.d += 0.005;
  }
  std::ofstream((out / "design.yaml").string()) << calibrationToYaml(design);
  const std::string command =
      "SCANNER_BIN='" + std::string(SCANNER_TOOLS_DIR) + "' SCANNER_RIG='" + config +
      "sim_rig_coded.yaml' SCANNER_CODED_DESIGN='" + (out / "design.yaml").string() +
      "' SCANNER_VIEWS_FROM='" + views.string() + "' bash '" +
      std::string(SCANNER_SOURCE_DIR) + "/scripts/calibrate_sim.sh' '" + out.string() +
      "' --no-scan > '" + out.string() + ".log' 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "see " << out.string() << ".log";
  const Calibration truth = loadCalibration((out / "lasers" / "truth_calibration.yaml").string());
  const Calibration refractive = loadCalibration((out / "calibration_refractive.yaml").string());
  EXPECT_EQ(refractive.projector, ProjectorKind::kCoded);
  const CalibrationErrors e = calibrationErrors(refractive, truth);
  ASSERT_EQ(e.lasers.size(), 54u);
  double worst_normal = 0, worst_offset = 0;
  for (const auto& laser : e.lasers) {
    EXPECT_LT(laser.normal_deg, 0.05) << laser.id;
    EXPECT_LT(std::abs(laser.offset_mm), 0.5) << laser.id;
    worst_normal = std::max(worst_normal, laser.normal_deg);
    worst_offset = std::max(worst_offset, std::abs(laser.offset_mm));
  }
  std::printf("coded projector, 54 sheets: worst normal %.4f deg, worst offset %.4f mm "
              "(figures 0.05 deg, 0.5 mm)\n", worst_normal, worst_offset);
  EXPECT_LT(e.rotor_translation_mm, 1.0);
  EXPECT_LT(e.rotor_rotation_deg, 0.05);
  // The hues measured on the calibration images: a one-wavelength colour's is the simulated
  // camera's (config/coded_decoder_sim.yaml, HueAgainstRange); magenta's lies between its 1 m
  // and 2 m hues (254 and 237 degrees) at the calibration's 0.9 to 1.5 m, towards 1 m.
  const CodedLineExtractorOptions sim = loadCodedLineExtractorOptions(config + "coded_decoder_sim.yaml");
  const CodedLineExtractorOptions measured =
      loadCodedLineExtractorOptions((out / "coded_decoder.yaml").string());
  for (const char* colour : {"red", "yellow", "green", "cyan", "blue"}) {
    EXPECT_NEAR(measured.hues_deg.at(colour), sim.hues_deg.at(colour), 2.0) << colour;
  }
  EXPECT_GT(measured.hues_deg.at("magenta"), 240.0);
  EXPECT_LT(measured.hues_deg.at("magenta"), 256.0);
  std::printf("hues measured: magenta %.1f deg (254 at 1 m, 237 at 2 m)\n",
              measured.hues_deg.at("magenta"));
}

// Runs a shell command; its exit status and what it printed (both streams).
int run(const std::string& command, std::string* output) {
  const std::string path = (fs::temp_directory_path() / "scanner_tool_output.txt").string();
  const int status = std::system((command + " > '" + path + "' 2>&1").c_str());
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  *output = text.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Another rig's views are refused: here a folder whose first in-water view is not what this
// rig renders (the cross-line run's first in-air view in its place).
TEST(CalibrationPipeline, ViewsOfAnotherCameraAreNotReused) {
  const fs::path views = crossLineRun();
  ASSERT_FALSE(views.empty()) << "the cross-line rig's calibration failed (its test says why)";
  const fs::path other = fs::temp_directory_path() / "scanner_test_other_views";
  const fs::path out = fs::temp_directory_path() / "scanner_test_other_views_run";
  fs::remove_all(other);
  fs::remove_all(out);
  fs::create_directories(other / "water");
  fs::copy_file(views / "air" / "view_000.png", other / "water" / "view_000.png");
  std::string text;
  EXPECT_EQ(run("SCANNER_BIN='" + std::string(SCANNER_TOOLS_DIR) + "' SCANNER_VIEWS_FROM='" +
                    other.string() + "' bash '" + std::string(SCANNER_SOURCE_DIR) +
                    "/scripts/calibrate_sim.sh' '" + out.string() + "' --no-scan",
                &text),
            1);
  EXPECT_NE(text.find("renders the camera's views unlike the rig of " + other.string()),
            std::string::npos)
      << text;
  EXPECT_FALSE(fs::exists(out / "camera_air.yaml"));
}

TEST(CalibrationTools, BadInputGetsAClearErrorAndNoOutput) {
  const std::string bin = std::string(SCANNER_TOOLS_DIR) + "/";
  const std::string targets = std::string(SCANNER_SOURCE_DIR) + "/config/targets/";
  const std::string out = (fs::temp_directory_path() / "scanner_bad_camera.yaml").string();
  fs::remove(out);
  std::string text;
  // A glob that matches nothing.
  EXPECT_EQ(run(bin + "calibrate_camera --target " + targets + "sim_aprilgrid.yaml --images "
                "'/nonexistent/*.png' --output " + out, &text), 2);
  EXPECT_NE(text.find("no file matches /nonexistent/*.png"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out));
  // Corner CSVs without the image size.
  EXPECT_EQ(run(bin + "calibrate_camera --detections /tmp --output " + out, &text), 2);
  EXPECT_NE(text.find("needs --width and --height"), std::string::npos) << text;
  // A typo'd option.
  EXPECT_EQ(run(bin + "calibrate_axis --targt x", &text), 2);
  EXPECT_NE(text.find("unknown option --targt"), std::string::npos) << text;
  // A laser given without its id.
  EXPECT_EQ(run(bin + "calibrate_lasers --target " + targets + "sim_l_target.yaml --camera " +
                std::string(SCANNER_SOURCE_DIR) + "/config/calibration_sim_truth.yaml --laser "
                "'lasers/*.png' --output " + out, &text), 2);
  EXPECT_NE(text.find("--laser takes ID:GLOB"), std::string::npos) << text;
  // The coded projector's sheets need a coded calibration to decode them, and one lasers-off
  // image per pose.
  const std::string config = std::string(SCANNER_SOURCE_DIR) + "/config/";
  EXPECT_EQ(run(bin + "calibrate_lasers --target " + targets + "sim_l_target.yaml --camera " +
                config + "calibration_sim_truth.yaml --coded " + config +
                "calibration_sim_truth.yaml --images '" + config + "*.yaml' --output " + out, &text),
            2);
  EXPECT_NE(text.find("does not say `projector: coded`"), std::string::npos) << text;
  EXPECT_EQ(run(bin + "calibrate_lasers --target " + targets + "sim_l_target.yaml --camera " +
                config + "calibration_sim_truth.yaml --coded " + config +
                "calibration_sim_truth_coded.yaml --images '" + config + "*.yaml' --lasers-off '" +
                targets + "sim_l_target.yaml' --output " + out, &text),
            2);
  EXPECT_NE(text.find("give one lasers-off image per pose"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out));
  // A merge without the camera says which tool to run.
  const std::string lasers = (fs::temp_directory_path() / "scanner_lasers_only.yaml").string();
  std::ofstream(lasers) << "lasers:\n  - {id: 0, plane: [0, 0, 1, -1]}\n";
  EXPECT_EQ(run(bin + "calibration_merge " + lasers + " --output " + out, &text), 2);
  EXPECT_NE(text.find("run calibrate_camera"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace scanner
