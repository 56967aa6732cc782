// Benchmark (prints JSON; not a test): line extraction time for a 1920x1200 bgr8 frame holding
// one laser line, rendered by the simulator, single-threaded; beside it, in the same process, the
// baseline: a plain full-frame Steger (conversion and every filter over the whole image).
//   bench_extraction [--scene FILE] [--rig FILE] [--angle-deg A] [--runs N] [--no-baseline]
#include <algorithm>
#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "scanner/core/geometry.h"
#include "scanner/core/line_extraction.h"
#include "scanner/sim/renderer.h"
#include "tool_args.h"

int main(int argc, char** argv) {
  using namespace scanner;
  using Clock = std::chrono::steady_clock;
  const tools::ToolArgs args(
      argc, argv,
      "usage: bench_extraction [--scene FILE] [--rig FILE] [--angle-deg A] [--runs N] "
      "[--no-baseline]\n",
      {"no-baseline"}, {"scene", "rig", "angle-deg", "runs"});
  const std::string scene_path =
      args.get("scene", std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml");
  const std::string rig_path =
      args.get("rig", std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml");
  const double angle_deg = args.number("angle-deg", 30.0, -360.0, 360.0);
  const int runs = args.integer("runs", 200, 1, 1000000);
  const bool with_baseline = !args.has("no-baseline");  // off: profiling the extractor alone
  cv::setNumThreads(1);  // the figures are for one core
  try {
    sim::Renderer renderer(sim::loadScene(scene_path), sim::loadRig(rig_path));
    sim::FrameSpec frame;
    frame.joint_angle_rad = degToRad(angle_deg);
    frame.lasers_on = {renderer.rig().lasers.front().laser.id};
    const cv::Mat image = renderer.render(frame, sim::PixelFormat::kBgr8, 7);

    LineExtractorOptions options;
    const LineExtractor extractor(options);
    auto ms = [](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    std::vector<double> times, baseline;
    size_t points = 0, baseline_points = 0, regions = 0;
    for (int i = 0; i < runs; ++i) {
      const auto a = Clock::now();
      const LineDetections d = extractor.extract(image, "bgr8");
      times.push_back(ms(a, Clock::now()));
      points = d.points();
      regions = d.regions.size();
      // The baseline runs once for every tenth run, interleaved, so both see the same load.
      if (with_baseline && i % 10 == 0) {
        const auto b = Clock::now();
        const cv::Mat signal = laserSignal(image, "bgr8", options.segmentation.color);
        const LineDetections full = extractFullFrame(signal, options.steger);
        baseline.push_back(ms(b, Clock::now()));
        baseline_points = full.points();
      }
    }
    auto quantile = [](std::vector<double> v, double q) {
      std::sort(v.begin(), v.end());
      return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
    };
    if (baseline.empty()) baseline.push_back(0.0);
    const double median = quantile(times, 0.5), base = quantile(baseline, 0.5);
    std::cout << "{\"benchmark\": \"line_extraction\", \"image\": \"1920x1200 bgr8, one laser line "
                 "(simulator)\", \"threads\": 1, \"runs\": " << runs
              << ", \"median_ms\": " << median << ", \"p99_ms\": " << quantile(times, 0.99)
              << ", \"baseline_median_ms\": " << base << ", \"speedup\": " << base / median
              << ", \"points\": " << points << ", \"baseline_points\": " << baseline_points
              << ", \"regions\": " << regions << ", \"target_median_ms\": 5"
              << ", \"target_speedup\": 10}\n";
  } catch (const std::exception& e) {
    std::cerr << "bench_extraction: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
