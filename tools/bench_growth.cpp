// Benchmark (prints JSON; not a test): how the accumulator's cost grows with the work. Frames of
// a real scan's size (--points per frame, default 1,600, about a default frame's) round the rotor
// at one frame per degree: each a vertical line on a wall 2 m out (a ripple of 0.1 m along it),
// with 0.5 mm of noise drawn anew every revolution, as a scanner sees the same surfaces again.
// For 1, 3 and 10 revolutions (--revolutions LIST), with the voxel filter off and at --voxel-m
// (default 2 mm), each in a process of its own (so that one run's freed memory does not hide
// the next one's): the time per frame of ScanAccumulator::addFrame (median and p99, one core),
// the resident memory after the frames (less before), the points kept, the snapshot into one
// vector, and the save (saveScanCloud: binary PLY, PCD and the frames file, no outlier filter)
// into --dir. The last line extrapolates the memory of a 50-million-point scan from the bytes
// per kept point.
//   bench_growth [--points N] [--revolutions 1,3,10] [--voxel-m V] [--dir DIR]
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "scanner/core/cloud_filters.h"
#include "scanner/core/scan_accumulator.h"
#include "tool_args.h"

namespace {

using namespace scanner;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point a) {
  return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
}

// Resident memory of this process, bytes (/proc/self/statm).
double residentBytes() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  statm >> pages_total >> pages_resident;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE));
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

// One configuration, in this process; its figures as one JSON object.
std::string runOne(int points_per_frame, int revolutions, double voxel_m, const std::string& dir) {
  constexpr int kFramesPerRevolution = 360;
  constexpr double kPi = 3.14159265358979323846;
  // The camera looks out horizontally from 0.1 m off the rotor's axis (camera_optical: x right,
  // y down, z forward; the base's z up).
  Rigid3 rotor_T_camera = Rigid3::Identity();
  rotor_T_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  rotor_T_camera.translation() = Vector3(0.1, 0.0, 0.0);
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 0.0005);
  AccumulatorOptions options;
  options.voxel_m = voxel_m;
  options.revolutions = 0;  // never complete: every frame is offered
  ScanAccumulator accumulator(options);
  std::vector<ScanPoint> frame(static_cast<size_t>(points_per_frame));
  std::vector<double> add_ms;
  add_ms.reserve(static_cast<size_t>(revolutions) * kFramesPerRevolution);
  const double resident_before = residentBytes();
  for (int k = 0; k < revolutions * kFramesPerRevolution; ++k) {
    const double angle = 2.0 * kPi * k / kFramesPerRevolution;
    for (int i = 0; i < points_per_frame; ++i) {
      const double y = -1.0 + 2.0 * i / (points_per_frame - 1);
      ScanPoint& p = frame[static_cast<size_t>(i)];
      p.x = static_cast<float>(noise(random));
      p.y = static_cast<float>(y + noise(random));
      p.z = static_cast<float>(2.0 + 0.1 * std::sin(5.0 * y + 3.0 * angle) + noise(random));
      p.intensity = 40.0f;
      p.quality = 0.9f;
      p.laser_id = k % 2;
      p.time = 0.05 * k;
    }
    const Rigid3 base_T_camera =
        Rigid3(Eigen::AngleAxisd(angle, Vector3::UnitZ())) * rotor_T_camera;
    const auto a = Clock::now();
    accumulator.addFrame(frame, base_T_camera, angle);
    add_ms.push_back(msSince(a));
  }
  const double resident_after = residentBytes();
  auto a = Clock::now();
  std::vector<ScanPoint> cloud = accumulator.snapshot().flatten();
  const double snapshot_ms = msSince(a);
  const double resident_with_copy = residentBytes();
  const std::string path = dir + "/growth_" + std::to_string(revolutions) + "_" +
                           (voxel_m > 0 ? "voxel" : "all") + ".ply";
  a = Clock::now();
  saveScanCloud(path, std::move(cloud), accumulator.frames(), OutlierFilterOptions(), true);
  const double save_ms = msSince(a);
  const double file_bytes = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
  std::filesystem::remove(pcdPathFor(path));
  std::ostringstream o;
  const double kept = static_cast<double>(accumulator.size());
  o << "{\"revolutions\": " << revolutions << ", \"voxel_m\": " << voxel_m
    << ", \"frames\": " << add_ms.size() << ", \"points_offered\": "
    << static_cast<double>(add_ms.size()) * points_per_frame << ", \"points_kept\": " << kept
    << ", \"add_frame_median_ms\": " << quantile(add_ms, 0.5)
    << ", \"add_frame_p99_ms\": " << quantile(add_ms, 0.99)
    << ", \"last_revolution_median_ms\": "
    << quantile(std::vector<double>(add_ms.end() - kFramesPerRevolution, add_ms.end()), 0.5)
    << ", \"resident_growth_mb\": " << (resident_after - resident_before) / 1e6
    << ", \"bytes_per_kept_point\": " << (resident_after - resident_before) / std::max(1.0, kept)
    << ", \"snapshot_ms\": " << snapshot_ms
    << ", \"resident_with_copy_mb\": " << (resident_with_copy - resident_before) / 1e6
    << ", \"save_ms\": " << save_ms << ", \"ply_mb\": " << file_bytes / 1e6 << "}";
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  const tools::ToolArgs args(
      argc, argv,
      "usage: bench_growth [--points N] [--revolutions 1,3,10] [--voxel-m V] [--dir DIR]\n", {},
      {"points", "revolutions", "voxel-m", "dir"});
  const int points = args.integer("points", 1600, 10, 100000);
  const double voxel_m = args.number("voxel-m", 0.002, 1e-4, 1.0);
  const std::string dir = args.get("dir", std::filesystem::temp_directory_path().string());
  std::vector<int> revolutions;
  std::stringstream list(args.get("revolutions", std::string("1,3,10")));
  for (std::string item; std::getline(list, item, ',');) {
    const int n = std::atoi(item.c_str());
    if (n < 1 || n > 1000) {
      std::cerr << "bench_growth: --revolutions takes counts from 1 to 1000, not '" << item
                << "'\n";
      return 2;
    }
    revolutions.push_back(n);
  }
  std::vector<std::string> results;
  for (const int n : revolutions) {
    for (const double voxel : {0.0, voxel_m}) {
      // A child per configuration: its memory figures are its own.
      int pipe_fd[2];
      if (pipe(pipe_fd) != 0) return 1;
      const pid_t child = fork();
      if (child == 0) {
        close(pipe_fd[0]);
        std::string line;
        try {
          line = runOne(points, n, voxel, dir);
        } catch (const std::exception& e) {
          line = std::string("{\"error\": \"") + e.what() + "\"}";
        }
        const ssize_t written = write(pipe_fd[1], line.data(), line.size());
        _exit(written == static_cast<ssize_t>(line.size()) ? 0 : 1);
      }
      close(pipe_fd[1]);
      std::string line;
      char buffer[4096];
      for (ssize_t r; (r = read(pipe_fd[0], buffer, sizeof(buffer))) > 0;) line.append(buffer, r);
      close(pipe_fd[0]);
      int status = 0;
      waitpid(child, &status, 0);
      std::cout << line << "\n" << std::flush;
      results.push_back(line);
    }
  }
  // The memory of a 50-million-point scan, from the largest run that kept every point: the
  // cloud as it grows, and at the save the copy beside it.
  auto field = [](const std::string& line, const std::string& name) {
    const size_t at = line.find("\"" + name + "\": ");
    return at == std::string::npos ? 0.0 : std::atof(line.c_str() + at + name.size() + 4);
  };
  for (auto it = results.rbegin(); it != results.rend(); ++it) {
    if (field(*it, "voxel_m") != 0.0 || field(*it, "points_kept") <= 0) continue;
    const double per_point = field(*it, "bytes_per_kept_point");
    const double copy_per_point =
        field(*it, "resident_with_copy_mb") * 1e6 / field(*it, "points_kept");
    std::cout << "{\"fifty_million_points\": {\"from_revolutions\": "
              << field(*it, "revolutions") << ", \"bytes_per_point\": " << per_point
              << ", \"scan_gb\": " << 50e6 * per_point / 1e9
              << ", \"at_save_gb\": " << 50e6 * copy_per_point / 1e9 << "}}\n";
    break;
  }
  return 0;
}
