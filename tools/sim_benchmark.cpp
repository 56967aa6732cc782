// Benchmark (prints JSON; not a test): milliseconds to render a full frame of a scene on one
// core, median over several frames spread over a revolution, with the sensor model apart.
//   sim_benchmark [--scene FILE] [--rig FILE] [--frames N] [--threads N]
#include <algorithm>
#include <chrono>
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
      argc, argv, "usage: sim_benchmark [--scene FILE] [--rig FILE] [--frames N] [--threads T]\n",
      {}, {"scene", "rig", "frames", "threads"});
  const std::string scene_path =
      args.get("scene", std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml");
  const std::string rig_path =
      args.get("rig", std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml");
  const int frames = args.integer("frames", 24, 1, 100000);
  const int threads = args.integer("threads", 1, 1, 256);
  cv::setNumThreads(threads);
  try {
    const auto t0 = Clock::now();
    sim::Renderer renderer(sim::loadScene(scene_path), sim::loadRig(rig_path));
    const double setup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::vector<double> render_ms, sensor_ms, total_ms, baseline_ms;
    for (int i = 0; i < frames; ++i) {
      sim::FrameSpec frame;
      frame.joint_angle_rad = 2.0 * kPi * i / frames;
      frame.lasers_on = {i % 2};
      const auto a = Clock::now();
      const cv::Mat electrons = renderer.renderElectrons(frame);
      const auto b = Clock::now();
      const cv::Mat image = renderer.applySensor(electrons, sim::PixelFormat::kBgr8, i);
      const auto c = Clock::now();
      render_ms.push_back(std::chrono::duration<double, std::milli>(b - a).count());
      sensor_ms.push_back(std::chrono::duration<double, std::milli>(c - b).count());
      total_ms.push_back(std::chrono::duration<double, std::milli>(c - a).count());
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
              << ", \"setup_ms\": " << setup_ms
              << ", \"median_render_ms\": " << median(render_ms)
              << ", \"median_sensor_ms\": " << median(sensor_ms)
              << ", \"median_total_ms\": " << median(total_ms)
              << ", \"min_total_ms\": " << minimum(total_ms)
              << ", \"baseline_cv_randn_frame_ms\": " << median(baseline_ms)
              << ", \"target_total_ms\": 150}\n";
  } catch (const std::exception& e) {
    std::cerr << "sim_benchmark: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
