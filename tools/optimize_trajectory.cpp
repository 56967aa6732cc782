// Corrects a mobile scan's path from the overlap of its own lines (core/trajectory_optimization.h,
// docs/design.md, "Mobile mapping"):
//   rosrun scanner optimize_trajectory (--cloud SCAN.ply | --bag SCAN.bag) --output CORRECTED.ply
//          [--mount FILE] [--report FILE.json] [--knot-spacing-s 0.2] [--stretch-m 1]
//          [--fixed-mount] [--true-path BASE_TRUTH.csv] [--true-mount MOUNT_TRUTH.yaml]
// The cloud's frames file and trajectory (SCAN.frames.csv, SCAN.trajectory.csv, which the
// accumulator saves beside it) give each point's frame and where it was placed; the mount file
// is the one the scan was placed with. A bag (mobile_scan.launch record:=BAG) is rebuilt first,
// as reconstruct_bag does, with the mount it recorded. Writes the corrected cloud with its frames and trajectory
// beside it, prints the estimates (the navigation's heading bias and velocity scale error, the
// mount's correction) with their uncertainties, and per stretch of path the overlap used and the
// uncertainty left, marking what the overlap does not observe. With the simulator's truth
// (--true-path, --true-mount) it prints the path's and the mount's errors before and after.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "scanner/core/cloud_files.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/files.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/trajectory_optimization.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/ros/bag_reconstruction.h"
#include "tool_args.h"

namespace {

const char* const kUsage =
    "usage: optimize_trajectory (--cloud SCAN.ply | --bag SCAN.bag) --output CORRECTED.ply\n"
    "                           [--mount FILE]\n"
    "                           [--report FILE.json] [--knot-spacing-s S] [--stretch-m M]\n"
    "                           [--fixed-mount] [--true-path FILE] [--true-mount FILE]\n"
    "  --cloud FILE          a mobile scan's cloud (its .frames.csv and .trajectory.csv beside)\n"
    "  --bag FILE            or its bag: rebuilt first (reconstruct_bag), from the navigation\n"
    "                        and the mount it recorded\n"
    "  --output FILE         the corrected cloud (.ply, .las or .pcd; PCD, frames and\n"
    "                        trajectory beside it)\n"
    "  --mount FILE          the mount the scan was placed with (default: a bag's recorded\n"
    "                        one, else config/mounts/towing_carriage.yaml)\n"
    "  --report FILE         also the report as JSON\n"
    "  --knot-spacing-s S    the path's knots, seconds apart (0.2)\n"
    "  --radii-mm R,R,...    the pairs' search radius in each round of association\n"
    "                        (50,30,20,15,15,15,15,15,15,15,12,12)\n"
    "  --max-iterations N    Ceres iterations per round of association (25)\n"
    "  the navigation's stated uncertainty, its prior:\n"
    "  --position-walk-mm W  its position's random walk, mm per sqrt(s), each axis (1)\n"
    "  --heading-walk-deg W  its heading's random walk, deg per sqrt(s) (0.02)\n"
    "  --attitude-walk-deg W its roll's and pitch's, deg per sqrt(s) (0.02)\n"
    "  --heading-bias-sigma-deg S   its heading bias's (1)\n"
    "  --scale-sigma-percent S      its velocity scale error's (5)\n"
    "  --stretch-m M         the report's stretches of path, metres (1)\n"
    "  --fixed-mount         keep the mount's angles as given\n"
    "  --time-offset         estimate the time offset between camera and navigation too\n"
    "  --time-offset-sigma-ms S     its prior's (50)\n"
    "  --true-path FILE      the simulator's truth_dir/base_truth.csv: print the path's errors\n"
    "  --true-mount FILE     the simulator's truth_dir/mount_truth.yaml: print the mount's\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(argc, argv, kUsage, {"fixed-mount", "time-offset"},
                             {"cloud", "bag", "output", "mount", "report", "knot-spacing-s", "radii-mm", "max-iterations", "stretch-m",
                              "position-walk-mm", "heading-walk-deg", "attitude-walk-deg",
                              "heading-bias-sigma-deg", "scale-sigma-percent", "time-offset-sigma-ms",
                              "true-path", "true-mount"});
  if (args.has("cloud") == args.has("bag")) args.fail("give the scan's --cloud or its --bag");
  const std::string cloud_path = args.get(args.has("cloud") ? "cloud" : "bag");
  const std::string output = args.get("output");
  const std::string default_mount =
      std::string(SCANNER_SOURCE_DIR) + "/config/mounts/towing_carriage.yaml";
  TrajectoryOptimizationOptions options;
  options.knot_spacing_s = args.number("knot-spacing-s", options.knot_spacing_s, 0.01, 10.0);
  options.min_separation_s = std::max(options.min_separation_s, 2.5 * options.knot_spacing_s);
  options.stretch_m = args.number("stretch-m", options.stretch_m, 0.01, 1e6);
  // The navigation's stated uncertainty (a DVL-aided INS's data sheet, or the simulator's
  // navigation file: its walks).
  options.position_walk_m_per_sqrt_s =
      1e-3 * args.number("position-walk-mm", 1e3 * options.position_walk_m_per_sqrt_s, 1e-3, 1e3);
  options.heading_walk_deg_per_sqrt_s =
      args.number("heading-walk-deg", options.heading_walk_deg_per_sqrt_s, 1e-5, 10.0);
  options.attitude_walk_deg_per_sqrt_s =
      args.number("attitude-walk-deg", options.attitude_walk_deg_per_sqrt_s, 1e-5, 10.0);
  options.heading_bias_sigma_deg =
      args.number("heading-bias-sigma-deg", options.heading_bias_sigma_deg, 1e-4, 90.0);
  options.scale_error_sigma =
      1e-2 * args.number("scale-sigma-percent", 1e2 * options.scale_error_sigma, 1e-4, 50.0);
  options.max_iterations = args.integer("max-iterations", options.max_iterations, 1, 10000);
  if (args.has("radii-mm")) {
    options.radius_schedule_m.clear();
    std::stringstream list(args.get("radii-mm"));
    for (std::string item; std::getline(list, item, ',');) {
      char* end = nullptr;
      const double mm = std::strtod(item.c_str(), &end);
      if (item.empty() || *end != '\0' || !(mm >= 0.1) || mm > 1000) {
        args.fail("--radii-mm takes radii in millimetres, 0.1 to 1000, separated by commas, "
                  "not '" + args.get("radii-mm") + "'");
      }
      options.radius_schedule_m.push_back(1e-3 * mm);
    }
  }
  options.estimate_mount = !args.has("fixed-mount");
  options.estimate_time_offset = args.has("time-offset");
  options.time_offset_sigma_s =
      1e-3 * args.number("time-offset-sigma-ms", 1e3 * options.time_offset_sigma_s, 1e-3, 1e4);

  MobileScan scan;
  std::vector<PathPose> true_path;
  std::optional<Rigid3> true_mount;
  try {
    if (!std::filesystem::is_regular_file(cloud_path)) {
      throw std::runtime_error("no " + std::string(args.has("cloud") ? "cloud" : "bag") +
                               " file '" + cloud_path + "'; give the PLY mobile_scan.launch "
                               "saved with --cloud, or its bag (record:=BAG) with --bag");
    }
    if (args.has("bag")) {
      BagReconstructionOptions rebuild;
      rebuild.bag_path = cloud_path;
      rebuild.mount_path = args.get("mount", "");
      BagReconstructionResult r = reconstructBag(rebuild);
      if (!r.mobile) {
        throw std::runtime_error("bag '" + cloud_path + "' is of a static scan (its frames are "
                                 "placed in scanner_base): there is no path to correct");
      }
      if (!r.problem.empty()) {
        if (r.placed.empty()) throw std::runtime_error(r.problem);
        std::cerr << "optimize_trajectory: " << r.problem << "\n";
      }
      std::printf("optimize_trajectory: rebuilt %zu points in %zu frames from %s, the mount %s\n",
                  r.points.size(), r.placed.size(), cloud_path.c_str(), r.mount_origin.c_str());
      scan.points = std::move(r.points);
      scan.frames = std::move(r.placed);
      scan.path = std::move(r.path);
      scan.vehicle_T_base = r.vehicle_T_base;
    } else {
      scan.points = loadCloud(cloud_path);
      scan.frames = loadFrames(framesPathFor(cloud_path));
      try {
        scan.path = loadPoses(trajectoryPathFor(cloud_path));
      } catch (const std::runtime_error& e) {
        throw std::runtime_error(std::string(e.what()) +
                                 "; a mobile scan saves its trajectory beside the cloud (is this "
                                 "a static scan?)");
      }
      scan.vehicle_T_base = loadMount(args.get("mount", default_mount));
    }
    if (args.has("true-path")) true_path = loadPoses(args.get("true-path"));
    if (args.has("true-mount")) true_mount = loadMount(args.get("true-mount"));
    prepareCloudOutput(output, "the corrected cloud");
  } catch (const std::exception& e) {
    std::cerr << "optimize_trajectory: " << e.what() << "\n";
    return 2;
  }

  try {
    const auto started = std::chrono::steady_clock::now();
    const TrajectoryOptimizationResult result = optimizeTrajectory(scan, options);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::cout << "optimize_trajectory: " << scan.points.size() << " points in "
              << scan.frames.size() << " frames, " << result.knots << " knots; solved in "
              << seconds << " s\n\n"
              << toText(result);
    if (!true_path.empty()) {
      std::printf("\npath against the truth (%zu poses)       position RMS / max mm   attitude RMS"
                  " / max deg\n", result.path.size());
      for (const bool aligned : {false, true}) {
        const PathError before = pathError(scan.path, true_path, aligned);
        const PathError after = pathError(result.path, true_path, aligned);
        const char* how = aligned ? "rigidly aligned" : "as it stands";
        std::printf("  before, %-16s %18.2f / %7.2f   %10.4f / %7.4f\n"
                    "  after,  %-16s %18.2f / %7.2f   %10.4f / %7.4f\n",
                    how, 1e3 * before.position_rms_m, 1e3 * before.position_max_m,
                    before.attitude_rms_deg, before.attitude_max_deg, how,
                    1e3 * after.position_rms_m, 1e3 * after.position_max_m,
                    after.attitude_rms_deg, after.attitude_max_deg);
      }
    }
    if (!true_path.empty() && !result.path.empty()) {
      // Per stretch, after the one rigid fit of the whole path: how far the shape drifts where.
      const Rigid3 fit_before = alignPath(scan.path, true_path);
      const Rigid3 fit_after = alignPath(result.path, true_path);
      std::printf("per stretch, rigidly aligned as a whole: position RMS mm before -> after, "
                  "attitude RMS deg before -> after\n");
      const double t0 = result.path.front().time_s;
      for (const StretchReport& s : result.stretches) {
        std::vector<PathPose> before, after;
        for (size_t k = 0; k < result.path.size(); ++k) {
          const double t = result.path[k].time_s - t0;
          if (t < s.from_s - 1e-9 || t > s.to_s + 1e-9) continue;
          after.push_back({result.path[k].time_s, fit_after * result.path[k].world_T_base});
        }
        for (const PathPose& p : scan.path) {
          const double t = p.time_s - t0;
          if (t >= s.from_s - 1e-9 && t <= s.to_s + 1e-9) {
            before.push_back({p.time_s, fit_before * p.world_T_base});
          }
        }
        const PathError b = pathError(before, true_path), a = pathError(after, true_path);
        std::printf("  %5.1f-%-5.1f m  %8.2f -> %6.2f   %7.4f -> %6.4f\n", s.from_m, s.to_m,
                    1e3 * b.position_rms_m, 1e3 * a.position_rms_m, b.attitude_rms_deg,
                    a.attitude_rms_deg);
      }
    }
    if (true_mount) {
      const Vector3 told = rpyDegOf(scan.vehicle_T_base.linear().transpose() * true_mount->linear());
      const Vector3 left = rpyDegOf(result.vehicle_T_base.linear().transpose() * true_mount->linear());
      std::printf("mount against the truth (roll, pitch, yaw error, deg): before %.3f %.3f %.3f, "
                  "after %.3f %.3f %.3f\n",
                  told.x(), told.y(), told.z(), left.x(), left.y(), left.z());
    }
    size_t saved = 0;
    const std::string message =
        saveScanCloud(output, result.points, result.frames, {}, true, &saved);
    savePoses(trajectoryPathFor(output), result.path,
              "scanner trajectory corrected by optimize_trajectory from " +
                  std::filesystem::path(cloud_path).filename().string());
    std::cout << "\n" << message << "; the trajectory to " << trajectoryPathFor(output) << "\n";
    if (args.has("report")) {
      std::FILE* f = std::fopen(args.get("report").c_str(), "w");
      if (!f) throw std::runtime_error("cannot write the report '" + args.get("report") + "'");
      const std::string json = toJson(result);
      std::fwrite(json.data(), 1, json.size(), f);
      std::fclose(f);
    }
  } catch (const std::exception& e) {
    std::cerr << "optimize_trajectory: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
