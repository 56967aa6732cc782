// calibrate_port: the flat port's normal and distance from in-water images of a target, with the
// camera's in-air intrinsics fixed, so that the pipeline can use the exact refractive model instead
// of the in-water pinhole. Writes a calibration part with the `port` key (calibration_merge).
//
//   rosrun scanner calibrate_port --target T.yaml --camera camera_air.yaml --images GLOB
//       --thickness-mm 12 [--n-port 1.49] [--n-water 1.333] [--n-air 1.0]
//       [--distance-mm 10] --output port.yaml [--report FILE]
#include <cstdio>
#include <exception>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/camera_calibration.h"
#include "scanner/core/target_detection.h"
#include "tool_support.h"

namespace {

const char* kUsage =
    "usage: calibrate_port --target T.yaml --camera camera_air.yaml --images GLOB\n"
    "         --thickness-mm MM [--n-port 1.49] [--n-water 1.333] [--n-air 1.0]\n"
    "         [--distance-mm 10 (a first guess)] --output port.yaml [--report FILE]\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv, kUsage, {},
                       {"target", "camera", "images", "thickness-mm", "n-port", "n-water",
                        "n-air", "distance-mm", "output", "report", "quad-decimate"});
  try {
    const CalibrationTarget target = loadTarget(args.get("target"));
    const CalibrationParts camera = loadCalibrationParts(args.get("camera"));
    if (!camera.camera) args.fail(args.get("camera") + " has no camera intrinsics");
    if (camera.port) {
      args.fail(args.get("camera") + " already has a port: give the in-air intrinsics alone");
    }
    FlatPort initial;
    initial.thickness_m = args.number("thickness-mm", -1) * 1e-3;
    if (!args.has("thickness-mm") || initial.thickness_m < 0 || initial.thickness_m > 0.2) {
      args.fail("--thickness-mm: the port's thickness in mm (0 to 200) is required");
    }
    initial.n_port = args.number("n-port", 1.49);
    initial.n_water = args.number("n-water", 1.333);
    initial.n_air = args.number("n-air", 1.0);
    initial.distance_m = args.number("distance-mm", 10.0) * 1e-3;
    DetectorOptions detector_options;
    detector_options.quad_decimate = args.number("quad-decimate", 1.0);
    const TargetDetector detector(target, detector_options);
    std::vector<TargetDetection> views;
    for (const std::string& file : tools::globFiles(args.get("images"))) {
      const cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
      TargetDetection view;
      if (image.empty()) {
        view.source = file;
        view.rejection = "cannot read the image";
      } else {
        view = detector.detect(image, file);
      }
      views.push_back(view);
    }
    const PortCalibrationResult result = calibratePort(*camera.camera, initial, views);
    std::ostringstream report;
    report.precision(4);
    report << std::fixed << "calibrate_port: " << views.size() << " in-water views\n"
           << viewReportTable(result.views);
    if (!result.usable) {
      report << "FAILED: " << result.error << "\n";
      std::fputs(report.str().c_str(), stderr);
      return 1;
    }
    const FlatPort& p = result.port;
    report << "ray RMS " << result.rms_px << " px over " << result.corners_used << " corners\n"
           << "  normal [" << p.normal.x() << ", " << p.normal.y() << ", " << p.normal.z()
           << "], " << result.normal_tilt_deg << " deg from the optical axis, +- "
           << result.stddev[0] << " deg\n"
           << "  distance " << p.distance_m * 1e3 << " +- " << result.stddev[2] * 1e3 << " mm\n"
           << "  solver: " << result.solver_report << "\n";
    CalibrationParts part;
    part.has_port = true;
    part.port = p;
    tools::writeTextFile(args.get("output"), calibrationPartsToYaml(part));
    report << "wrote " << args.get("output") << "\n";
    std::fputs(report.str().c_str(), stdout);
    if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_port: %s\n", e.what());
    return 2;
  }
  return 0;
}
