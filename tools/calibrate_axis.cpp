// calibrate_axis: the camera-to-rotor transform and the encoder offset from images of a fixture
// (an apriltag_fixture, or any target) taken at many encoder readings over a revolution, through
// the calibrated camera. Writes a calibration part with rotor_T_camera and encoder_offset_rad.
//
//   rosrun scanner calibrate_axis --target fixture.yaml --camera camera.yaml [--port port.yaml]
//       --images GLOB --encoder encoder.csv [--fixture-in-base] [--offset-rad R]
//       [--camera-height-m H] --output axis.yaml [--report FILE]
//
// encoder.csv: a header `image,encoder_rad`, then one line per image (its file name, without
// the folder) with the encoder's reading at its exposure.
// --fixture-in-base: the fixture's frame is scanner_base (surveyed so); the encoder offset is then
// estimated. Without it the fixture's pose is estimated, and the offset is held at --offset-rad
// (default 0) with the camera at --camera-height-m (default 0) on the axis: the choices that make
// scanner_base's x and origin.
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/laser_calibration.h"
#include "scanner/core/target_detection.h"
#include "tool_support.h"

namespace {

const char* kUsage =
    "usage: calibrate_axis --target fixture.yaml --camera camera.yaml [--port port.yaml]\n"
    "         --images GLOB --encoder encoder.csv [--fixture-in-base] [--offset-rad R]\n"
    "         [--camera-height-m H] [--encoder-bits 12] --output axis.yaml [--report FILE]\n"
    "  --encoder-bits N   the encoder's resolution: each view may turn within its step\n";

std::string baseName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// image file name -> encoder reading. Throws ConfigError naming the line.
std::map<std::string, double> readEncoderCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw scanner::ConfigError(path + ": cannot read the encoder CSV");
  std::string line;
  std::getline(in, line);
  if (line.rfind("image,encoder_rad", 0) != 0) {
    throw scanner::ConfigError(path + ": line 1 must be the header `image,encoder_rad`");
  }
  std::map<std::string, double> readings;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    const size_t comma = line.find(',');
    char* end = nullptr;
    const double value =
        comma == std::string::npos ? 0.0 : std::strtod(line.c_str() + comma + 1, &end);
    if (comma == std::string::npos || end == line.c_str() + comma + 1) {
      throw scanner::ConfigError(path + ": line " + std::to_string(number) +
                                 " is not `image,encoder_rad`: " + line);
    }
    readings[baseName(line.substr(0, comma))] = value;
  }
  return readings;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv, kUsage, {"fixture-in-base"},
                       {"target", "camera", "port", "images", "encoder", "offset-rad",
                        "camera-height-m", "output", "report", "quad-decimate", "encoder-bits"});
  try {
    const CalibrationTarget target = loadTarget(args.get("target"));
    const CameraModel camera = tools::loadCameraModel(args.get("camera"), args.get("port", ""));
    const std::map<std::string, double> encoder = readEncoderCsv(args.get("encoder"));
    DetectorOptions detector_options;
    detector_options.quad_decimate = args.number("quad-decimate", 1.0);
    const TargetDetector detector(target, detector_options);
    std::vector<AxisView> views;
    std::vector<std::string> skipped;
    for (const std::string& file : tools::globFiles(args.get("images"))) {
      const auto reading = encoder.find(baseName(file));
      if (reading == encoder.end()) {
        skipped.push_back(file + " -- not in " + args.get("encoder"));
        continue;
      }
      const cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
      if (image.empty()) {
        skipped.push_back(file + " -- cannot read the image");
        continue;
      }
      AxisView view;
      view.detection = detector.detect(image, file);
      if (!view.detection.usable()) {
        skipped.push_back(file + " -- " + view.detection.rejection);
        continue;
      }
      view.encoder_rad = reading->second;
      views.push_back(view);
    }
    AxisCalibrationOptions options;
    if (args.has("fixture-in-base")) options.base_T_fixture = Rigid3::Identity();
    options.initial_encoder_offset_rad = args.number("offset-rad", 0.0);
    options.camera_height_m = args.number("camera-height-m", 0.0);
    if (args.has("encoder-bits")) {
      options.encoder_sigma_rad = 2 * kPi / std::pow(2.0, args.number("encoder-bits", 12)) /
                                  std::sqrt(12.0);
    }
    const AxisCalibrationResult result = calibrateAxis(camera, views, options);

    std::ostringstream report;
    report.precision(4);
    report << std::fixed << "calibrate_axis: " << views.size() + skipped.size() << " images\n";
    for (const std::string& s : skipped) report << "  REJECTED  " << s << "\n";
    report << viewReportTable(result.views);
    if (!result.usable) {
      report << "FAILED: " << result.error << "\n";
      std::fputs(report.str().c_str(), stderr);
      return 1;
    }
    const Vector3 t = result.rotor_T_camera.translation();
    const auto& s = result.stddev;
    report << "residual RMS " << result.rms_px << " px over " << result.corners_used
           << " corners in " << result.views_used << " views; the views' encoder errors "
           << result.encoder_error_rms_rad * 1e3 << " mrad RMS\n"
           << "  camera in scanner_rotor: [" << t.x() << ", " << t.y() << ", " << t.z()
           << "] m, +- [" << s[2] * 1e3 << ", " << s[3] * 1e3 << ", " << s[4] * 1e3 << "] mm\n"
           << "  tilt " << result.tilt_deg << " +- " << s[0] << " deg, roll " << result.roll_deg
           << " +- " << s[1] << " deg (yaw 0 by the frame convention)\n"
           << "  encoder offset " << result.encoder_offset_rad << " rad"
           << (options.base_T_fixture ? " +- " + std::to_string(degToRad(s[5])) + " rad"
                                      : " (held: the fixture's pose was estimated)")
           << "\n  solver: " << result.solver_report << "\n";
    CalibrationParts part;
    part.rotor_T_camera = result.rotor_T_camera;
    part.encoder_offset_rad = result.encoder_offset_rad;
    tools::writeTextFile(args.get("output"), calibrationPartsToYaml(part));
    report << "wrote " << args.get("output") << "\n";
    std::fputs(report.str().c_str(), stdout);
    if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_axis: %s\n", e.what());
    return 2;
  }
  return 0;
}
