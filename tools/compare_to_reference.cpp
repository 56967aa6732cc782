// A scan against a reference cloud of the same scene (core/cloud_comparison.h): per point the
// signed distance to the reference's local surface, a map of them (PLY with a `distance` property
// and a diverging colour), and the statistics a surveyor quotes, overall and by range.
//   rosrun scanner compare_to_reference --cloud SCAN.ply --reference REF.ply [--reference ...]
//          [--reference-pose POSE.yaml ...] [--pose POSE.yaml] [--align icp|none]
//          [--output MAP.ply] [--picture MAP.png [--view-right x --view-up z]] [--range M]
//          [--max-gap-m M] [--max-distance-m M] [--json] [--report FILE]
// A reference is a mesh (STL, or a PLY with faces: the exact distance to its nearest triangle,
// signed by the triangle's normal, sim/scan_evaluation.h) or clouds (PLY, PCD) as above. A scan
// and a reference whose sizes differ fifty-fold are in different units, and refused.
// Each reference's pose (the mount file's format, core/vehicle_mount.h) places it in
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
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/cloud_comparison.h"
#include "scanner/core/cloud_files.h"
#include "scanner/core/cloud_render.h"
#include "scanner/core/geometry.h"
#include "scanner/core/las_file.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_files.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "tool_args.h"

namespace {

std::array<unsigned char, 3> distanceColour(float distance, double range);

const char* const kUsage =
    "usage: compare_to_reference --cloud SCAN.ply --reference REF.ply [--reference REF2.ply ...]\n"
    "                            [--reference-pose POSE.yaml ...] [--pose POSE.yaml]\n"
    "                            [--align none|icp]\n"
    "                            [--output MAP.ply] [--histogram HIST.png] [--range M] [--json]\n"
    "                            [--report FILE]\n"
    "  --cloud FILE            the scan (PLY, PCD or 3DTK .3d)\n"
    "  --reference FILE        the reference: a mesh (STL, or a PLY with faces: the exact\n"
    "                          distance to its triangles, signed by their normals) or a cloud\n"
    "                          of the same scene (PLY, PCD: the distance to a plane fitted to\n"
    "                          its neighbours); several clouds merge\n"
    "  --reference-pose FILE   each reference's pose in the comparison's frame, in order (a\n"
    "                          mount file: translation_m, rpy_deg); its origin is where it was\n"
    "                          seen from, which signs the distances (default: identity)\n"
    "  --pose FILE             the scan's pose in the comparison's frame (a mount file;\n"
    "                          default: identity: the scan is in that frame already)\n"
    "  --align none|icp        first move the scan onto the reference by Generalized-ICP (icp,\n"
    "                          the default), reported as a pose; none: compare as it stands\n"
    "  --output FILE           the distance map: the scored points with a float `distance`\n"
    "                          (m) and a colour, blue below, red above, clipped at --range\n"
    "  --range M               the colour map's clip, and the histogram's (0.01 m)\n"
    "  --histogram FILE.png    a histogram of the signed distances within --range, with the\n"
    "                          statistics written on it\n"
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
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".ply") return scanner::loadPly(path);
  if (ext == ".las") return scanner::loadLas(path);
  std::vector<scanner::ScanPoint> out;
  for (const scanner::Point3& p : scanner::loadScanFile(path).points) {
    scanner::ScanPoint q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    out.push_back(q);
  }
  return out;
}

// A mesh reference: an STL, or a PLY whose header declares faces (a PLY whose face element is
// empty, as MeshLab writes point clouds, is a cloud).
bool isMesh(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".stl") return true;
  if (ext != ".ply") return false;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
    std::istringstream words(line);
    std::string element, name;
    long count = 0;
    if (words >> element >> name >> count && element == "element" && name == "face") {
      return count > 0;
    }
  }
  return false;
}

// The diagonal of the points' bounding box, m.
double sizeOf(const std::vector<scanner::Point3>& points) {
  scanner::Point3 lo = scanner::Point3::Constant(1e300), hi = scanner::Point3::Constant(-1e300);
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return points.empty() ? 0.0 : (hi - lo).norm();
}

// A histogram of the signed distances within +-range, the statistics written on it.
void writeHistogram(const std::string& path, const std::vector<float>& distance, double range,
                    const scanner::ComparisonStatistics& s) {
  constexpr int kBins = 80, kWidth = 960, kHeight = 560, kLeft = 70, kBottom = 70, kTop = 150;
  std::vector<size_t> count(kBins, 0);
  size_t below = 0, above = 0;
  for (const float d : distance) {
    if (!std::isfinite(d)) continue;
    if (d < -range) {
      ++below;
    } else if (d >= range) {
      ++above;
    } else {
      ++count[static_cast<size_t>(std::min(kBins - 1, static_cast<int>((d + range) / (2 * range) * kBins)))];
    }
  }
  const size_t top = std::max<size_t>(1, *std::max_element(count.begin(), count.end()));
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const int plot_w = kWidth - kLeft - 30, plot_h = kHeight - kBottom - kTop;
  for (int b = 0; b < kBins; ++b) {
    const int x0 = kLeft + b * plot_w / kBins, x1 = kLeft + (b + 1) * plot_w / kBins - 1;
    const int h = static_cast<int>(static_cast<double>(plot_h) * count[static_cast<size_t>(b)] / top);
    const double centre = -range + (b + 0.5) * 2 * range / kBins;
    const auto rgb = distanceColour(static_cast<float>(centre), range);
    cv::rectangle(image, cv::Point(x0, kTop + plot_h - h), cv::Point(x1, kTop + plot_h),
                  cv::Scalar(rgb[2] * 0.8, rgb[1] * 0.8, rgb[0] * 0.8), cv::FILLED);
  }
  const cv::Scalar ink(0, 0, 0);
  cv::line(image, cv::Point(kLeft, kTop + plot_h), cv::Point(kLeft + plot_w, kTop + plot_h), ink);
  cv::line(image, cv::Point(kLeft + plot_w / 2, kTop), cv::Point(kLeft + plot_w / 2, kTop + plot_h),
           cv::Scalar(120, 120, 120));
  const auto text = [&](const std::string& t, int x, int y, double size = 0.5) {
    cv::putText(image, t, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, size, ink, 1, cv::LINE_AA);
  };
  char buf[256];
  for (int k = -2; k <= 2; ++k) {
    const int x = kLeft + plot_w / 2 + k * plot_w / 4;
    std::snprintf(buf, sizeof(buf), "%+.2f", 1e3 * range * k / 2);
    text(buf, x - 22, kTop + plot_h + 20);
  }
  text("signed distance to the reference, mm", kLeft + plot_w / 2 - 150, kTop + plot_h + 45);
  std::snprintf(buf, sizeof(buf), "%zu points scored; mean %.3f mm, RMS %.3f mm, median |d| %.3f mm, "
                "p95 |d| %.3f mm", s.points, s.mean_mm, s.rms_mm, s.median_abs_mm, s.p95_abs_mm);
  text(buf, 20, 30, 0.55);
  std::snprintf(buf, sizeof(buf), "below 5 mm %.2f %%, 1 cm %.2f %%, 2 cm %.2f %%, 5 cm %.2f %%",
                100 * s.below_5mm, 100 * s.below_1cm, 100 * s.below_2cm, 100 * s.below_5cm);
  text(buf, 20, 58, 0.55);
  std::snprintf(buf, sizeof(buf), "beyond the plot: %zu below %.1f mm, %zu above %+.1f mm; tallest bar %zu",
                below, -1e3 * range, above, 1e3 * range, top);
  text(buf, 20, 86, 0.55);
  if (!cv::imwrite(path, image)) throw std::runtime_error("cannot write the histogram '" + path + "'");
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
                              "view-up", "histogram"});
  const std::string cloud_path = args.get("cloud");
  // The distance map is a coloured PLY (a distance and a colour per point): another name would
  // get PLY bytes under it.
  bool map_is_ply = true;
  try {
    map_is_ply = !args.has("output") || cloudFormatFor(args.get("output")) == CloudFormat::kPly;
  } catch (const std::invalid_argument&) {
    map_is_ply = false;
  }
  if (!map_is_ply) {
    args.fail("--output " + args.get("output") +
              ": the distance map is written as a coloured PLY; end the name with .ply");
  }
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
  std::optional<sim::Mesh> mesh;  // a mesh reference, in the comparison's frame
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
      if (!std::filesystem::is_regular_file(refs[r])) {
        throw std::runtime_error("no reference file '" + refs[r] + "'");
      }
      if (isMesh(refs[r])) {
        if (refs.size() != 1) {
          throw std::runtime_error("the mesh '" + refs[r] + "' is a reference on its own: give "
                                   "it as the only --reference");
        }
        mesh = sim::loadMeshFile(refs[r]);
        if (mesh->triangles.empty()) {
          throw std::runtime_error("the mesh '" + refs[r] + "' has no faces: nothing to measure "
                                   "a distance to");
        }
        for (auto& v : mesh->vertices) v = (pose * v.cast<double>()).cast<float>();
        for (const auto& v : mesh->vertices) reference.points.push_back(v.cast<double>());
        continue;
      }
      for (const ScanPoint& p : loadCloud(refs[r], "reference")) {
        reference.points.push_back(pose * Point3(p.x, p.y, p.z));
        reference.viewpoints.push_back(pose.translation());
      }
    }
    if (reference.points.empty()) throw std::runtime_error("the references hold no points");
    if (scan.empty()) throw std::runtime_error("the cloud '" + cloud_path + "' holds no points");
    for (const Point3& p : scan) {
      if (!p.allFinite()) {
        throw std::runtime_error("the cloud '" + cloud_path + "' has points that are not finite "
                                 "(NaN): remove them first");
      }
    }
    // A scan in millimetres against a model in metres (or the other way) is off by a thousand.
    const double scan_size = sizeOf(scan), reference_size = sizeOf(reference.points);
    if (scan_size > 50 * reference_size || reference_size > 50 * scan_size) {
      char buf[400];
      std::snprintf(buf, sizeof(buf),
                    "the scan is %.4g across and the reference %.4g (in their own units): %s is "
                    "%.0f times the other's size. Their units differ (a scan in millimetres "
                    "against a model in metres?): scale one of them to the other's units",
                    scan_size, reference_size, scan_size > reference_size ? "the scan" : "the reference",
                    std::max(scan_size, reference_size) / std::max(1e-12, std::min(scan_size, reference_size)));
      throw std::runtime_error(buf);
    }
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
    if (mesh) {
      const sim::MeshDistance to_mesh(*mesh);
      c.distance_m.assign(scan.size(), std::numeric_limits<float>::quiet_NaN());
      for (size_t i = 0; i < scan.size(); ++i) {
        const double d = to_mesh.signedDistance(scan[i], options.max_distance_m);
        if (std::isfinite(d)) {
          c.distance_m[i] = static_cast<float>(d);
        } else {
          ++c.not_covered;
        }
      }
      c.all = comparisonStatistics(c.distance_m);
    } else {
      c = compareToReference(scan, reference, options);
    }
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
       << (mesh ? "the mesh's " + std::to_string(mesh->triangles.size()) + " triangles; "
                : std::to_string(reference.points.size()) + " reference points; ")
       << c.not_covered << " with no reference there, " << c.at_edges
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
    if (args.has("histogram")) {
      writeHistogram(args.get("histogram"), c.distance_m, range, c.all);
      text << "the histogram: " << args.get("histogram") << "\n";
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
    // The headline figures at the top ("points": those scored), then the details.
    std::printf("{\"points\": %zu, \"mean_mm\": %.4f, \"median_abs_mm\": %.4f, \"rms_mm\": %.4f, "
                "\"p95_abs_mm\": %.4f, \"scan_points\": %zu, \"not_covered\": %zu, "
                "\"at_edges\": %zu, \"alignment\": %s, \"all\": %s, \"by_range\": [%s]}\n",
                c.all.points, c.all.mean_mm, c.all.median_abs_mm, c.all.rms_mm, c.all.p95_abs_mm,
                scan.size(), c.not_covered, c.at_edges, pose_json.c_str(),
                statisticsJson(c.all).c_str(), bins_json.c_str());
  } else {
    std::printf("%s", text.str().c_str());
  }
  return 0;
}
