// Every file under config/ is loaded by its loader here, and the shipped truth calibration is the
// one the simulator derives from the shipped rig.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include "scanner/core/calibration_target.h"
#include "scanner/core/geometry.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/navigation_model.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/trajectory.h"
#include "scanner/core/coded_decoding.h"
#include "scanner/core/coded_extraction.h"
#include "scanner/core/color_code.h"

namespace scanner {
namespace sim {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

TEST(ConfigFiles, EveryShippedYamlLoads) {
  int loaded = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(kConfig)) {
    if (entry.path().extension() != ".yaml") continue;
    const std::string path = entry.path().string();
    const YAML::Node root = loadYamlFile(path);
    SCOPED_TRACE(path);
    if (root["objects"]) {
      EXPECT_NO_THROW(loadScene(path));
    } else if (root["lasers"] && root["camera"]) {  // a calibration (it may name its projector)
      EXPECT_NO_THROW(loadCalibration(path));
    } else if (root["projector"]) {
      EXPECT_NO_THROW(loadRig(path));
    } else if (root["target_type"]) {
      EXPECT_NO_THROW(loadTarget(path));
    } else if (root["hues_deg"] || root["decoder"]) {
      EXPECT_NO_THROW(loadCodedLineExtractorOptions(path));
    } else if (root["segmentation"] || root["steger"]) {
      EXPECT_NO_THROW(loadLineExtractorOptions(path));
    } else if (root["type"] && (root["type"].as<std::string>() == "linear" ||
                                root["type"].as<std::string>() == "waypoints")) {
      EXPECT_NO_THROW(loadTrajectory(path));
    } else if (root["velocity_scale_error"] || root["heading_bias_deg"]) {
      EXPECT_NO_THROW(loadNavigationErrors(path));
    } else if (root["translation_m"] || root["rpy_deg"]) {  // a vehicle mount
      EXPECT_NO_THROW(loadMount(path));
    } else {
      ADD_FAILURE() << "a config file of no known kind: add its loader to this test";
    }
    ++loaded;
  }
  EXPECT_GE(loaded, 5);
}

// The shipped truth calibration of a rig is the one the simulator derives from it.
void expectTruthMatchesRig(const std::string& rig_file, const std::string& calibration_file) {
  SCOPED_TRACE(calibration_file);
  const RigConfig rig = loadRig(kConfig + "/" + rig_file);
  const Scene scene = loadScene(kConfig + "/scenes/tank_clear.yaml");
  const Calibration derived = trueCalibration(rig, scene.medium);
  const Calibration shipped = loadCalibration(kConfig + "/" + calibration_file);
  EXPECT_EQ(shipped.projector, derived.projector);
  EXPECT_EQ(shipped.camera.fx, derived.camera.fx);
  EXPECT_EQ(shipped.camera.cx, derived.camera.cx);
  ASSERT_TRUE(shipped.port && derived.port);
  EXPECT_EQ(shipped.port->n_water, derived.port->n_water);
  EXPECT_EQ(shipped.port->distance_m, derived.port->distance_m);
  ASSERT_EQ(shipped.lasers.size(), derived.lasers.size());
  for (size_t i = 0; i < shipped.lasers.size(); ++i) {
    EXPECT_EQ(shipped.lasers[i].id, derived.lasers[i].id);
    EXPECT_EQ(shipped.lasers[i].color, derived.lasers[i].color);
    EXPECT_LT((shipped.lasers[i].plane.normal - derived.lasers[i].plane.normal).norm(), 1e-15);
    EXPECT_NEAR(shipped.lasers[i].plane.d, derived.lasers[i].plane.d, 1e-15);
  }
  EXPECT_TRUE(shipped.rotor_T_camera.isApprox(derived.rotor_T_camera, 1e-15));
}

TEST(ConfigFiles, TruthCalibrationMatchesTheRig) {
  expectTruthMatchesRig("sim_rig.yaml", "calibration_sim_truth.yaml");
}

TEST(ConfigFiles, CodedTruthCalibrationMatchesTheCodedRig) {
  expectTruthMatchesRig("sim_rig_coded.yaml", "calibration_sim_truth_coded.yaml");
  // The calibration says which projector it is, and its sheets are the paper's pattern.
  const Calibration coded = loadCalibration(kConfig + "/calibration_sim_truth_coded.yaml");
  ASSERT_EQ(coded.projector, ProjectorKind::kCoded);
  const CodedProjector projector = codedProjectorOf(coded);
  EXPECT_EQ(projector.code.window, 3);
  EXPECT_EQ(projector.code.code, paperColorCode().code);
  EXPECT_EQ(projector.laser_ids.size(), 54u);
}

// The coded line extractor's hues for the simulator are the ones its camera gives the rig's colours
// where the pattern is aimed: 1 m out on the optical axis, the light's path projector - surface -
// camera 1 + 1.118 m of the coded scenes' fresh water.
TEST(ConfigFiles, CodedHuesAreTheSimulatedCamerasHues) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const Scene water = loadScene(kConfig + "/scenes/coded_white_block.yaml");
  const YAML::Node hues = loadYamlFile(kConfig + "/coded_decoder_sim.yaml")["hues_deg"];
  ASSERT_TRUE(hues && hues.IsMap());
  std::set<std::string> checked;
  for (const SimLaser& l : rig.lasers) {
    if (!checked.insert(l.laser.color).second) continue;
    ASSERT_TRUE(hues[l.laser.color]) << l.laser.color;
    const double at_aim = sensorHueDeg(laserSignalAfter(l, water.medium, 1.0 + std::hypot(0.5, 1.0)));
    EXPECT_NEAR(hues[l.laser.color].as<double>(), at_aim, 0.06) << l.laser.color;
  }
  EXPECT_EQ(checked.size(), hues.size());
}

TEST(Rig, ReferenceUnitGeometry) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig.yaml");
  // 12.5 mm over 5.86 um pixels.
  EXPECT_NEAR(rig.camera.fx, 12.5e-3 / 5.86e-6, 1e-9);
  ASSERT_EQ(rig.lasers.size(), 2u);
  for (const SimLaser& l : rig.lasers) {
    // On the 0.5 m bar beside the camera, and each sheet passes through its fan's apex.
    EXPECT_NEAR(l.origin_camera.norm(), 0.5, 1e-12);
    EXPECT_NEAR(l.laser.plane.signedDistance(l.origin_camera), 0.0, 1e-12);
    EXPECT_NEAR(l.laser.plane.normal.dot(l.central_direction), 0.0, 1e-12);
    EXPECT_NEAR(radToDeg(l.fan_angle_rad), 32.0, 1e-12);
    // The line it draws on a wall facing the camera runs at 45 degrees to the image's vertical:
    // the sheet meets the plane z = 2 along a line whose direction is n x z.
    const Vector3 line = l.laser.plane.normal.cross(Vector3::UnitZ()).normalized();
    EXPECT_NEAR(std::abs(radToDeg(std::atan2(line.x(), line.y()))), 45.0, 0.5);
  }
  // The two sheets cross: their lines are perpendicular on the wall.
  const Vector3 a = rig.lasers[0].laser.plane.normal.cross(Vector3::UnitZ()).normalized();
  const Vector3 b = rig.lasers[1].laser.plane.normal.cross(Vector3::UnitZ()).normalized();
  EXPECT_NEAR(a.dot(b), 0.0, 0.02);
  // The camera looks along the rotor's x, 15 degrees down.
  const Vector3 optical_axis = rig.rotor_T_camera.linear() * Vector3::UnitZ();
  EXPECT_NEAR(optical_axis.z(), -std::sin(degToRad(15.0)), 1e-12);
  EXPECT_NEAR(optical_axis.y(), 0.0, 1e-12);
  EXPECT_GT(optical_axis.x(), 0.9);
  // Image down (optical y) points mostly down the joint axis.
  EXPECT_LT((rig.rotor_T_camera.linear() * Vector3::UnitY()).z(), -0.9);
}

TEST(Rig, CodedProjectorSheetsFollowThePapersPattern) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const ColorCode code = paperColorCode();
  ASSERT_EQ(rig.lasers.size(), 54u);
  const Vector3 apex = rig.lasers[0].origin_camera;
  EXPECT_NEAR(apex.norm(), 0.5, 1e-12);  // at the end of the bar
  for (size_t i = 0; i < rig.lasers.size(); ++i) {
    const SimLaser& l = rig.lasers[i];
    EXPECT_EQ(l.laser.id, static_cast<int>(i));
    EXPECT_EQ(l.laser.color, code.colors[code.code[i]].name) << "sheet " << i;
    EXPECT_NEAR(l.laser.plane.signedDistance(apex), 0.0, 1e-12);
    EXPECT_NEAR(l.laser.plane.normal.dot(l.central_direction), 0.0, 1e-12);
    if (i > 0) {
      // Evenly fanned from -5.4 to 3.5 degrees: 8.9 / 53 degrees between neighbours.
      const double step = radToDeg(std::acos(std::min(
          1.0, l.central_direction.dot(rig.lasers[i - 1].central_direction))));
      EXPECT_NEAR(step, 8.9 / 53, 1e-9) << "sheet " << i;
    }
  }
  // The true calibration holds every sheet, with its colour.
  const Calibration truth =
      trueCalibration(rig, loadScene(kConfig + "/scenes/coded_white_block.yaml").medium);
  EXPECT_EQ(truth.lasers.size(), 54u);
  EXPECT_EQ(truth.lasers[10].color, rig.lasers[10].laser.color);
}

TEST(Rig, RejectsBadValuesByName) {
  const std::string text = readTextFile(kConfig + "/sim_rig.yaml", "rig");
  auto error = [&](const std::string& from, const std::string& to) -> std::string {
    std::string edited = text;
    const size_t at = edited.find(from);
    if (at == std::string::npos) return "edit does not apply: " + from;
    edited.replace(at, from.size(), to);
    try {
      parseRig(edited, "rig.yaml");
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error("bit_depth: 8", "bit_depth: 10").find("'sensor.bit_depth'"), std::string::npos);
  EXPECT_NE(error("bits: 12", "bits: 2").find("'encoder.bits'"), std::string::npos);
  EXPECT_NE(error("exposure_us: 400", "exposure_us: 400\n  exposure_ms: 1").find("exposure_ms"),
            std::string::npos);
  EXPECT_NE(error("      fan_angle_deg: 32", "      fan_angle_deg: 0")
                .find("'projector.lasers[0].fan_angle_deg'"),
            std::string::npos);
  EXPECT_NE(error("channel_response: [0.04", "channel_response: [1.04")
                .find("channel_response"),
            std::string::npos);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
