// calibrate_lasers: each laser's sheet from images of its line on a target of known geometry (the
// L target in one image, or a flat board in several poses), through the calibrated camera. Writes
// `lasers: [{id, plane: [nx, ny, nz, d]}]` in camera_optical, metres, n . X + d = 0, and reports
// each plane's fit RMS and, for two lasers imaged at the same board poses, how far they disagree.
//
//   rosrun scanner calibrate_lasers --target T.yaml --camera camera.yaml [--port port.yaml]
//       (--images GLOB [--laser-id N] | --laser ID:GLOB ...) [--color red|green|blue]
//       [--extractor line_extractor.yaml] --output lasers.yaml [--report FILE]
#include <cstdio>
#include <exception>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/laser_calibration.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/target_detection.h"
#include "tool_support.h"

namespace {

const char* kUsage =
    "usage: calibrate_lasers --target T.yaml --camera camera.yaml [--port port.yaml]\n"
    "         (--images GLOB [--laser-id N] | --laser ID:GLOB ...) [--color red|green|blue]\n"
    "         [--extractor line_extractor.yaml] [--margin-mm MM] --output lasers.yaml\n"
    "         [--report FILE]\n"
    "  Each image shows the target and one laser's line. --laser may be repeated, one per\n"
    "  laser; images of two lasers taken at the same board poses (the k-th of each) also\n"
    "  measure how far the two lasers disagree on the board.\n";

std::string encodingOf(const cv::Mat& image) {
  switch (image.type()) {
    case CV_8UC1: return "mono8";
    case CV_8UC3: return "bgr8";
    case CV_16UC1: return "mono16";
    case CV_16UC3: return "bgr16";
    default:
      throw std::invalid_argument("unsupported image type (8- or 16-bit grey or colour only)");
  }
}

struct LaserInput {
  int id = 0;
  std::string pattern;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv, kUsage, {},
                       {"target", "camera", "port", "images", "laser-id", "laser", "color",
                        "extractor", "margin-mm", "output", "report", "quad-decimate", "name"});
  try {
    const CalibrationTarget target = loadTarget(args.get("target"));
    const CameraModel camera = tools::loadCameraModel(args.get("camera"), args.get("port", ""));
    std::vector<LaserInput> inputs;
    if (args.has("images")) {
      inputs.push_back({static_cast<int>(args.number("laser-id", 0)), args.get("images")});
    }
    for (const std::string& spec : args.all("laser")) {
      const size_t colon = spec.find(':');
      const std::string id = colon == std::string::npos ? "" : spec.substr(0, colon);
      if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
        args.fail("--laser takes ID:GLOB with a laser id >= 0, e.g. --laser '0:a_*.png'; got " +
                  spec);
      }
      inputs.push_back({std::stoi(id), spec.substr(colon + 1)});
    }
    if (inputs.empty()) args.fail("give --images GLOB or --laser ID:GLOB");
    LineExtractorOptions line_options;
    if (args.has("extractor")) line_options = loadLineExtractorOptions(args.get("extractor"));
    const std::string color = args.get("color", laserColorName(line_options.segmentation.color));
    line_options.segmentation.color = laserColorFromName(color);
    const LineExtractor extractor(line_options);
    DetectorOptions detector_options;
    detector_options.quad_decimate = args.number("quad-decimate", 1.0);
    const TargetDetector detector(target, detector_options);
    const double margin_m = args.number("margin-mm", 0.0) * 1e-3;

    std::ostringstream report;
    report.precision(4);
    report << std::fixed;
    CalibrationParts part;
    std::vector<std::vector<LaserViewPoints>> all_views;
    bool failed = false;
    for (const LaserInput& input : inputs) {
      std::vector<LaserViewPoints> views;
      report << "laser " << input.id << " (" << color << "):\n";
      for (const std::string& file : tools::globFiles(input.pattern)) {
        LaserViewPoints view;
        view.source = file;
        const cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
        double pose_rms = 0.0;
        std::optional<Rigid3> pose;
        if (image.empty()) {
          view.rejection = "cannot read the image";
        } else {
          const TargetDetection detection = detector.detect(image, file);
          if (!detection.usable()) {
            view.rejection = "target: " + detection.rejection;
          } else if (!(pose = estimateTargetPose(camera, detection, &pose_rms))) {
            view.rejection = "no target pose from its " + std::to_string(detection.size()) +
                             " corners";
          } else if (pose_rms > 2.0) {
            view.rejection = "target pose misses its corners by " + std::to_string(pose_rms) +
                             " px RMS: is this the camera's calibration?";
          }
          if (view.rejection.empty()) {
            std::vector<Pixel> centres;
            for (const LinePolyline& line : extractor.extract(image, encodingOf(image)).lines) {
              for (const LinePoint& p : line.points) centres.emplace_back(p.u, p.v);
            }
            const std::string source = view.source;
            view = laserPointsOnTarget(camera, target, *pose, centres, margin_m);
            view.source = source;
          }
        }
        report << "  " << (view.rejection.empty() ? "used    " : "REJECTED") << "  " << file;
        if (view.rejection.empty()) {
          report << ": " << view.points.size() << " of " << view.centres
                 << " line centres on the target, pose RMS " << pose_rms << " px\n";
        } else {
          report << " -- " << view.rejection << "\n";
        }
        views.push_back(view);
      }
      const LaserPlaneResult fit = fitLaserPlane(views);
      if (!fit.usable) {
        report << "  FAILED: " << fit.error << "\n";
        failed = true;
        all_views.push_back(views);
        continue;
      }
      const Plane& p = fit.plane;
      report.precision(6);
      report << "  plane [" << p.normal.x() << ", " << p.normal.y() << ", " << p.normal.z()
             << ", " << p.d << "] (n . X + d = 0, camera_optical, m)\n";
      report.precision(4);
      report << "  fit RMS " << fit.rms_m * 1e3 << " mm, max " << fit.max_abs_m * 1e3
             << " mm, " << fit.inliers << " of " << fit.points << " points from "
             << fit.views_used << " views; normal +- " << fit.stddev[0] << " deg, d +- "
             << fit.stddev[1] * 1e3 << " mm\n";
      Laser laser;
      laser.id = input.id;
      laser.name = args.get("name", "laser_" + std::to_string(input.id));
      if (inputs.size() > 1) laser.name = "laser_" + std::to_string(input.id);
      laser.color = color;
      laser.wavelength_nm = color == "red" ? 650 : color == "blue" ? 450 : 525;
      laser.plane = p;
      part.lasers.push_back(laser);
      all_views.push_back(views);
    }
    // Two lasers on the same board poses: each triangulated with its own plane, against the
    // board.
    if (part.lasers.size() >= 2 && all_views.size() >= 2) {
      const size_t n = std::min(all_views[0].size(), all_views[1].size());
      double sum = 0.0, worst = 0.0;
      int pairs = 0;
      for (size_t k = 0; k < n; ++k) {
        const LaserViewPoints& a = all_views[0][k];
        const LaserViewPoints& b = all_views[1][k];
        if (!a.rejection.empty() || !b.rejection.empty()) continue;
        if ((a.camera_T_target.translation() - b.camera_T_target.translation()).norm() > 0.002) {
          continue;  // not the same pose
        }
        const Rigid3 board = a.camera_T_target * target.boards[0].target_T_board;
        const Plane surface = Plane::throughPoint(board.linear().col(2), board.translation());
        std::vector<Pixel> pa, pb;
        for (size_t i = 0; i < a.pixels.size(); ++i) {
          if (a.boards[i] == 0) pa.push_back(a.pixels[i]);
        }
        for (size_t i = 0; i < b.pixels.size(); ++i) {
          if (b.boards[i] == 0) pb.push_back(b.pixels[i]);
        }
        const LaserAgreement agreement = laserAgreement(camera, surface, part.lasers[0].plane, pa,
                                                        part.lasers[1].plane, pb);
        if (agreement.points_a == 0 || agreement.points_b == 0) continue;
        sum += std::abs(agreement.disagreement_m());
        worst = std::max(worst, std::abs(agreement.disagreement_m()));
        ++pairs;
      }
      if (pairs > 0) {
        report << "lasers " << part.lasers[0].id << " and " << part.lasers[1].id
               << " on the same board poses (" << pairs << "): they disagree by "
               << sum / pairs * 1e3 << " mm on average, at most " << worst * 1e3 << " mm\n";
      } else {
        report << "lasers " << part.lasers[0].id << " and " << part.lasers[1].id
               << ": no board pose imaged with both, so their agreement is not measured\n";
      }
    }
    if (failed) {
      std::fputs(report.str().c_str(), stderr);
      if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
      return 1;
    }
    tools::writeTextFile(args.get("output"), calibrationPartsToYaml(part));
    report << "wrote " << args.get("output") << "\n";
    std::fputs(report.str().c_str(), stdout);
    if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_lasers: %s\n", e.what());
    return 2;
  }
  return 0;
}
