// Several scans brought into one frame (core/scan_registration.h).
//   rosrun scanner register_scans [--initial POSES.yaml] [--fixed NAME] [--poses-out POSES.yaml]
//          [--cloud-out MERGED.ply] [--report FILE] [--max-offset-m M] [--min-overlap F]
//          [--spacing-m M]
//          [--drop-invalid] [--quiet] SCAN...
// Scans: PLY, PCD, or 3DTK's .3d with its .pose beside (centimetres and degrees; its pose is the
// scan's starting pose unless --initial gives one). A pose maps the scan's own coordinates into
// the fixed scan's frame: p = R p_scan + t. Exit status 0: every scan registered; 1: some were
// left out (named, with the reason); 2: bad options or input, nothing written.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanner/core/cloud_files.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_files.h"
#include "scanner/core/scan_registration.h"
#include "tool_args.h"

namespace {

const char* const kUsage =
    "usage: register_scans [options] SCAN SCAN [SCAN ...]\n"
    "  SCAN                 a .ply, .pcd, or 3DTK .3d scan (its .pose beside it is its start)\n"
    "  --initial FILE       rough starting poses (POSES.yaml); scans it does not name are\n"
    "                       placed from their features\n"
    "  --fixed NAME         the scan that stays where it is (default: the first)\n"
    "  --poses-out FILE     the registered poses (POSES.yaml)\n"
    "  --cloud-out FILE     the registered scans merged (.ply, .las or .pcd; each point keeps its\n"
    "                       scan index: PLY's scan, LAS's point source id, PCD's laser_id)\n"
    "  --report FILE        the report as text in FILE too\n"
    "  --max-offset-m M     how far the starting poses may put a point from where it belongs\n"
    "                       (default: a tenth of the scans' size)\n"
    "  --min-overlap F      the fraction of a scan that must overlap another for a pair (0.15)\n"
    "  --spacing-m M        the scans' point spacing the ICP gates are made from (default:\n"
    "                       measured, the median; a scan far sparser at range than near, as an\n"
    "                       outdoor scan is, wants its far spacing)\n"
    "  --drop-invalid       leave out points that are not finite instead of refusing the scan\n"
    "  --quiet              no progress bar\n"
    "Poses file:\n"
    "  poses:\n"
    "    - scan: bun045.ply        # the file name as given, without its folder\n"
    "      translation: [x, y, z]  # metres, in the fixed scan's frame\n"
    "      quaternion_xyzw: [qx, qy, qz, qw]\n";

// A progress bar on a terminal, redrawn in place; nothing when stderr is not one.
class ProgressBar {
 public:
  explicit ProgressBar(bool on) : on_(on && isatty(STDERR_FILENO)) {}
  void operator()(const std::string& stage, size_t done, size_t total) {
    if (!on_ || total == 0) return;
    const int width = 30;
    const int filled = static_cast<int>(width * done / total);
    std::fprintf(stderr, "\r%-12s [%s%s] %zu/%zu", stage.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total);
    if (done == total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool on_;
};

std::string format(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), f, a);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(argc, argv, kUsage, {"drop-invalid", "quiet"},
                             {"initial", "fixed", "poses-out", "cloud-out", "report",
                              "max-offset-m", "min-overlap", "spacing-m"});
  const std::vector<std::string>& paths = args.positional();
  if (paths.size() < 2) args.fail("give at least two scans");
  std::vector<RegistrationScan> scans;
  RegistrationOptions options;
  try {
    if (args.has("cloud-out")) prepareCloudOutput(args.get("cloud-out"), "the merged cloud");
    std::map<std::string, size_t> index;
    for (const std::string& path : paths) {
      const std::string name = baseName(path);
      if (index.count(name)) {
        throw std::runtime_error("two scans are named '" + name + "'; the poses file names "
                                 "scans by file name, so give them different names");
      }
      index[name] = scans.size();
      ScanFile f = loadScanFile(path);
      if (f.points.empty()) throw std::runtime_error("scan '" + path + "' has no points");
      if (f.format != "3DTK" && f.dropped > 0 && !args.has("drop-invalid")) {
        throw std::runtime_error("scan '" + path + "': " + std::to_string(f.dropped) + " of its " +
                                 std::to_string(f.points.size() + f.dropped) +
                                 " points are not finite (NaN or infinite); pass "
                                 "--drop-invalid to leave them out");
      }
      RegistrationScan s;
      s.name = name;
      s.points = std::move(f.points);
      s.initial = f.own_pose;
      scans.push_back(std::move(s));
    }
    if (args.has("initial")) {
      for (const NamedPose& p : loadScanPoses(args.get("initial"))) {
        const auto it = index.find(p.scan);
        if (it == index.end()) {
          throw std::runtime_error("the poses file '" + args.get("initial") + "' names scan '" +
                                   p.scan + "', which is not among the scans given");
        }
        scans[it->second].initial = p.pose;
      }
    }
    if (args.has("fixed")) {
      const auto it = index.find(args.get("fixed"));
      if (it == index.end()) {
        throw std::runtime_error("--fixed names '" + args.get("fixed") +
                                 "', which is not among the scans given (by file name)");
      }
      options.fixed = it->second;
    }
  } catch (const std::exception& e) {
    std::cerr << "register_scans: " << e.what() << "\n";
    return 2;
  }
  options.max_offset_m = args.number("max-offset-m", 0.0, 0.0, 1e3);
  options.spacing_m = args.number("spacing-m", 0.0, 0.0, 1e3);
  options.min_overlap = args.number("min-overlap", options.min_overlap, 0.001, 1.0);
  ProgressBar bar(!args.has("quiet"));
  options.progress = [&](const std::string& stage, size_t done, size_t total) {
    bar(stage, done, total);
  };

  ScanRegistrationResult r;
  try {
    r = registerScans(scans, options);
  } catch (const std::exception& e) {
    std::cerr << "register_scans: " << e.what() << "\n";
    return 2;
  }

  std::ostringstream text;
  for (const std::string& line : r.log) text << line << "\n";
  text << "pairs (overlap, residual RMS, pose sigma: rotation deg, translation mm; the least observed "
          "direction, its information as a fraction of the most observed one's):\n";
  for (const PairRegistration& p : r.pairs) {
    text << "  " << scans[p.a].name << " - " << scans[p.b].name << ": ";
    if (p.correspondences > 0) {
      const auto& c = p.covariance;
      const double rot = radToDeg(std::sqrt(std::max(0.0, c(0, 0) + c(1, 1) + c(2, 2))));
      const double tra = 1e3 * std::sqrt(std::max(0.0, c(3, 3) + c(4, 4) + c(5, 5)));
      text << format("%.1f %%", 100 * p.overlap) << ", " << format("%.3f mm", p.rms_mm) << ", "
           << format("%.5f deg", rot) << ", " << format("%.4f mm", tra) << "; weakest "
           << weakestDirectionText(p);
    }
    text << (p.used ? "" : std::string(p.correspondences > 0 ? "; " : "") + "not used: " + p.why_not)
         << "\n";
  }
  size_t left_out = 0;
  std::vector<NamedPose> out;
  for (size_t i = 0; i < scans.size(); ++i) {
    const Vector3 t = r.poses[i].translation();
    const Vector3 rpy = rpyDegOf(r.poses[i].linear());
    if (r.registered[i]) {
      char buf[200];
      std::snprintf(buf, sizeof(buf), "  %s: t [%.5f, %.5f, %.5f] m, rpy [%.4f, %.4f, %.4f] deg\n",
                    scans[i].name.c_str(), t.x(), t.y(), t.z(), rpy.x(), rpy.y(), rpy.z());
      text << (i == options.fixed ? "  (fixed)" : "") << buf;
      out.push_back({scans[i].name, r.poses[i]});
    } else {
      ++left_out;
      text << "  " << scans[i].name << ": NOT REGISTERED: " << r.why_not[i] << "\n";
    }
  }
  std::printf("%s", text.str().c_str());
  try {
    if (args.has("poses-out")) saveScanPoses(args.get("poses-out"), out);
    if (args.has("cloud-out")) {
      std::vector<Point3> points;
      std::vector<int32_t> which;
      for (size_t i = 0; i < scans.size(); ++i) {
        if (!r.registered[i]) continue;
        for (const Point3& p : scans[i].points) {
          points.push_back(r.poses[i] * p);
          which.push_back(static_cast<int32_t>(i));
        }
      }
      // PLY: x y z and the scan's index; LAS and PCD: the index as the point source (laser_id).
      const std::string cloud_out = args.get("cloud-out");
      if (cloudFormatFor(cloud_out) == CloudFormat::kPly) {
        saveMergedPly(cloud_out, points, which);
      } else {
        std::vector<ScanPoint> merged(points.size());
        for (size_t k = 0; k < points.size(); ++k) {
          merged[k].x = static_cast<float>(points[k].x());
          merged[k].y = static_cast<float>(points[k].y());
          merged[k].z = static_cast<float>(points[k].z());
          merged[k].laser_id = which[k];
        }
        saveCloud(cloud_out, merged);
      }
    }
    if (args.has("report")) {
      std::ofstream report(args.get("report"));
      report << text.str();
      if (!report) throw std::runtime_error("cannot write the report '" + args.get("report") + "'");
    }
  } catch (const std::exception& e) {
    std::cerr << "register_scans: " << e.what() << "\n";
    return 2;
  }
  if (left_out > 0) {
    std::fprintf(stderr, "register_scans: %zu of %zu scans could not be registered (above)\n",
                 left_out, scans.size());
    return 1;
  }
  return 0;
}
