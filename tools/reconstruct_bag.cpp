// reconstruct_bag: the cloud of a recorded scan, straight from the bag, as fast as the machine
// allows (include/scanner/ros/bag_reconstruction.h), with the settings and calibration the scan
// recorded unless told otherwise.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

#include <opencv2/core/utility.hpp>
#include <ros/time.h>

#include "scanner/core/cloud_files.h"
#include "scanner/core/cloud_filters.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/ros/bag_reconstruction.h"
#include "tool_args.h"

namespace {

const char* kUsage =
    "usage: reconstruct_bag BAG -o FILE.{ply,las,pcd} [--calibration FILE] [--threads N]\n"
    "         [--set STAGE.KEY=VALUE ...] [--settings STAGE=FILE.yaml ...]\n"
    "         [--revolutions R] [--coded-config FILE] [--mount FILE]\n"
    "  Rebuilds the cloud of a scan from its bag: FILE in the format its extension names, and\n"
    "  FILE.pcd beside it. Each stage starts from\n"
    "  the settings the scan recorded (the defaults for a bag recorded before they were), and\n"
    "  any of them may be overridden; what differs from the recording is printed.\n"
    "  STAGE: line_extractor, triangulator or accumulator; KEY: the node's parameter name\n"
    "  (e.g. --set line_extractor.min_signal=10, --set accumulator.voxel_m=0.002).\n"
    "  --settings STAGE=FILE: a YAML map of some of a stage's keys.\n"
    "  --revolutions R: the same as --set accumulator.revolutions=R.\n"
    "  --coded-config FILE: a coded decoder's options (config/coded_decoder_sim.yaml) over the\n"
    "  line extractor's.\n"
    "  A mobile scan's bag (mobile_scan.launch record:=BAG) is placed in the world frame from\n"
    "  the navigation it recorded (/nav/odometry) and its mount (/tf_static; --mount FILE\n"
    "  instead); the trajectory is written beside the cloud (FILE.trajectory.csv).\n"
    "  Exit status 0: done; 1: the bag was damaged or did not match the calibration (what came\n"
    "  before is written); 2: nothing could be reconstructed.\n";

// The stage a --set or --settings names; fails on any other.
std::vector<scanner::SettingsLayer>* stageOf(const scanner::tools::ToolArgs& args,
                                             scanner::BagReconstructionOptions* o,
                                             const std::string& stage) {
  if (stage == "line_extractor") return &o->line_extractor;
  if (stage == "triangulator") return &o->triangulator;
  if (stage == "accumulator") return &o->accumulator;
  args.fail("unknown stage '" + stage + "'; use line_extractor, triangulator or accumulator");
}

void printStage(const char* name, const std::string& description) {
  std::printf("reconstruct_bag: %s settings: %s\n", name, description.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  ros::Time::init();
  const tools::ToolArgs args(argc, argv, kUsage, {},
                             {"output", "calibration", "threads", "revolutions", "coded-config",
                              "set", "settings", "mount"},
                             {{"-o", "output"}});
  if (args.positional().size() != 1) args.fail("give one bag");
  BagReconstructionOptions options;
  options.bag_path = args.positional()[0];
  const std::string output = args.get("output");
  options.calibration_path = args.get("calibration", "");
  options.mount_path = args.get("mount", "");
  options.threads = args.integer("threads", options.threads, 1, 64);
  try {
    // Before the bag is read: a name the cloud cannot be written under says so at once.
    prepareCloudOutput(output, "the cloud");
    if (args.has("coded-config")) {
      const std::string file = args.get("coded-config");
      options.line_extractor.push_back({readTextFile(file, "coded line extractor file"), file});
    }
    for (const std::string& entry : args.all("settings")) {
      const size_t eq = entry.find('=');
      if (eq == std::string::npos) args.fail("--settings takes STAGE=FILE, not " + entry);
      const std::string file = entry.substr(eq + 1);
      stageOf(args, &options, entry.substr(0, eq))
          ->push_back({readTextFile(file, "settings file"), file});
    }
    for (const std::string& entry : args.all("set")) {
      const size_t dot = entry.find('.'), eq = entry.find('=');
      if (dot == std::string::npos || eq == std::string::npos || eq < dot) {
        args.fail("--set takes STAGE.KEY=VALUE, not " + entry);
      }
      stageOf(args, &options, entry.substr(0, dot))
          ->push_back({entry.substr(dot + 1, eq - dot - 1) + ": " + entry.substr(eq + 1),
                       "--set " + entry});
    }
    if (args.has("revolutions")) {
      options.accumulator.push_back(
          {"revolutions: " + args.get("revolutions"), "--revolutions " + args.get("revolutions")});
    }
  } catch (const std::exception& e) {
    std::cerr << "reconstruct_bag: " << e.what() << "\n";
    return 2;
  }

  cv::setNumThreads(1);  // the threads are ours, one frame each
  const bool tty = isatty(STDERR_FILENO);
  const auto t0 = std::chrono::steady_clock::now();
  BagReconstructionResult r;
  try {
    r = reconstructBag(options, [&](uint64_t done, uint64_t total) {
      if (!tty || total == 0) return;
      const int width = 40;
      const int filled = static_cast<int>(width * std::min<uint64_t>(done, total) / total);
      std::fprintf(stderr, "\r[%s%s] %3d%%", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), static_cast<int>(100 * done / total));
    });
  } catch (const std::exception& e) {
    if (tty) std::fprintf(stderr, "\n");
    std::cerr << "reconstruct_bag: " << e.what() << "\n";
    return 2;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::fprintf(stderr, "\n");
  std::printf("reconstruct_bag: calibration %s\n", r.calibration_origin.c_str());
  printStage("line extractor", describeSettings(r.line_extractor));
  printStage("triangulator", describeSettings(r.triangulator));
  printStage("accumulator", describeSettings(r.accumulator));
  for (const std::string& note : r.notes) std::printf("reconstruct_bag: note: %s\n", note.c_str());
  if (r.mobile) {
    std::printf("reconstruct_bag: mobile, in %s: the mount %s; %lu navigation samples (%lu gaps, "
                "%lu jumps, %lu backwards in time); frames %lu before the navigation, %lu late, "
                "%lu in a navigation fault\n",
                r.accumulator.settings.world_frame.c_str(), r.mount_origin.c_str(),
                static_cast<unsigned long>(r.navigation_samples),
                static_cast<unsigned long>(r.navigation.gaps),
                static_cast<unsigned long>(r.navigation.jumps),
                static_cast<unsigned long>(r.navigation.backwards),
                static_cast<unsigned long>(r.before_navigation),
                static_cast<unsigned long>(r.navigation_late),
                static_cast<unsigned long>(r.navigation_fault));
  }
  try {
    saveScanCloud(output, r.points, r.placed, r.accumulator.settings.outliers, true);
    if (r.mobile) {
      savePoses(trajectoryPathFor(output), r.path,
                "scanner trajectory of " + output + ": the pose of scanner_base in " +
                    r.accumulator.settings.world_frame + " at each frame, rebuilt from " +
                    options.bag_path);
    }
  } catch (const std::exception& e) {
    std::cerr << "reconstruct_bag: " << e.what() << "\n";
    return 2;
  }
  std::printf("reconstruct_bag: %zu points from %lu frames (%lu without a known laser, %lu at a "
              "standstill, %lu before the encoder, %lu dropped) of %lu images, %s; written to %s (its frames to %s)\n",
              r.points.size(), static_cast<unsigned long>(r.frames),
              static_cast<unsigned long>(r.unknown_laser),
              static_cast<unsigned long>(r.standstill),
              static_cast<unsigned long>(r.before_encoder), static_cast<unsigned long>(r.dropped),
              static_cast<unsigned long>(r.images),
              r.mobile     ? "a mobile scan"
              : r.complete ? "the requested revolutions complete"
                           : "the scan is incomplete",
              output.c_str(), framesPathFor(output).c_str());
  std::printf("reconstruct_bag: %.2f s for a scan of %.2f s: %.1f times faster than real time "
              "(%d threads; waiting for the bag %.2f s, processing %.2f s)\n",
              wall_s, r.scan_duration_s, wall_s > 0 ? r.scan_duration_s / wall_s : 0.0,
              options.threads, r.read_s, r.process_s);
  if (!r.problem.empty()) {
    std::cerr << "reconstruct_bag: " << r.problem << "\n";
    return 1;
  }
  return 0;
}
