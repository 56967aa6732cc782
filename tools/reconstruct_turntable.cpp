// reconstruct_turntable: a point cloud of an object on a turntable, from photos of a laser line on
// it taken by a fixed camera at known turntable angles. Each photo's line centres are triangulated
// with the laser's plane, kept inside a working volume above the turntable, turned into the
// turntable's frame by the photo's angle, and saved together as a binary PLY. Reports how well the
// photos agree where they overlap, with the angle sign given and reversed, whether the photos of
// the turntable's top agree with the sign, and the object's size.
//
//   rosrun scanner reconstruct_turntable --camera camera.yaml --lasers lasers.yaml [--laser-id 0]
//       --images GLOB --angles angles.csv --axis axis.yaml [--extractor line_extractor.yaml]
//       [--angle-sign 1|-1] --output cloud.ply [--report FILE] ...
#include <algorithm>
#include <cstdio>
#include <exception>
#include <limits>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/cloud_files.h"
#include "scanner/core/cloud_render.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/turntable.h"
#include "scanner/core/detection_drawing.h"
#include "tool_support.h"

namespace {

const char* kUsage =
    "usage: reconstruct_turntable --camera camera.yaml --lasers lasers.yaml [--laser-id 0]\n"
    "         --images GLOB --angles angles.csv --axis axis.yaml [--extractor FILE]\n"
    "         [--angle-sign 1|-1] [--axis-point on-top|as-given] --output cloud.ply\n"
    "         [--report FILE] [--max-radius-mm R] [--min-height-mm H0] [--max-height-mm H1]\n"
    "         [--image-step N] [--perturb] [--render PREFIX] [--overlays DIR]\n"
    "         [--overlay-step N]\n"
    "  --camera       camera_info YAML from calibrate_camera (or a calibration file)\n"
    "  --lasers       calibrate_lasers' output (or a calibration file): the laser's plane\n"
    "  --angles       CSV with columns image,angle_rad: each photo's turntable angle\n"
    "  --axis         axis_point_mm, axis_direction (camera frame) [, board rotation]\n"
    "  --extractor    line extractor options; default: the defaults in the laser's colour\n"
    "  --angle-sign   +1: the angle turns the turntable about axis_direction (right-handed);\n"
    "                 -1: the other way (default +1; the report checks it both ways)\n"
    "  --axis-point   on-top (default): the axis file's point moved along its camera ray onto\n"
    "                 the turntable top that the laser sees (a scale difference between the\n"
    "                 file's calibration and ours); as-given: the file's point\n"
    "  working volume, turntable frame (defaults 150, 3, 250 mm): points farther than R from\n"
    "                 the axis, less than H0 above the top or higher than H1 are dropped\n"
    "  --image-step   use every N-th photo (default 1)\n"
    "  --perturb      also measure the agreement with the axis moved by 1 mm and tilted 0.5 deg\n"
    "  --render       write PREFIX_side.png, PREFIX_front.png, PREFIX_top.png (by photo),\n"
    "                 PREFIX_height.png (side, by height), PREFIX_agreement.png (side, by the\n"
    "                 distance to the other photos' surface, 0 blue .. 1 mm yellow, grey: not\n"
    "                 measured), cross-sections PREFIX_slice_*mm.png at 25, 50 and 80 % of the\n"
    "                 height, and PREFIX_reversed_*.png: the same with the angle sign reversed\n"
    "  --overlays     write into DIR each photo with its line centres drawn (green: kept, red:\n"
    "                 outside the volume, blue: not triangulated) and cloud_<photo>.png, the\n"
    "                 whole cloud projected into it; every --overlay-step-th photo\n"
    "  PLY: x y z in metres in the turntable frame (z up the axis, origin at the top's centre),\n"
    "  intensity = the line's strength, laser_id, time = the photo's index in the sorted list.\n";


std::string agreementLine(const scanner::ViewAgreement& a) {
  char line[200];
  std::snprintf(line, sizeof(line),
                "median %.3f mm, RMS %.3f mm, p95 %.3f mm over %zu of %zu points", a.median_m * 1e3,
                a.rms_m * 1e3, a.p95_m * 1e3, a.evaluated, a.points);
  return line;
}

void writeImage(const std::string& path, const cv::Mat& image) {
  if (!cv::imwrite(path, image)) {
    throw scanner::ConfigError(path + ": cannot write the image; check that the folder exists");
  }
}

// The figure to report: point to local surface in the turntable's unrolled coordinates, with the
// profile's curvature, within 8 mm (the photos' lines lie 4 to 7 mm apart on this vase's body, so
// both neighbours are in reach); and the plain PCA plane within 5 mm for comparison.
scanner::ViewAgreementOptions surfaceAgreement() {
  scanner::ViewAgreementOptions o;
  o.radius_m = 0.008;
  o.unroll_about_axis = true;
  o.fit_profile_curvature = true;
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv, kUsage, {"perturb"},
                       {"camera", "lasers", "laser-id", "images", "angles", "axis", "extractor",
                        "angle-sign", "axis-point", "output", "report", "max-radius-mm",
                        "min-height-mm", "max-height-mm", "image-step", "render", "overlays",
                        "overlay-step"});
  try {
    prepareCloudOutput(args.get("output"), "the cloud");
    const CameraModel camera = tools::loadCameraModel(args.get("camera"), "");
    const CalibrationParts laser_part = loadCalibrationParts(args.get("lasers"));
    const int laser_id = args.integer("laser-id", 0, 0, 1 << 20);
    Calibration calibration;
    calibration.camera = camera.intrinsics();
    calibration.port = camera.port();
    calibration.lasers = laser_part.lasers;
    const Laser* laser = calibration.laser(laser_id);
    if (laser == nullptr) {
      throw ConfigError(args.get("lasers") + " has no laser with id " + std::to_string(laser_id) +
                        ": give calibrate_lasers' output and its --laser-id");
    }
    const double sign = args.number("angle-sign", 1.0);
    if (sign != 1.0 && sign != -1.0) args.fail("--angle-sign must be 1 or -1");
    const std::string axis_point = args.get("axis-point", "on-top");
    if (axis_point != "on-top" && axis_point != "as-given") {
      args.fail("--axis-point must be on-top or as-given");
    }
    const int image_step = args.integer("image-step", 1, 1, 100000);
    const int overlay_step = args.integer("overlay-step", 1, 1, 100000);
    const TurntableAxis given_axis = loadTurntableAxis(args.get("axis"));
    const std::vector<TurntableAngle> angles = loadTurntableAngles(args.get("angles"));
    TurntableVolume volume;
    volume.max_radius_m = args.number("max-radius-mm", 150.0) * 1e-3;
    const double min_height_m = args.number("min-height-mm", 3.0) * 1e-3;
    volume.max_height_m = args.number("max-height-mm", 250.0) * 1e-3;
    if (!(volume.max_radius_m > 0) || !(volume.max_height_m > min_height_m)) {
      args.fail("the working volume needs --max-radius-mm > 0 and --max-height-mm above "
                "--min-height-mm");
    }
    LineExtractorOptions line_options;
    if (args.has("extractor")) {
      line_options = loadLineExtractorOptions(args.get("extractor"));
    } else {
      line_options.segmentation.color = laserColorFromName(laser->color);
    }
    const LineExtractor extractor(line_options);
    TriangulationOptions triangulation;
    // The working volume does the real selection; these only drop absurd intersections.
    triangulation.min_range_m = 0.05;
    triangulation.max_range_m = 3.0;
    const Triangulator triangulator(calibration, triangulation);

    std::ostringstream report;
    report.precision(6);
    const Intrinsics& k = camera.intrinsics();
    report << "camera " << args.get("camera") << ": " << k.width << "x" << k.height << ", fx "
           << k.fx << " fy " << k.fy << " cx " << k.cx << " cy " << k.cy << ", k1 "
           << k.distortion[0] << " k2 " << k.distortion[1] << " p1 " << k.distortion[2] << " p2 "
           << k.distortion[3] << " k3 " << k.distortion[4] << (camera.port() ? ", with port" : "")
           << "\n";
    const Plane& plane = laser->plane;
    report << "laser " << laser_id << " plane [" << plane.normal.x() << ", " << plane.normal.y()
           << ", " << plane.normal.z() << ", " << plane.d << "] (n . X + d = 0, camera, m)\n";

    // --- triangulate every photo ------------------------------------------------------------
    const std::vector<std::string> files = tools::globFiles(args.get("images"));
    std::vector<TurntableView> views;
    std::vector<cv::Mat> overlay_photos(files.size());
    std::vector<cv::Mat> greys;
    for (size_t i = 0; i < files.size(); i += image_step) {
      cv::Mat image = cv::imread(files[i], cv::IMREAD_UNCHANGED);
      if (image.empty()) throw ConfigError(files[i] + ": cannot read the image");
      std::string encoding;
      try {
        encoding = fileImageEncoding(&image);
      } catch (const std::exception& e) {
        throw ConfigError(files[i] + " " + e.what());
      }
      if (image.cols != k.width || image.rows != k.height) {
        throw ConfigError(files[i] + " is " + std::to_string(image.cols) + "x" +
                          std::to_string(image.rows) + " but the camera is calibrated for " +
                          std::to_string(k.width) + "x" + std::to_string(k.height) +
                          ": give this camera's calibration");
      }
      TurntableView view = turntableViewFromImage(image, encoding, extractor,
                                                  triangulator, laser_id, static_cast<double>(i));
      view.source = files[i];
      view.angle_rad = turntableAngleOf(angles, files[i]);
      const cv::Mat picture = drawableImage(image, encoding);
      if (args.has("overlays") && views.size() % overlay_step == 0) {
        overlay_photos[views.size()] = picture;
      }
      cv::Mat grey;
      cv::cvtColor(picture, grey, cv::COLOR_BGR2GRAY);
      greys.push_back(grey);
      views.push_back(std::move(view));
    }

    // --- the axis: onto the top that the laser sees --------------------------------------------
    const std::optional<double> top_m = laserTopHeight(given_axis, views, volume.max_radius_m);
    report << "axis file: point [" << given_axis.point_m.transpose() * 1e3 << "] mm, direction ["
           << given_axis.direction.transpose() << "]\n";
    if (top_m) {
      report << "turntable top seen by the laser: " << *top_m * 1e3
             << " mm along the axis from the file's point\n";
    } else {
      report << "turntable top: not seen by the laser within 20 mm of the file's point\n";
    }
    TurntableAxis axis = given_axis;
    double top_after_m = top_m.value_or(0.0);
    if (axis_point == "on-top") {
      if (!top_m) {
        throw ConfigError("the laser does not see the turntable's top within 20 mm of the axis "
                          "file's point, so the point cannot be moved onto it: use --axis-point "
                          "as-given");
      }
      axis = axisOntoTop(given_axis, *top_m);
      top_after_m = 0.0;
      report << "axis point moved onto it along its camera ray by "
             << (axis.point_m - given_axis.point_m).norm() * 1e3 << " mm (scale "
             << axis.point_m.norm() / given_axis.point_m.norm() << "): ["
             << axis.point_m.transpose() * 1e3 << "] mm\n";
    }
    volume.min_height_m = top_after_m + min_height_m;
    report << "working volume: radius <= " << volume.max_radius_m * 1e3 << " mm, height "
           << volume.min_height_m * 1e3 << " .. " << volume.max_height_m * 1e3
           << " mm above the axis point (" << min_height_m * 1e3 << " mm above the top)\n";

    report << "photo                angle_deg  centres  points  in_volume\n";
    const Rigid3 t_T_c0 = turntableTCamera(axis, 0.0);  // radius and height do not turn
    std::vector<std::vector<bool>> kept(views.size());
    for (size_t v = 0; v < views.size(); ++v) {
      size_t inside = 0;
      for (const ScanPoint& p : views[v].points) {
        kept[v].push_back(volume.contains(t_T_c0 * Point3(p.x, p.y, p.z)));
        inside += kept[v].back();
      }
      const std::string& file = views[v].source;
      char line[200];
      std::snprintf(line, sizeof(line), "%-20s %9.2f  %7zu  %6zu  %9zu\n",
                    file.substr(file.find_last_of('/') + 1).c_str(), radToDeg(views[v].angle_rad),
                    views[v].centres.size(), views[v].points.size(), inside);
      report << line;
    }

    std::vector<int> view_of_point;
    const std::vector<ScanPoint> cloud =
        placeTurntableViews(axis, views, sign, volume, &view_of_point);
    saveCloud(args.get("output"), cloud);
    report << views.size() << " photos, " << cloud.size() << " points in the volume; wrote "
           << args.get("output") << "\n";

    // --- how well the photos agree ------------------------------------------------------------
    const ViewAgreementOptions surface = surfaceAgreement();
    const ViewAgreementOptions plane5;  // the plain PCA plane within 5 mm
    auto agreement = [&](const TurntableAxis& a, double s, const ViewAgreementOptions& o,
                         std::vector<float>* distances = nullptr,
                         const TurntableVolume* in = nullptr) {
      std::vector<int> v;
      const std::vector<ScanPoint> c = placeTurntableViews(a, views, s, in ? *in : volume, &v);
      return viewAgreement(c, v, o, distances);
    };
    std::vector<float> distances;
    const ViewAgreement right = agreement(axis, sign, surface, &distances);
    const ViewAgreement reversed = agreement(axis, -sign, surface);
    const std::string s_right = sign > 0 ? "+1" : "-1", s_reversed = sign > 0 ? "-1" : "+1";
    report << "agreement of each photo's points with the surface of the other photos' points\n"
              "  (unrolled about the axis, local surface within 8 mm):\n";
    report << "  angle sign " << s_right << ": " << agreementLine(right) << "\n";
    report << "  angle sign " << s_reversed << ": " << agreementLine(reversed) << " (reversed)\n";
    report << "  (the plain PCA plane within 5 mm, camera-frame distances:)\n";
    report << "  angle sign " << s_right << ": " << agreementLine(agreement(axis, sign, plane5))
           << "\n";
    report << "  angle sign " << s_reversed << ": "
           << agreementLine(agreement(axis, -sign, plane5)) << " (reversed)\n";
    if (top_m) {
      // The other choice of axis point, with the same volume above the top.
      const bool given = axis_point == "on-top";
      const TurntableAxis other = given ? given_axis : axisOntoTop(given_axis, *top_m);
      TurntableVolume other_volume = volume;
      other_volume.min_height_m = (given ? *top_m : 0.0) + min_height_m;
      report << "  with the axis point " << (given ? "as given" : "on the top") << ", sign "
             << s_right << ": "
             << agreementLine(agreement(other, sign, surface, nullptr, &other_volume)) << "\n";
    }
    if (reversed.rms_m < right.rms_m) {
      report << "  WARNING: the reversed angle sign agrees better: check --angle-sign\n";
    }

    // The sign once more, from the photos alone: the turntable's top mapped from each photo onto
    // the next.
    std::vector<double> ncc_right, ncc_reversed;
    for (size_t v = 0; v + 1 < views.size(); v += 6) {
      for (double s : {sign, -sign}) {
        const TextureAgreement t =
            topTextureAgreement(camera, axis, top_after_m, greys[v], views[v].angle_rad,
                                greys[v + 1], views[v + 1].angle_rad, s, 0.08, 0.15);
        (s == sign ? ncc_right : ncc_reversed).push_back(t.ncc);
      }
    }
    auto median = [](std::vector<double> x) {
      if (x.empty()) return 0.0;
      std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
      return x[x.size() / 2];
    };
    report.precision(3);
    report << "the turntable's top (80 to 150 mm from the axis) mapped from a photo onto the "
              "next one, grey-level correlation over "
           << ncc_right.size() << " pairs: median " << median(ncc_right) << " with sign "
           << s_right << ", " << median(ncc_reversed) << " with sign " << s_reversed << "\n";
    if (median(ncc_reversed) > median(ncc_right)) {
      report << "  WARNING: the photos agree better with the reversed sign: check --angle-sign\n";
    }
    report.precision(6);

    if (args.has("perturb")) {
      report << "  axis perturbed (1 mm shifts, 0.5 degree tilts across the axis), sign "
             << s_right << ":\n";
      const Vector3 x = axis.camera_R_turntable.col(0), y = axis.camera_R_turntable.col(1);
      const struct {
        const char* name;
        Vector3 shift, tilt;
      } cases[] = {
          {"point +1 mm along x", 1e-3 * x, Vector3::Zero()},
          {"point -1 mm along x", -1e-3 * x, Vector3::Zero()},
          {"point +1 mm along y", 1e-3 * y, Vector3::Zero()},
          {"point -1 mm along y", -1e-3 * y, Vector3::Zero()},
          {"tilt +0.5 deg about x", Vector3::Zero(), degToRad(0.5) * x},
          {"tilt -0.5 deg about x", Vector3::Zero(), degToRad(-0.5) * x},
          {"tilt +0.5 deg about y", Vector3::Zero(), degToRad(0.5) * y},
          {"tilt -0.5 deg about y", Vector3::Zero(), degToRad(-0.5) * y},
      };
      for (const auto& c : cases) {
        char line[300];
        std::snprintf(
            line, sizeof(line), "    %-22s %s\n", c.name,
            agreementLine(agreement(perturbedAxis(axis, c.shift, c.tilt), sign, surface)).c_str());
        report << line;
      }
    }
    const TurntableObjectSize size = turntableObjectSize(cloud);
    char line[300];
    std::snprintf(line, sizeof(line),
                  "object: %.1f mm high above the top; widest %.1f mm across the axis (handles "
                  "in, at %.1f mm height); body %.1f mm across (at %.1f mm height)\n",
                  (size.height_m - top_after_m) * 1e3, size.max_width_m * 1e3,
                  (size.max_width_at_m - top_after_m) * 1e3, size.body_width_m * 1e3,
                  (size.body_width_at_m - top_after_m) * 1e3);
    report << line;

    // --- pictures -------------------------------------------------------------------------------
    std::vector<cv::Vec3b> by_view;
    for (int v : view_of_point) {
      by_view.push_back(hueColour(0.85 * v / std::max<size_t>(1, views.size() - 1)));
    }
    if (args.has("render")) {
      const std::string prefix = args.get("render");
      std::vector<cv::Vec3b> by_height, by_distance;
      for (size_t i = 0; i < cloud.size(); ++i) {
        by_height.push_back(rampColour((cloud[i].z - top_after_m) / std::max(size.height_m, 1e-3)));
        by_distance.push_back(std::isnan(distances[i]) ? cv::Vec3b(200, 200, 200)
                                                       : rampColour(distances[i] / 1e-3));
      }
      OrthoViewOptions side;  // looking along +y: x to the right, z up
      side.px_per_m = 4000;   // 0.25 mm a pixel
      OrthoViewOptions front = side;  // looking along -x: y to the right
      front.right = Vector3::UnitY();
      OrthoViewOptions top = side;  // looking down the axis: x right, y up
      top.up = Vector3::UnitY();
      writeImage(prefix + "_side.png", renderOrthographic(cloud, by_view, side));
      writeImage(prefix + "_front.png", renderOrthographic(cloud, by_view, front));
      writeImage(prefix + "_top.png", renderOrthographic(cloud, by_view, top));
      writeImage(prefix + "_height.png", renderOrthographic(cloud, by_height, side));
      writeImage(prefix + "_agreement.png", renderOrthographic(cloud, by_distance, side));
      // Cross-sections, 4 mm thick, seen from above: a wrong axis or sign shows as double walls.
      // The reversed sign's too, to compare.
      std::vector<int> reversed_views;
      const std::vector<ScanPoint> reversed_cloud =
          placeTurntableViews(axis, views, -sign, volume, &reversed_views);
      for (const bool wrong : {false, true}) {
        const std::vector<ScanPoint>& c = wrong ? reversed_cloud : cloud;
        const std::vector<int>& vp = wrong ? reversed_views : view_of_point;
        for (const double fraction : {0.25, 0.5, 0.8}) {
          const double h = top_after_m + fraction * (size.height_m - top_after_m);
          std::vector<ScanPoint> slice;
          std::vector<cv::Vec3b> colours;
          for (size_t i = 0; i < c.size(); ++i) {
            if (std::abs(c[i].z - h) > 0.002) continue;
            slice.push_back(c[i]);
            colours.push_back(hueColour(0.85 * vp[i] / std::max<size_t>(1, views.size() - 1)));
          }
          char name[64];
          std::snprintf(name, sizeof(name), "_%sslice_%03.0fmm.png", wrong ? "reversed_" : "",
                        (h - top_after_m) * 1e3);
          writeImage(prefix + name, renderOrthographic(slice, colours, top));
        }
        if (wrong) {
          std::vector<cv::Vec3b> colours;
          for (int v : vp) colours.push_back(hueColour(0.85 * v / std::max<size_t>(1, views.size() - 1)));
          writeImage(prefix + "_reversed_side.png", renderOrthographic(c, colours, side));
        }
      }
      report << "wrote " << prefix << "_{side,front,top,height,agreement,reversed_side}.png and "
             << "the cross-sections " << prefix << "_[reversed_]slice_*mm.png\n";
    }
    if (args.has("overlays")) {
      const std::string dir = args.get("overlays");
      for (size_t v = 0; v < views.size(); ++v) {
        if (overlay_photos[v].empty()) continue;
        const std::string name = views[v].source.substr(views[v].source.find_last_of('/') + 1);
        cv::Mat lines = overlay_photos[v].clone();
        for (const Pixel& c : views[v].centres) {
          cv::circle(lines, cv::Point(std::lround(c.x()), std::lround(c.y())), 1,
                     cv::Scalar(255, 80, 0), cv::FILLED);
        }
        for (size_t j = 0; j < views[v].pixels.size(); ++j) {
          const Pixel& c = views[v].pixels[j];
          cv::circle(lines, cv::Point(std::lround(c.x()), std::lround(c.y())), 1,
                     kept[v][j] ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 0, 255), cv::FILLED);
        }
        writeImage(dir + "/" + name, lines);
        // The whole cloud seen from this photo's pose, the nearest point winning each pixel.
        cv::Mat seen = overlay_photos[v].clone();
        cv::Mat_<float> depth(seen.size(), std::numeric_limits<float>::infinity());
        const Rigid3 c_T_t = turntableTCamera(axis, sign * views[v].angle_rad).inverse();
        for (size_t i = 0; i < cloud.size(); ++i) {
          const Point3 p = c_T_t * Point3(cloud[i].x, cloud[i].y, cloud[i].z);
          const std::optional<Pixel> px = camera.project(p);
          if (!px || !camera.inImage(*px)) continue;
          const int u = static_cast<int>(std::lround(px->x()));
          const int r = static_cast<int>(std::lround(px->y()));
          for (int y = std::max(0, r - 1); y <= std::min(seen.rows - 1, r + 1); ++y) {
            for (int x = std::max(0, u - 1); x <= std::min(seen.cols - 1, u + 1); ++x) {
              if (p.z() >= depth(y, x)) continue;
              depth(y, x) = static_cast<float>(p.z());
              seen.at<cv::Vec3b>(y, x) = by_view[i];
            }
          }
        }
        writeImage(dir + "/cloud_" + name, seen);
      }
      report << "wrote the overlays into " << dir << "\n";
    }
    std::fputs(report.str().c_str(), stdout);
    if (args.has("report")) tools::writeTextFile(args.get("report"), report.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reconstruct_turntable: %s\n", e.what());
    return 2;
  }
  return 0;
}
