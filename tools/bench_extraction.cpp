// Benchmark (prints JSON; not a test): line extraction time for a 1920x1200 bgr8 frame holding
// one laser line, rendered by the simulator, single-threaded; beside it, in the same process, the
// baseline: a plain full-frame Steger (conversion and every filter over the whole image); and the
// coded projector's extraction (coloured lines, decoding, pieces) of a frame with all 54 sheets
// over the paper's white block (sim_rig_coded.yaml, coded_white_block.yaml, the decoder options
// of coded_decoder_sim.yaml), and the same with Steger's ridges no fainter than the cross-line
// extractor's least.
//   bench_extraction [--scene FILE] [--rig FILE] [--angle-deg A] [--runs N] [--no-baseline]
//                    [--coded-runs N] [--no-coded]
#include <algorithm>
#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "scanner/core/coded_decoding.h"
#include "scanner/core/geometry.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "tool_args.h"

int main(int argc, char** argv) {
  using namespace scanner;
  using Clock = std::chrono::steady_clock;
  const tools::ToolArgs args(
      argc, argv,
      "usage: bench_extraction [--scene FILE] [--rig FILE] [--angle-deg A] [--runs N] "
      "[--no-baseline] [--coded-runs N] [--no-coded]\n",
      {"no-baseline", "no-coded"}, {"scene", "rig", "angle-deg", "runs", "coded-runs"});
  const std::string scene_path =
      args.get("scene", std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml");
  const std::string rig_path =
      args.get("rig", std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml");
  const double angle_deg = args.number("angle-deg", 30.0, -360.0, 360.0);
  const int runs = args.integer("runs", 200, 1, 1000000);
  const bool with_baseline = !args.has("no-baseline");  // off: profiling the extractor alone
  const bool with_coded = !args.has("no-coded");
  const int coded_runs = args.integer("coded-runs", 20, 1, 100000);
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
    // The coded projector's frame, in the same process.
    std::vector<double> coded_times, coded_strong_times;
    size_t coded_points = 0, coded_decoded = 0, coded_strong_points = 0;
    if (with_coded) {
      const std::string config = std::string(SCANNER_SOURCE_DIR) + "/config";
      const sim::Scene coded_scene = sim::loadScene(config + "/scenes/coded_white_block.yaml");
      const sim::RigConfig coded_rig = sim::loadRig(config + "/sim_rig_coded.yaml");
      const sim::Renderer coded_renderer(coded_scene, coded_rig);
      sim::FrameSpec coded_frame;
      coded_frame.joint_angle_rad = degToRad(6.0);  // the block in the middle of the pattern
      for (const sim::SimLaser& l : coded_rig.lasers) coded_frame.lasers_on.push_back(l.laser.id);
      const cv::Mat coded_image = coded_renderer.render(coded_frame, sim::PixelFormat::kBgr8, 11);
      const CodedLineExtractorOptions options =
          loadCodedLineExtractorOptions(config + "/coded_decoder_sim.yaml");
      const CodedProjector projector =
          codedProjectorOf(sim::trueCalibration(coded_rig, coded_scene.medium));
      // Beside it, the same frame with Steger's ridges no fainter than the cross-line's least
      // (the coded extraction's before it took ridges half as strong).
      CodedLineExtractorOptions strong = options;
      strong.extraction.steger.min_strength = StegerOptions().min_strength;
      const CodedLineExtractor coded(projector, options), coded_strong(projector, strong);
      for (int i = 0; i < coded_runs; ++i) {
        auto a = Clock::now();
        const LineDetections d = coded.extract(coded_image, "bgr8");
        coded_times.push_back(ms(a, Clock::now()));
        coded_points = d.points();
        coded_decoded = 0;
        for (size_t k = 0; k < d.lines.size(); ++k) {
          if (d.line_laser_ids[k] >= 0) coded_decoded += d.lines[k].points.size();
        }
        a = Clock::now();
        coded_strong_points = coded_strong.extract(coded_image, "bgr8").points();
        coded_strong_times.push_back(ms(a, Clock::now()));
      }
    }
    const double coded_min_strength = CodedExtractionOptions().steger.min_strength;
    if (coded_times.empty()) coded_times.push_back(0.0);
    if (coded_strong_times.empty()) coded_strong_times.push_back(0.0);
    std::cout << "{\"benchmark\": \"line_extraction\", \"image\": \"1920x1200 bgr8, one laser line "
                 "(simulator)\", \"threads\": 1, \"runs\": " << runs
              << ", \"median_ms\": " << median << ", \"p99_ms\": " << quantile(times, 0.99)
              << ", \"baseline_median_ms\": " << base << ", \"speedup\": " << base / median
              << ", \"points\": " << points << ", \"baseline_points\": " << baseline_points
              << ", \"regions\": " << regions << ", \"target_median_ms\": 5"
              << ", \"target_speedup\": 10"
              << ", \"coded_image\": \"1920x1200 bgr8, 54 sheets over the white block\""
              << ", \"coded_runs\": " << (with_coded ? coded_runs : 0)
              << ", \"coded_median_ms\": " << quantile(coded_times, 0.5)
              << ", \"coded_p99_ms\": " << quantile(coded_times, 0.99)
              << ", \"coded_points\": " << coded_points
              << ", \"coded_decoded_points\": " << coded_decoded
              << ", \"coded_min_strength\": " << coded_min_strength
              << ", \"coded_strength_2_median_ms\": " << quantile(coded_strong_times, 0.5)
              << ", \"coded_strength_2_points\": " << coded_strong_points << "}\n";
  } catch (const std::exception& e) {
    std::cerr << "bench_extraction: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
