// Benchmark (prints; not a test): the whole chain from image to accumulated points, in one
// process and one thread, as fast as it goes. Frames are pre-rendered by the simulator round a
// revolution (the lasers alternating, as the scanner fires them), then fed through line
// extraction, triangulation and accumulation over and over; it prints frames per second and the
// milliseconds of each stage. Beside it, in the same process, the baseline: OpenCV converting the
// same frames to grey, the least any consumer of a colour frame does.
//   bench_pipeline [--scene FILE] [--rig FILE] [--frames N] [--passes P]
// The nodelet version of the same measurement, with ROS in between: launch/bench_pipeline.launch.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/geometry.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/core/triangulation.h"
#include "scanner/sim/renderer.h"
#include "tool_args.h"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  using Clock = std::chrono::steady_clock;
  const tools::ToolArgs args(
      argc, argv, "usage: bench_pipeline [--scene FILE] [--rig FILE] [--frames N] [--passes P]\n",
      {}, {"scene", "rig", "frames", "passes"});
  const std::string scene_path =
      args.get("scene", std::string(SCANNER_SOURCE_DIR) + "/config/scenes/tank_clear.yaml");
  const std::string rig_path =
      args.get("rig", std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml");
  const int frames = args.integer("frames", 72, 2, 100000);
  const int passes = args.integer("passes", 5, 1, 1000);
  cv::setNumThreads(1);  // the figures are for one core
  try {
    const sim::Scene scene = sim::loadScene(scene_path);
    sim::Renderer renderer(scene, sim::loadRig(rig_path));
    const Calibration calibration = sim::trueCalibration(renderer.rig(), scene.medium);
    std::fprintf(stderr, "bench_pipeline: rendering %d frames round a revolution...\n", frames);
    std::vector<cv::Mat> images;
    std::vector<int> lasers;
    std::vector<double> angles;
    for (int i = 0; i < frames; ++i) {
      sim::FrameSpec spec;
      spec.joint_angle_rad = degToRad(360.0 * i / frames);
      const int laser = renderer.rig().lasers[i % renderer.rig().lasers.size()].laser.id;
      spec.lasers_on = {laser};
      images.push_back(renderer.render(spec, sim::PixelFormat::kBgr8, 100 + i));
      lasers.push_back(laser);
      angles.push_back(spec.joint_angle_rad);
    }

    const LineExtractor extractor{LineExtractorOptions()};
    const Triangulator triangulator(calibration, TriangulationOptions());
    AccumulatorOptions acc_options;
    acc_options.revolutions = 0;
    ScanAccumulator accumulator(acc_options);
    auto ms = [](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    std::vector<double> t_extract, t_triangulate, t_accumulate, t_total, t_baseline;
    size_t centres = 0, points = 0;
    TriangulationStats rejected;
    const auto wall0 = Clock::now();
    for (int pass = 0; pass < passes; ++pass) {
      for (int i = 0; i < frames; ++i) {
        const auto a = Clock::now();
        const LineDetections d = extractor.extract(images[i], "bgr8");
        const auto b = Clock::now();
        std::vector<LineCentre> c;
        for (const auto& line : d.lines) {
          for (const auto& p : line.points) c.push_back({p.u, p.v, p.strength, p.width});
        }
        std::vector<ScanPoint> frame_points;
        rejected += triangulator.triangulate(lasers[i], c, 1.0 + 0.05 * (pass * frames + i),
                                             &frame_points);
        const auto e = Clock::now();
        const double joint = angles[i] + 2 * kPi * pass;
        accumulator.addFrame(frame_points, rotationAboutZ(joint) * calibration.rotor_T_camera,
                             joint);
        const auto f = Clock::now();
        t_extract.push_back(ms(a, b));
        t_triangulate.push_back(ms(b, e));
        t_accumulate.push_back(ms(e, f));
        t_total.push_back(ms(a, f));
        centres += c.size();
        points += frame_points.size();
      }
    }
    const double wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
    for (int pass = 0; pass < passes; ++pass) {
      for (int i = 0; i < frames; ++i) {
        cv::Mat grey;
        const auto a = Clock::now();
        cv::cvtColor(images[i], grey, cv::COLOR_BGR2GRAY);
        t_baseline.push_back(ms(a, Clock::now()));
      }
    }
    const size_t n = t_total.size();
    std::printf("bench_pipeline: %zu frames (%d distinct, 1920x1200 bgr8), one thread\n", n, frames);
    std::printf("  stage              median ms   p95 ms\n");
    std::printf("  extraction         %9.2f %8.2f\n", median(t_extract), percentile(t_extract, 0.95));
    std::printf("  triangulation      %9.2f %8.2f\n", median(t_triangulate),
                percentile(t_triangulate, 0.95));
    std::printf("  accumulation       %9.2f %8.2f\n", median(t_accumulate),
                percentile(t_accumulate, 0.95));
    std::printf("  whole chain        %9.2f %8.2f\n", median(t_total), percentile(t_total, 0.95));
    std::printf("  baseline: cvtColor %9.2f %8.2f   (OpenCV, BGR to grey, same frames)\n",
                median(t_baseline), percentile(t_baseline, 0.95));
    std::printf("  sustained: %.1f frames/s over %.2f s (target 41); %.0f centres, %.0f points per "
                "frame; cloud %zu points\n",
                n / wall_s, wall_s, double(centres) / n, double(points) / n, accumulator.size());
    std::printf("  centres not triangulated: %lu grazing, %lu out of range, %lu behind, %lu outside "
                "the image\n",
                static_cast<unsigned long>(rejected.grazing),
                static_cast<unsigned long>(rejected.out_of_range),
                static_cast<unsigned long>(rejected.behind),
                static_cast<unsigned long>(rejected.outside_image));
  } catch (const std::exception& e) {
    std::cerr << "bench_pipeline: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
