// calibrate_camera: camera intrinsics and distortion from images of a target (or from corner
// detections exported by other tools), written as the camera_info YAML that ROS
// camera_calibration writes and camera_info_manager reads; prints a report of every view.
//
//   rosrun scanner calibrate_camera --target T.yaml (--images GLOB | --detections DIR)
//       --output camera.yaml [--width W --height H] [--radial 2|3] [--no-tangential]
//       [--camera-name NAME] [--compare-opencv] [--report FILE] [--quad-decimate F]
//       [--outlier-sigmas S]
//
// Images in water calibrate the seed's in-water pinhole; for the refractive model calibrate in
// air and then run calibrate_port on in-water views.
#include <cstdio>
#include <exception>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/camera_calibration.h"
#include "scanner/core/target_detection.h"
#include "tool_support.h"

namespace {

const char* kUsage =
    "usage: calibrate_camera --target T.yaml (--images GLOB | --detections DIR) --output "
    "camera.yaml\n"
    "         [--width W --height H] [--radial 2|3] [--no-tangential] [--camera-name NAME]\n"
    "         [--compare-opencv] [--report FILE] [--quad-decimate F] [--outlier-sigmas S]\n"
    "  --images GLOB      images of the target (quote the pattern)\n"
    "  --detections DIR   corner CSVs (ts,tag_rows,tag_cols,...,tag_id,corner_idx), one per "
    "image;\n"
    "                     needs --width and --height\n"
    "  --radial N         radial coefficients estimated: 2 (k1 k2, default) or 3 (and k3)\n"
    "  --compare-opencv   also run OpenCV's calibrateCamera on the same detections\n"
    "  --outlier-sigmas S corners beyond S robust sigmas are outliers (5; 1e9: keep all)\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv, kUsage, {"no-tangential", "compare-opencv"},
                       {"target", "images", "detections", "output", "width", "height", "radial",
                        "camera-name", "report", "quad-decimate", "outlier-sigmas"});
  try {
    if (args.has("images") == args.has("detections")) {
      args.fail("give either --images or --detections");
    }
    const std::string output = args.get("output");
    std::vector<TargetDetection> views;
    int width = args.integer("width", 0, 0, 100000);
    int height = args.integer("height", 0, 0, 100000);
    if (args.has("images")) {
      const CalibrationTarget target = loadTarget(args.get("target"));
      DetectorOptions options;
      options.quad_decimate = args.number("quad-decimate", 1.0);
      const TargetDetector detector(target, options);
      for (const std::string& file : tools::globFiles(args.get("images"))) {
        const cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
        if (image.empty()) {
          TargetDetection missing;
          missing.source = file;
          missing.rejection = "cannot read the image (not an image file, or damaged)";
          views.push_back(missing);
          continue;
        }
        if (width == 0) {
          width = image.cols;
          height = image.rows;
        }
        views.push_back(detector.detect(image, file));
      }
    } else {
      if (width <= 0 || height <= 0) {
        args.fail("--detections needs --width and --height: the CSVs do not give the image size");
      }
      if (args.has("target")) loadTarget(args.get("target"));  // checked, though the CSV has it
      views = readCornerCsvDirectory(args.get("detections"));
    }
    CameraCalibrationOptions options;
    options.radial_coefficients = args.integer("radial", 2, 2, 3);
    options.fix_tangential = args.has("no-tangential");
    options.outlier_sigmas = args.number("outlier-sigmas", options.outlier_sigmas);
    const CameraCalibrationResult result = calibrateCamera(views, width, height, options);

    std::ostringstream report;
    report << "calibrate_camera: " << views.size() << " views, " << width << "x" << height
           << "\n"
           << cameraCalibrationReport(result);
    if (!result.usable) {
      std::fputs(report.str().c_str(), stderr);
      if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
      return 1;
    }
    const Intrinsics& k = result.intrinsics;
    if (args.has("compare-opencv")) {
      // The same corners of the same views, OpenCV's own solver and distortion terms.
      const OpenCvCalibration cv = openCvCalibration(views, result, width, height, options);
      const Intrinsics& c = cv.intrinsics;
      report.precision(4);
      report << std::fixed << "OpenCV calibrateCamera on the same corners (no outlier removal): "
             << "RMS " << cv.rms_px << " px\n  fx " << c.fx << "  fy " << c.fy << "  cx " << c.cx
             << "  cy " << c.cy << "\n";
      report.precision(6);
      report << "  k1 " << c.distortion[0] << "  k2 " << c.distortion[1] << "  p1 "
             << c.distortion[2] << "  p2 " << c.distortion[3] << "  k3 " << c.distortion[4]
             << "\n";
    }
    tools::writeTextFile(output, cameraInfoYaml(k, args.get("camera-name", "camera")));
    report << "wrote " << output << "\n";
    std::fputs(report.str().c_str(), stdout);
    if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_camera: %s\n", e.what());
    return 2;
  }
  return 0;
}
