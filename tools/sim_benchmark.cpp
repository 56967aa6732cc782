// Benchmark (prints JSON; not a test): milliseconds to render a full frame of a scene on one
// core, median over several frames spread over a revolution, with the sensor model apart. The
// lasers alternate one a frame, as the cross does; --all-lasers lights every laser of the rig in
// every frame, as the coded projector does. --reference renders each frame a second time with the
// sheets' backscatter traced by the reference (FrameSpec::reference_backscatter), timed beside
// it, and prints how far the two frames' electrons lie apart, against the shot noise.
//   sim_benchmark [--scene FILE] [--rig FILE] [--frames N] [--threads N] [--all-lasers]
//                 [--reference]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "scanner/core/geometry.h"
#include "scanner/sim/renderer.h"
#include "tool_args.h"

int main(int argc, char** argv) {
  using namespace scanner;
  using Clock = std::chrono::steady_clock;
  const tools::ToolArgs args(
      argc, argv, "usage: sim_benchmark [--scene FILE] [--rig FILE] [--frames N] [--threads T] "
      "[--all-lasers] [--reference]\n",
      {"all-lasers", "reference"}, {"scene", "rig", "frames", "threads"});
  const std::string scene_path =
      args.get("scene", std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml");
  const std::string rig_path =
      args.get("rig", std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml");
  const int frames = args.integer("frames", 24, 1, 100000);
  const int threads = args.integer("threads", 1, 1, 256);
  const bool all_lasers = args.has("all-lasers");
  const bool reference = args.has("reference");
  cv::setNumThreads(threads);
  try {
    const auto t0 = Clock::now();
    sim::Renderer renderer(sim::loadScene(scene_path), sim::loadRig(rig_path));
    const double setup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::vector<double> render_ms, sensor_ms, total_ms, baseline_ms, reference_ms;
    double max_diff_e = 0.0, max_diff_sigmas = 0.0;
    for (int i = 0; i < frames; ++i) {
      sim::FrameSpec frame;
      frame.joint_angle_rad = 2.0 * kPi * i / frames;
      if (all_lasers) {
        for (const auto& laser : renderer.rig().lasers) frame.lasers_on.push_back(laser.laser.id);
      } else {
        frame.lasers_on = {renderer.rig().lasers[i % renderer.rig().lasers.size()].laser.id};
      }
      const auto a = Clock::now();
      const cv::Mat electrons = renderer.renderElectrons(frame);
      const auto b = Clock::now();
      const cv::Mat image = renderer.applySensor(electrons, sim::PixelFormat::kBgr8, i);
      const auto c = Clock::now();
      render_ms.push_back(std::chrono::duration<double, std::milli>(b - a).count());
      sensor_ms.push_back(std::chrono::duration<double, std::milli>(c - b).count());
      total_ms.push_back(std::chrono::duration<double, std::milli>(c - a).count());
      if (reference) {
        sim::FrameSpec slow = frame;
        slow.reference_backscatter = true;
        const auto r0 = Clock::now();
        const cv::Mat expected = renderer.renderElectrons(slow);
        reference_ms.push_back(
            std::chrono::duration<double, std::milli>(Clock::now() - r0).count());
        for (int v = 0; v < expected.rows; ++v) {
          const float* x = expected.ptr<float>(v);
          const float* y = electrons.ptr<float>(v);
          for (int j = 0; j < expected.cols * expected.channels(); ++j) {
            const double diff = std::abs(static_cast<double>(y[j]) - x[j]);
            max_diff_e = std::max(max_diff_e, diff);
            max_diff_sigmas = std::max(max_diff_sigmas, diff / std::sqrt(std::max(1.0f, x[j])));
          }
        }
      }
      // Baseline, interleaved so that it sees the same machine load: OpenCV's own Gaussian
      // random fill of a frame-sized float image, the cheapest thing a noise model can be.
      cv::Mat noise_image(image.rows, image.cols, CV_32FC3);
      const auto d = Clock::now();
      cv::randn(noise_image, 0.0, 1.0);
      baseline_ms.push_back(
          std::chrono::duration<double, std::milli>(Clock::now() - d).count());
    }
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    auto minimum = [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); };
    const auto& cam = renderer.rig().camera;
    std::cout << "{\"benchmark\": \"sim_render_frame\", \"scene\": \"" << scene_path
              << "\", \"width\": " << cam.width << ", \"height\": " << cam.height
              << ", \"threads\": " << threads << ", \"frames\": " << frames
              << ", \"lasers_per_frame\": "
              << (all_lasers ? renderer.rig().lasers.size() : size_t{1})
              << ", \"setup_ms\": " << setup_ms
              << ", \"median_render_ms\": " << median(render_ms)
              << ", \"median_sensor_ms\": " << median(sensor_ms)
              << ", \"median_total_ms\": " << median(total_ms)
              << ", \"min_total_ms\": " << minimum(total_ms)
              << ", \"baseline_cv_randn_frame_ms\": " << median(baseline_ms);
    if (reference) {
      // The largest difference from the reference in any pixel and channel: in electrons, and
      // in units of that pixel's shot noise (the square root of its electrons).
      std::cout << ", \"median_reference_render_ms\": " << median(reference_ms)
                << ", \"max_diff_from_reference_e\": " << max_diff_e
                << ", \"max_diff_from_reference_shot_sigmas\": " << max_diff_sigmas;
    }
    // Issue 20's targets on one core: a cross-line frame in 60 ms, a coded one in 1 s.
    std::cout << ", \"target_total_ms\": " << (all_lasers ? 1000 : 60) << "}\n";
  } catch (const std::exception& e) {
    std::cerr << "sim_benchmark: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
