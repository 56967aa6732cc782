// calibrate_lasers: each laser's sheet from images of its line on a target of known geometry (the
// L target in one image, or a flat board in several poses), through the calibrated camera. Writes
// `lasers: [{id, plane: [nx, ny, nz, d]}]` in camera_optical, metres, n . X + d = 0, and reports
// each plane's fit RMS and, for two lasers imaged at the same board poses, how far they disagree.
// With --coded, every image shows all the sheets of a coded projector at once: each line's sheet
// is decoded from its colours as the line extractor does, and every sheet's plane is fitted.
//
//   rosrun scanner calibrate_lasers --target T.yaml --camera camera.yaml [--port port.yaml]
//       (--images GLOB [--laser-id N] | --laser ID:GLOB ...) [--color red|green|blue]
//       [--extractor line_extractor.yaml] --output lasers.yaml [--report FILE]
//   rosrun scanner calibrate_lasers --target T.yaml --camera camera.yaml [--port port.yaml]
//       --coded NOMINAL.yaml --images GLOB [--coded-config FILE] [--hues-out FILE]
//       --output lasers.yaml
// Either way --lasers-off GLOB gives an image of each pose with the lasers off (the k-th for the
// k-th image of each laser), subtracted before the lines are extracted: the target's print and
// the ambient light go, the laser light stays.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <iomanip>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/calibration.h"
#include "scanner/core/coded_decoding.h"
#include "scanner/core/coded_extraction.h"
#include "scanner/core/laser_calibration.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/target_detection.h"
#include "scanner/core/detection_drawing.h"
#include "tool_support.h"

namespace {

const char* kUsage =
    "usage: calibrate_lasers --target T.yaml --camera camera.yaml [--port port.yaml]\n"
    "         (--images GLOB [--laser-id N] | --laser ID:GLOB ...) [--color red|green|blue]\n"
    "         [--extractor line_extractor.yaml] [--margin-mm MM] --output lasers.yaml\n"
    "         [--report FILE]\n"
    "  Each image shows the target and one laser's line. --laser may be repeated, one per\n"
    "  laser; images of two lasers taken at the same board poses (the k-th of each) also\n"
    "  measure how far the two lasers disagree on the board.\n"
    "  --lasers-off GLOB: the same poses with the lasers off, one per pose in the same order,\n"
    "  subtracted before the lines are extracted.\n"
    "   or: calibrate_lasers --target T.yaml --camera camera.yaml [--port port.yaml]\n"
    "         --coded NOMINAL.yaml --images GLOB [--coded-config FILE] [--margin-mm MM]\n"
    "         [--max-deviation-deg D] [--hues-out FILE] --output lasers.yaml [--report FILE]\n"
    "  A coded projector: each image shows the target with every sheet on. NOMINAL.yaml is a\n"
    "  calibration with `projector: coded` (the projector's design, or an earlier calibration):\n"
    "  its sheets' ids, colours and planes say which line is which sheet; the fit replaces the\n"
    "  planes, and a sheet whose fit lies more than D degrees (default 3) from its nominal\n"
    "  is refused. --coded-config gives the decoder's options (the hues of the colours);\n"
    "  --hues-out writes them with each colour's hue as measured in these images.\n";

struct LaserInput {
  int id = 0;
  std::string pattern;
};

// One image of the target: its pose, or why there is none.
struct TargetView {
  cv::Mat image;
  std::string encoding;
  std::optional<scanner::Rigid3> pose;
  double pose_rms = 0.0;
  std::string rejection;
};

// `off`: the same pose with the lasers off, or empty. The target is found in the lasers-off
// image when there is one (the laser lines cross its tags' edges), and the lines are extracted
// from view.image, which has `off` subtracted.
TargetView viewTarget(const std::string& file, const std::string& off,
                      const scanner::TargetDetector& detector,
                      const scanner::CameraModel& camera) {
  using namespace scanner;
  TargetView view;
  view.image = cv::imread(file, cv::IMREAD_UNCHANGED);
  if (view.image.empty()) {
    view.rejection = "cannot read the image";
    return view;
  }
  cv::Mat dark;
  if (!off.empty()) {
    dark = cv::imread(off, cv::IMREAD_UNCHANGED);
    if (dark.empty()) {
      view.rejection = "cannot read its lasers-off image " + off;
      return view;
    }
    if (dark.size() != view.image.size() || dark.type() != view.image.type()) {
      view.rejection = "its lasers-off image " + off + " differs in size or type";
      return view;
    }
  }
  const TargetDetection detection =
      dark.empty() ? detector.detect(view.image, file) : detector.detect(dark, off);
  if (!dark.empty()) cv::subtract(view.image, dark, view.image);  // saturates at 0
  try {
    view.encoding = fileImageEncoding(&view.image);
  } catch (const std::exception& e) {
    view.rejection = std::string("the image ") + e.what();
    return view;
  }
  if (!detection.usable()) {
    view.rejection = "target: " + detection.rejection;
  } else if (!(view.pose = estimateTargetPose(camera, detection, &view.pose_rms))) {
    view.rejection = "no target pose from its " + std::to_string(detection.size()) + " corners";
  } else if (view.pose_rms > 2.0) {
    view.rejection = "target pose misses its corners by " + std::to_string(view.pose_rms) +
                     " px RMS: is this the camera's calibration?";
  }
  return view;
}

void reportView(std::ostream& report, const std::string& file,
                const scanner::LaserViewPoints& view, double pose_rms) {
  report << "  " << (view.rejection.empty() ? "used    " : "REJECTED") << "  " << file;
  if (view.rejection.empty()) {
    report << ": " << view.points.size() << " of " << view.centres
           << " line centres on the target, pose RMS " << pose_rms << " px\n";
  } else {
    report << " -- " << view.rejection << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv, kUsage, {},
                       {"target", "camera", "port", "images", "laser-id", "laser", "color",
                        "extractor", "margin-mm", "output", "report", "quad-decimate", "name",
                        "coded", "coded-config", "lasers-off", "max-deviation-deg", "hues-out"});
  try {
    const CalibrationTarget target = loadTarget(args.get("target"));
    const CameraModel camera = tools::loadCameraModel(args.get("camera"), args.get("port", ""));
    const bool coded = args.has("coded");
    std::vector<LaserInput> inputs;
    if (args.has("images")) {
      inputs.push_back({args.integer("laser-id", 0, 0, 1 << 20), args.get("images")});
    }
    for (const std::string& spec : args.all("laser")) {
      if (coded) args.fail("--coded takes --images GLOB (every sheet in each image), not --laser");
      const size_t colon = spec.find(':');
      const std::string id = colon == std::string::npos ? "" : spec.substr(0, colon);
      if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
        args.fail("--laser takes ID:GLOB with a laser id >= 0, e.g. --laser '0:a_*.png'; got " +
                  spec);
      }
      inputs.push_back({std::stoi(id), spec.substr(colon + 1)});
    }
    if (inputs.empty()) args.fail("give --images GLOB or --laser ID:GLOB");
    if (coded && (args.has("laser-id") || args.has("color") || args.has("extractor"))) {
      args.fail("--coded reads the sheets' ids and colours from " + args.get("coded") +
                "; --laser-id, --color and --extractor are for one-line images");
    }
    if (!coded && (args.has("coded-config") || args.has("hues-out"))) {
      args.fail("--coded-config and --hues-out go with --coded");
    }
    LineExtractorOptions line_options;
    if (args.has("extractor")) line_options = loadLineExtractorOptions(args.get("extractor"));
    const std::string color = args.get("color", laserColorName(line_options.segmentation.color));
    line_options.segmentation.color = laserColorFromName(color);
    const LineExtractor extractor(line_options);
    // The coded projector: its sheets (ids, colours, the order they lie in across the image) from
    // the nominal calibration, decoded as the line extractor node decodes them.
    std::optional<Calibration> nominal;
    std::unique_ptr<CodedLineExtractor> coded_extractor;
    if (coded) {
      nominal = loadCalibration(args.get("coded"));
      if (nominal->projector != ProjectorKind::kCoded) {
        args.fail(args.get("coded") + " does not say `projector: coded`: give the calibration "
                  "(or design) of the coded projector whose sheets the images show");
      }
      coded_extractor = std::make_unique<CodedLineExtractor>(
          codedProjectorOf(*nominal), args.has("coded-config")
                                          ? loadCodedLineExtractorOptions(args.get("coded-config"))
                                          : CodedLineExtractorOptions());
    }
    DetectorOptions detector_options;
    detector_options.quad_decimate = args.number("quad-decimate", 1.0);
    const TargetDetector detector(target, detector_options);
    const double margin_m = args.number("margin-mm", 0.0) * 1e-3;
    const double max_deviation_deg = args.number("max-deviation-deg", 3.0);
    if (!coded && args.has("max-deviation-deg")) args.fail("--max-deviation-deg goes with --coded");
    const std::vector<std::string> off_files =
        args.has("lasers-off") ? tools::globFiles(args.get("lasers-off")) : std::vector<std::string>();
    // The images of one laser (or of the coded sheets), each with its lasers-off image or "".
    auto withOff = [&](const std::string& pattern) {
      std::vector<std::pair<std::string, std::string>> files;
      const std::vector<std::string> on = tools::globFiles(pattern);
      if (!off_files.empty() && off_files.size() != on.size()) {
        args.fail("--lasers-off gives " + std::to_string(off_files.size()) + " images and '" +
                  pattern + "' " + std::to_string(on.size()) +
                  ": give one lasers-off image per pose, in the same order");
      }
      for (size_t k = 0; k < on.size(); ++k) {
        files.emplace_back(on[k], off_files.empty() ? std::string() : off_files[k]);
      }
      return files;
    };

    std::ostringstream report;
    report.precision(4);
    report << std::fixed;
    // Each laser's views, and its name and colour, in the order they are reported.
    struct LaserViews {
      Laser laser;
      std::vector<LaserViewPoints> views;
    };
    std::vector<LaserViews> lasers;
    std::map<int, std::string> color_of;                     // coded: each sheet's colour
    std::map<std::string, std::vector<double>> hue_samples;  // coded: the decoded centres' hues
    if (!coded) {
      for (const LaserInput& input : inputs) {
        LaserViews l;
        l.laser.id = input.id;
        l.laser.name = args.get("name", "laser_" + std::to_string(input.id));
        if (inputs.size() > 1) l.laser.name = "laser_" + std::to_string(input.id);
        l.laser.color = color;
        l.laser.wavelength_nm = color == "red" ? 650 : color == "blue" ? 450 : 525;
        report << "laser " << input.id << " (" << color << "):\n";
        for (const auto& [file, off] : withOff(input.pattern)) {
          const TargetView t = viewTarget(file, off, detector, camera);
          LaserViewPoints view;
          view.rejection = t.rejection;
          if (t.rejection.empty()) {
            std::vector<Pixel> centres;
            for (const LinePolyline& line : extractor.extract(t.image, t.encoding).lines) {
              for (const LinePoint& p : line.points) centres.emplace_back(p.u, p.v);
            }
            view = laserPointsOnTarget(camera, target, *t.pose, centres, margin_m);
          }
          view.source = file;
          reportView(report, file, view, t.pose_rms);
          l.views.push_back(view);
        }
        lasers.push_back(l);
      }
    } else {
      for (const Laser& laser : nominal->lasers) {
        lasers.push_back({laser, {}});
        color_of[laser.id] = laser.color;
      }
      report << "coded projector, " << lasers.size() << " sheets (" << args.get("coded")
             << "):\n";
      for (const auto& [file, off] : withOff(inputs[0].pattern)) {
        const TargetView t = viewTarget(file, off, detector, camera);
        std::map<int, std::vector<Pixel>> centres;  // by sheet
        size_t undecoded = 0;
        if (t.rejection.empty()) {
          const LineDetections d = coded_extractor->extract(t.image, t.encoding);
          const cv::Mat rgb = colorImageRgb(t.image, t.encoding);
          for (size_t i = 0; i < d.lines.size(); ++i) {
            if (d.line_laser_ids[i] < 0) {
              undecoded += d.lines[i].points.size();
              continue;
            }
            std::vector<double>& hues = hue_samples[color_of[d.line_laser_ids[i]]];
            for (const LinePoint& p : d.lines[i].points) {
              centres[d.line_laser_ids[i]].emplace_back(p.u, p.v);
              const cv::Vec3f c = rgb.at<cv::Vec3f>(
                  std::clamp(static_cast<int>(std::lround(p.v)), 0, rgb.rows - 1),
                  std::clamp(static_cast<int>(std::lround(p.u)), 0, rgb.cols - 1));
              if (c[0] + c[1] + c[2] > 0) hues.push_back(sensorHueDeg(Rgb(c[0], c[1], c[2])));
            }
          }
        }
        size_t on_target = 0, sheets = 0;
        for (LaserViews& l : lasers) {
          LaserViewPoints view;
          view.rejection = t.rejection;
          if (t.rejection.empty()) {
            view = laserPointsOnTarget(camera, target, *t.pose, centres[l.laser.id], margin_m);
            on_target += view.points.size();
            sheets += view.points.empty() ? 0 : 1;
          }
          view.source = file;
          l.views.push_back(view);
        }
        report << "  " << (t.rejection.empty() ? "used    " : "REJECTED") << "  " << file;
        if (t.rejection.empty()) {
          report << ": " << sheets << " sheets, " << on_target
                 << " decoded centres on the target (" << undecoded
                 << " centres of undecoded lines), pose RMS " << t.pose_rms << " px\n";
        } else {
          report << " -- " << t.rejection << "\n";
        }
      }
    }

    CalibrationParts part;
    if (coded) part.projector = ProjectorKind::kCoded;
    std::vector<std::vector<LaserViewPoints>> all_views;
    std::vector<std::string> failures;
    double worst_rms = 0.0;
    for (const LaserViews& l : lasers) {
      const LaserPlaneResult fit = fitLaserPlane(l.views);
      if (coded) report << "sheet " << l.laser.id << " (" << l.laser.color << "):";
      if (!fit.usable) {
        report << (coded ? " " : "  ") << "FAILED: " << fit.error << "\n";
        failures.push_back(std::to_string(l.laser.id));
        all_views.push_back(l.views);
        continue;
      }
      const Plane& p = fit.plane;
      report.precision(6);
      report << (coded ? " " : "  ") << "plane [" << p.normal.x() << ", " << p.normal.y()
             << ", " << p.normal.z() << ", " << p.d << "] (n . X + d = 0, camera_optical, m)"
             << (coded ? "; " : "\n  ");
      report.precision(4);
      report << "fit RMS " << fit.rms_m * 1e3 << " mm, max " << fit.max_abs_m * 1e3
             << " mm, " << fit.inliers << " of " << fit.points << " points from "
             << fit.views_used << " views; normal +- " << fit.stddev[0] << " deg, d +- "
             << fit.stddev[1] * 1e3 << " mm";
      if (coded) {
        const double cos_angle = std::clamp(l.laser.plane.normal.dot(p.normal), -1.0, 1.0);
        const double deviation_deg = radToDeg(std::acos(cos_angle));
        report << "; " << deviation_deg << " deg from the nominal\n";
        if (deviation_deg > max_deviation_deg) {
          report << "  REJECTED: more than --max-deviation-deg " << max_deviation_deg
                 << " from its nominal plane: its lines were probably decoded as another "
                    "sheet's (check --coded-config's hues against the images), or the nominal "
                    "is that far off (raise --max-deviation-deg)\n";
          failures.push_back(std::to_string(l.laser.id));
          all_views.push_back(l.views);
          continue;
        }
      } else {
        report << "\n";
      }
      worst_rms = std::max(worst_rms, fit.rms_m);
      Laser laser = l.laser;
      laser.plane = p;
      part.lasers.push_back(laser);
      all_views.push_back(l.views);
    }
    if (coded && failures.empty()) {
      report << "all " << part.lasers.size() << " sheets fitted; the worst fit RMS is "
             << worst_rms * 1e3 << " mm\n";
    }
    const bool failed = !failures.empty();
    if (coded && failed) {
      std::string list;
      for (const std::string& f : failures) list += (list.empty() ? "" : ", ") + f;
      report << "FAILED: no plane for sheet(s) " << list
             << ": add poses where their lines cross the target (the target nearer or further, "
                "or tilted), or check --coded-config's hues against the images\n";
    }
    // Two lasers on the same board poses: each triangulated with its own plane, against the
    // board.
    if (!coded && part.lasers.size() >= 2 && all_views.size() >= 2) {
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
    if (coded) {
      // Each colour's hue in these images (the median of its decoded centres', circular about
      // the hue the decoder expected): the decoder's settings for the range calibrated at.
      CodedLineExtractorOptions measured = coded_extractor->options();
      const CodedProjector& projector = coded_extractor->projector();
      report << "hues of the decoded centres (degrees; the decoder expected):";
      for (size_t c = 0; c < projector.code.colors.size(); ++c) {
        const std::string& name = projector.code.colors[c].name;
        const auto expected_it = measured.hues_deg.find(name);
        const double expected =
            expected_it != measured.hues_deg.end() ? expected_it->second : projector.code.colors[c].hue_deg;
        std::vector<double> offsets;
        for (double h : hue_samples[name]) {
          offsets.push_back(std::remainder(h - expected, 360.0));
        }
        if (offsets.empty()) continue;
        std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 2, offsets.end());
        double hue = std::fmod(expected + offsets[offsets.size() / 2] + 360.0, 360.0);
        measured.hues_deg[name] = hue;
        report << " " << name << " " << std::setprecision(1) << hue << " (" << expected << ")";
      }
      report << std::setprecision(4) << "\n";
      if (args.has("hues-out")) {
        std::ostringstream comment;
        comment << "The coded decoder's options, with the hue of each colour measured by\n"
                << "calibrate_lasers from the decoded centres of " << args.get("images") << "\n"
                << "(the median of each colour's); the rest as in "
                << args.get("coded-config", "the defaults") << ".";
        tools::writeTextFile(args.get("hues-out"),
                             codedLineExtractorOptionsToYaml(measured, comment.str()));
        report << "wrote " << args.get("hues-out") << "\n";
      }
    }
    std::fputs(report.str().c_str(), stdout);
    if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_lasers: %s\n", e.what());
    return 2;
  }
  return 0;
}
