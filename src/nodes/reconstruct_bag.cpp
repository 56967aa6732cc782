// reconstruct_bag: the cloud of a recorded scan, straight from the bag, as fast as the machine
// allows (include/scanner/ros/bag_reconstruction.h).
//   rosrun scanner reconstruct_bag BAG -o FILE.ply [--calibration FILE] [--threads N]
//          [--revolutions R] [--coded-config FILE]
// A calibration whose projector is coded decodes each line's sheet from its colours, with the
// decoder options of --coded-config (config/coded_decoder_sim.yaml for the simulator's).
// Writes FILE.ply and FILE.pcd. Exit status 0: done; 1: the bag was damaged or did not match the
// calibration (what came before is written); 2: nothing could be reconstructed.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include <opencv2/core/utility.hpp>
#include <ros/time.h>

#include "scanner/core/line_extraction_config.h"
#include "scanner/ros/bag_reconstruction.h"

namespace {

void usage() {
  std::cerr << "usage: reconstruct_bag BAG -o FILE.ply [--calibration FILE] [--threads N] "
               "[--revolutions R] [--coded-config FILE]\n";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  ros::Time::init();
  BagReconstructionOptions options;
  std::string output, coded_config;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "reconstruct_bag: " << a << " needs a value\n";
        usage();
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "-o" || a == "--output") output = value();
      else if (a == "--calibration") options.calibration_path = value();
      else if (a == "--threads") options.threads = std::max(1, std::stoi(value()));
      else if (a == "--revolutions") options.revolutions = std::stod(value());
      else if (a == "--coded-config") coded_config = value();
      else if (a == "-h" || a == "--help") { usage(); return 0; }
      else if (!a.empty() && a[0] == '-') {
        std::cerr << "reconstruct_bag: unknown option " << a << "\n";
        usage();
        return 2;
      } else if (options.bag_path.empty()) options.bag_path = a;
      else {
        std::cerr << "reconstruct_bag: one bag at a time (" << a << ")\n";
        return 2;
      }
    } catch (const std::exception&) {
      std::cerr << "reconstruct_bag: " << a << " needs a number\n";
      return 2;
    }
  }
  if (options.bag_path.empty() || output.empty()) {
    usage();
    return 2;
  }
  if (!coded_config.empty()) {
    try {
      options.coded = loadCodedLineExtractorOptions(coded_config);
    } catch (const std::exception& e) {
      std::cerr << "reconstruct_bag: " << e.what() << "\n";
      return 2;
    }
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
      std::fprintf(stderr, "\r[%s%s] %3d%% %lu/%lu frames", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(),
                   static_cast<int>(100 * done / total), static_cast<unsigned long>(done),
                   static_cast<unsigned long>(total));
    });
  } catch (const std::exception& e) {
    if (tty) std::fprintf(stderr, "\n");
    std::cerr << "reconstruct_bag: " << e.what() << "\n";
    return 2;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::fprintf(stderr, "\n");
  try {
    const std::filesystem::path parent = std::filesystem::path(output).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    savePly(output, r.points);
    std::filesystem::path pcd(output);
    pcd.replace_extension(".pcd");
    savePcd(pcd.string(), r.points);
  } catch (const std::exception& e) {
    std::cerr << "reconstruct_bag: " << e.what() << "\n";
    return 2;
  }
  std::printf("reconstruct_bag: %zu points from %lu frames (%lu without a known laser, %lu at a "
              "standstill, %lu before the encoder, %lu dropped) of %lu images, %s; written to %s\n",
              r.points.size(), static_cast<unsigned long>(r.frames),
              static_cast<unsigned long>(r.unknown_laser),
              static_cast<unsigned long>(r.standstill),
              static_cast<unsigned long>(r.before_encoder), static_cast<unsigned long>(r.dropped),
              static_cast<unsigned long>(r.images),
              r.complete ? "the requested revolutions complete" : "the scan is incomplete",
              output.c_str());
  std::printf("reconstruct_bag: %.2f s for a scan of %.2f s: %.1f times faster than real time "
              "(%d threads; reading the bag %.2f s, processing %.2f s)\n",
              wall_s, r.scan_duration_s, wall_s > 0 ? r.scan_duration_s / wall_s : 0.0,
              options.threads, r.read_s, r.process_s);
  if (!r.problem.empty()) {
    std::cerr << "reconstruct_bag: " << r.problem << "\n";
    return 1;
  }
  return 0;
}
