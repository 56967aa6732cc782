// A scan against a reference cloud of the same scene (core/cloud_comparison.h): per point the
// signed distance to the reference's local surface, a map of them (PLY with a `distance` property
// and a diverging colour), and the statistics a surveyor quotes, overall and by range.
//   rosrun scanner compare_to_reference --cloud SCAN.ply --reference REF.ply [--reference ...]
//          [--reference-pose POSE.yaml ...] [--pose POSE.yaml] [--align icp|none]
//          [--output MAP.ply] [--picture MAP.png [--view-right x --view-up z]] [--range M]
//          [--max-gap-m M] [--max-distance-m M] [--json] [--report FILE]
// Each reference is a PLY; its pose (the mount file's format, core/vehicle_mount.h) places it in
// the frame the comparison is made in, its origin being where the reference was seen from; the
// scan's own --pose places the scan there (default: the scan is in that frame already).
// A mobile scan's trajectory beside the cloud (SCAN.trajectory.csv) gives each point's range from
// where its base stood; otherwise the range is from the scan's origin. Exit status 0: compared;
// 2: bad options or input.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/cloud_comparison.h"
#include "scanner/core/cloud_render.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/vehicle_mount.h"
#include "tool_args.h"

namespace {

const char* const kUsage =
    "usage: compare_to_reference --cloud SCAN.ply --reference REF.ply [--reference REF2.ply ...]\n"
    "                            [--reference-pose POSE.yaml ...] [--pose POSE.yaml]\n"
    "                            [--align none|icp]\n"
    "                            [--output MAP.ply] [--range M] [--json] [--report FILE]\n"
    "  --cloud FILE            the scan (PLY)\n"
    "  --reference FILE        a reference cloud of the same scene (PLY); several merge\n"
    "  --reference-pose FILE   each reference's pose in the comparison's frame, in order (a\n"
    "                          mount file: translation_m, rpy_deg); its origin is where it was\n"
    "                          seen from, which signs the distances (default: identity)\n"
    "  --pose FILE             the scan's pose in the comparison's frame (a mount file;\n"
    "                          default: identity: the scan is in that frame already)\n"
    "  --align none|icp        first move the scan onto the reference by Generalized-ICP (icp,\n"
    "                          the default), reported as a pose; none: compare as it stands\n"
    "  --output FILE           the distance map: the scored points with a float `distance`\n"
    "                          (m) and a colour, blue below, red above, clipped at --range\n"
    "  --range M               the colour map's clip (0.01 m)\n"
    "  --picture FILE.png      the distance map as a picture: the points seen along\n"
    "                          -(right x up), unscored ones grey, 2000 px wide\n"
    "  --view-right x|y|z      the picture's right (x), --view-up x|y|z its up (z)\n"
    "  --max-gap-m M           a point whose foot on the reference's surface is farther than\n"
    "                          this from the nearest reference point is not scored (no\n"
    "                          reference there; 0.02)\n"
    "  --max-distance-m M      nor a point farther than this from every reference point (0.2)\n"
    "  --json                  the figures as JSON on stdout\n"
    "  --report FILE           the figures as text in FILE too\n";

std::vector<scanner::ScanPoint> loadCloud(const std::string& path, const char* what) {
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error(std::string("no ") + what + " file '" + path + "'");
  }
  return scanner::loadPly(path);
}

// The diverging colour of a distance, RGB: blue (-range) through white (0) to red (+range).
std::array<unsigned char, 3> distanceColour(float distance, double range) {
  const double u = std::max(-1.0, std::min(1.0, distance / range));
  const auto fade = static_cast<unsigned char>(255.0 * (1.0 - std::abs(u)));
  return {u > 0 ? static_cast<unsigned char>(255) : fade, fade,
          u < 0 ? static_cast<unsigned char>(255) : fade};
}

scanner::Vector3 axisNamed(const scanner::tools::ToolArgs& args, const std::string& key,
                           const std::string& fallback) {
  const std::string name = args.get(key, fallback);
  if (name == "x") return scanner::Vector3::UnitX();
  if (name == "y") return scanner::Vector3::UnitY();
  if (name == "z") return scanner::Vector3::UnitZ();
  args.fail("--" + key + " takes x, y or z, not " + name);
}

// The map as a picture a person looks at (core/cloud_render.h): 2000 px across its width.
void writePicture(const scanner::tools::ToolArgs& args, const std::vector<scanner::Point3>& points,
                  const std::vector<float>& distance, double range) {
  scanner::OrthoViewOptions view;
  view.right = axisNamed(args, "view-right", "x");
  view.up = axisNamed(args, "view-up", "z");
  if (std::abs(view.right.dot(view.up)) > 0.5) args.fail("--view-right and --view-up are the same");
  double lo = 1e300, hi = -1e300, lo_up = 1e300, hi_up = -1e300;
  std::vector<scanner::ScanPoint> cloud(points.size());
  std::vector<cv::Vec3b> colours(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    lo = std::min(lo, points[i].dot(view.right));
    hi = std::max(hi, points[i].dot(view.right));
    lo_up = std::min(lo_up, points[i].dot(view.up));
    hi_up = std::max(hi_up, points[i].dot(view.up));
    cloud[i].x = static_cast<float>(points[i].x());
    cloud[i].y = static_cast<float>(points[i].y());
    cloud[i].z = static_cast<float>(points[i].z());
    const auto rgb = std::isfinite(distance[i]) ? distanceColour(distance[i], range)
                                                : std::array<unsigned char, 3>{160, 160, 160};
    colours[i] = cv::Vec3b(rgb[2], rgb[1], rgb[0]);
  }
  view.px_per_m = 2000.0 / std::max(1e-3, std::max(hi - lo, hi_up - lo_up));
  view.point_radius_px = 0;
  if (!cv::imwrite(args.get("picture"), scanner::renderOrthographic(cloud, colours, view))) {
    throw std::runtime_error("cannot write the picture '" + args.get("picture") + "'");
  }
}

// Binary PLY: x y z distance (float), red green blue (uchar).
void writeDistanceMap(const std::string& path, const std::vector<scanner::Point3>& points,
                      const std::vector<float>& distance, double range) {
  size_t n = 0;
  for (const float d : distance) n += std::isfinite(d);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write the distance map '" + path + "'");
  out << "ply\nformat binary_little_endian 1.0\ncomment scanner compare_to_reference: the "
         "signed distance to the reference (m), clipped at "
      << range << " m for the colour\nelement vertex " << n
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float distance\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (size_t i = 0; i < points.size(); ++i) {
    if (!std::isfinite(distance[i])) continue;
    const float xyzd[4] = {static_cast<float>(points[i].x()), static_cast<float>(points[i].y()),
                           static_cast<float>(points[i].z()), distance[i]};
    out.write(reinterpret_cast<const char*>(xyzd), sizeof(xyzd));
    const std::array<unsigned char, 3> rgb = distanceColour(distance[i], range);
    out.write(reinterpret_cast<const char*>(rgb.data()), 3);
  }
  if (!out) throw std::runtime_error("could not write the distance map '" + path + "'");
}

std::string statisticsJson(const scanner::ComparisonStatistics& s) {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "{\"points\": %zu, \"mean_mm\": %.4f, \"median_abs_mm\": %.4f, \"rms_mm\": %.4f, "
                "\"p95_abs_mm\": %.4f, \"below_5mm\": %.5f, \"below_1cm\": %.5f, "
                "\"below_2cm\": %.5f, \"below_5cm\": %.5f}",
                s.points, s.mean_mm, s.median_abs_mm, s.rms_mm, s.p95_abs_mm, s.below_5mm,
                s.below_1cm, s.below_2cm, s.below_5cm);
  return buf;
}

std::string statisticsText(const std::string& what, const scanner::ComparisonStatistics& s) {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "  %-12s %9zu points  mean %8.3f  RMS %8.3f  median |d| %7.3f  p95 |d| %8.3f mm;"
                "  below 5 mm %6.2f %%, 1 cm %6.2f %%, 2 cm %6.2f %%, 5 cm %6.2f %%\n",
                what.c_str(), s.points, s.mean_mm, s.rms_mm, s.median_abs_mm, s.p95_abs_mm,
                100 * s.below_5mm, 100 * s.below_1cm, 100 * s.below_2cm, 100 * s.below_5cm);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(argc, argv, kUsage, {"json"},
                             {"cloud", "reference", "reference-pose", "pose", "align", "output", "range",
                              "max-gap-m", "max-distance-m", "report", "picture", "view-right",
                              "view-up"});
  const std::string cloud_path = args.get("cloud");
  const std::vector<std::string> refs = args.all("reference");
  const std::vector<std::string> poses = args.all("reference-pose");
  const std::string align = args.get("align", "icp");
  const double range = args.number("range", 0.01, 1e-6, 100.0);
  CloudComparisonOptions options;
  options.max_gap_m = args.number("max-gap-m", options.max_gap_m, 1e-4, 10.0);
  options.max_distance_m = args.number("max-distance-m", options.max_distance_m, 1e-4, 100.0);
  if (refs.empty()) args.fail("give at least one --reference");
  if (!poses.empty() && poses.size() != refs.size()) {
    args.fail("give one --reference-pose per --reference (" + std::to_string(refs.size()) +
              " references, " + std::to_string(poses.size()) + " poses), or none");
  }
  if (align != "none" && align != "icp") args.fail("--align takes none or icp, not " + align);

  std::vector<Point3> scan, origins;  // each scan point, where its scanner stood
  size_t without_pose = 0;
  ReferenceCloud reference;
  try {
    const std::vector<ScanPoint> cloud = loadCloud(cloud_path, "cloud");
    std::vector<PathPose> path;
    if (std::filesystem::is_regular_file(trajectoryPathFor(cloud_path))) {
      path = loadPoses(trajectoryPathFor(cloud_path));
      // In placement order, which a frame out of order breaks; the lookup wants time order.
      std::sort(path.begin(), path.end(),
                [](const PathPose& a, const PathPose& b) { return a.time_s < b.time_s; });
    }
    const Rigid3 pose = args.has("pose") ? loadMount(args.get("pose")) : Rigid3::Identity();
    scan.reserve(cloud.size());
    origins.reserve(cloud.size());
    for (const ScanPoint& p : cloud) {
      scan.push_back(pose * Point3(p.x, p.y, p.z));
      const PathPose* at = path.empty() ? nullptr : poseAtTime(path, p.time);
      if (!path.empty() && !at) ++without_pose;
      origins.push_back(pose * (at ? Point3(at->world_T_base.translation()) : Point3::Zero()));
    }
    if (without_pose > 0) {
      throw std::runtime_error(std::to_string(without_pose) + " points of '" + cloud_path +
                               "' have no pose in its trajectory " +
                               trajectoryPathFor(cloud_path) +
                               ": the cloud and its trajectory are not of the same scan");
    }
    for (size_t r = 0; r < refs.size(); ++r) {
      const Rigid3 pose = poses.empty() ? Rigid3::Identity() : loadMount(poses[r]);
      for (const ScanPoint& p : loadCloud(refs[r], "reference")) {
        reference.points.push_back(pose * Point3(p.x, p.y, p.z));
        reference.viewpoints.push_back(pose.translation());
      }
    }
    if (reference.points.empty()) throw std::runtime_error("the references hold no points");
    if (scan.empty()) throw std::runtime_error("the cloud '" + cloud_path + "' holds no points");
  } catch (const std::exception& e) {
    std::cerr << "compare_to_reference: " << e.what() << "\n";
    return 2;
  }

  std::ostringstream text;
  std::string pose_json = "null";
  CloudComparison c;
  try {
    if (align == "icp") {
      const IcpResult icp = alignToReference(scan, reference.points);
      for (Point3& p : scan) p = icp.reference_T_scan * p;
      for (Point3& o : origins) o = icp.reference_T_scan * o;
      const Vector3 rpy = rpyDegOf(icp.reference_T_scan.linear());
      const Vector3 t = icp.reference_T_scan.translation();
      char buf[512];
      std::snprintf(buf, sizeof(buf),
                    "ICP (Generalized-ICP) %s: the scan moved by translation [%.5f, %.5f, %.5f] m, "
                    "rpy [%.4f, %.4f, %.4f] deg; pairs' RMS %.3f mm\n",
                    icp.converged ? "converged" : "did NOT converge", t.x(), t.y(), t.z(), rpy.x(),
                    rpy.y(), rpy.z(), icp.fitness_mm);
      text << buf;
      std::snprintf(buf, sizeof(buf),
                    "{\"converged\": %s, \"translation_m\": [%.6f, %.6f, %.6f], "
                    "\"rpy_deg\": [%.5f, %.5f, %.5f], \"pairs_rms_mm\": %.4f}",
                    icp.converged ? "true" : "false", t.x(), t.y(), t.z(), rpy.x(), rpy.y(),
                    rpy.z(), icp.fitness_mm);
      pose_json = buf;
    }
    c = compareToReference(scan, reference, options);
  } catch (const std::exception& e) {
    std::cerr << "compare_to_reference: " << e.what() << "\n";
    return 2;
  }

  // By range from where each point's scanner stood: 1 m bins.
  constexpr int kBins = 5;  // [0,1) ... [3,4), 4 and beyond
  std::array<std::vector<float>, kBins> by_range;
  for (size_t i = 0; i < scan.size(); ++i) {
    const int bin = std::min(kBins - 1, static_cast<int>((scan[i] - origins[i]).norm()));
    by_range[static_cast<size_t>(bin)].push_back(c.distance_m[i]);
  }
  text << "compare_to_reference: " << scan.size() << " points of " << cloud_path << " against "
       << reference.points.size() << " reference points; " << c.not_covered
       << " with no reference there, " << c.at_edges
       << " at the reference's edges (not scored)\n"
       << statisticsText("all", c.all);
  std::string bins_json;
  for (int b = 0; b < kBins; ++b) {
    const ComparisonStatistics s = comparisonStatistics(by_range[static_cast<size_t>(b)]);
    if (s.points == 0) continue;
    const std::string name = b + 1 < kBins ? std::to_string(b) + "-" + std::to_string(b + 1) + " m"
                                           : std::to_string(b) + " m +";
    text << statisticsText(name, s);
    bins_json += std::string(bins_json.empty() ? "" : ", ") + "{\"from_m\": " +
                 std::to_string(b) + ", \"to_m\": " + (b + 1 < kBins ? std::to_string(b + 1)
                                                                     : std::string("null")) +
                 ", \"statistics\": " + statisticsJson(s) + "}";
  }
  try {
    if (args.has("output")) {
      writeDistanceMap(args.get("output"), scan, c.distance_m, range);
      text << "the distance map: " << args.get("output") << "\n";
    }
    if (args.has("picture")) {
      writePicture(args, scan, c.distance_m, range);
      text << "the picture: " << args.get("picture") << "\n";
    }
    if (args.has("report")) {
      std::ofstream report(args.get("report"));
      report << text.str();
      if (!report) throw std::runtime_error("cannot write the report '" + args.get("report") + "'");
    }
  } catch (const std::exception& e) {
    std::cerr << "compare_to_reference: " << e.what() << "\n";
    return 2;
  }
  if (args.has("json")) {
    std::printf("{\"points\": %zu, \"not_covered\": %zu, \"at_edges\": %zu, \"alignment\": %s, "
                "\"all\": %s, \"by_range\": [%s]}\n",
                scan.size(), c.not_covered, c.at_edges, pose_json.c_str(),
                statisticsJson(c.all).c_str(), bins_json.c_str());
  } else {
    std::printf("%s", text.str().c_str());
  }
  return 0;
}
