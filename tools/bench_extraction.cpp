// Benchmark (prints JSON; not a test): line extraction time for a 1920x1200 bgr8 frame holding
// one laser line, rendered by the simulator, single-threaded; beside it, in the same process, the
// baselines: a plain full-frame Steger (conversion and every filter over the whole image) and the
// per-row grey centroid most open-source scanners use (greyCentroidPeaks: cv::cvtColor to grey,
// the centre of mass around each row's brightest pixel), each with its accuracy against the
// line the simulator says the camera sees (the sheet's trace on the scene, projected: the
// distance of each centre to that curve, px); and the
// coded projector's extraction (coloured lines, decoding, pieces) of a frame with all 54 sheets
// over the paper's white block (sim_rig_coded.yaml, coded_white_block.yaml, the decoder options
// of coded_decoder_sim.yaml), and the same with Steger's ridges no fainter than the cross-line
// extractor's least.
//   bench_extraction [--scene FILE] [--rig FILE] [--angle-deg A] [--runs N] [--no-baseline]
//                    [--coded-runs N] [--no-coded]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "scanner/core/coded_decoding.h"
#include "../test/support/seen_laser_line.h"
#include "scanner/core/geometry.h"
#include "scanner/core/line_estimators_baseline.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "tool_args.h"

namespace {

using namespace scanner;

// The true line in the image: dense samples of the sheet's trace on the scene that the camera
// sees, projected, in the fan's order; consecutive samples under a pixel apart form the curve.
class TrueLine {
 public:
  TrueLine(const sim::Renderer& renderer, const sim::FrameSpec& frame, int laser_id) {
    for (const Point3& p : test_support::seenLaserLine(renderer, frame, laser_id, 40000)) {
      if (const auto px = renderer.camera().project(p)) samples_.emplace_back(px->x(), px->y());
    }
    for (size_t i = 0; i < samples_.size(); ++i) cells_[cellKey(samples_[i])].push_back(i);
  }
  size_t samples() const { return samples_.size(); }

  // Distance of a pixel position to the curve, px; infinity when no sample lies within 4 px.
  double distance(double u, double v) const {
    const cv::Point2d q(u, v);
    double best = std::numeric_limits<double>::infinity();
    const long cx = static_cast<long>(std::floor(u / kCell)), cy = static_cast<long>(std::floor(v / kCell));
    for (long y = cy - 1; y <= cy + 1; ++y) {
      for (long x = cx - 1; x <= cx + 1; ++x) {
        const auto it = cells_.find(key(x, y));
        if (it == cells_.end()) continue;
        for (size_t i : it->second) {
          best = std::min(best, cv::norm(samples_[i] - q));
          for (size_t j : {i - 1, i + 1}) {  // the segments either side (size_t wraps to huge)
            if (j < samples_.size() && cv::norm(samples_[j] - samples_[i]) < 1.0) {
              best = std::min(best, segmentDistance(q, samples_[i], samples_[j]));
            }
          }
        }
      }
    }
    return best;
  }

 private:
  static constexpr double kCell = 2.0;
  static long key(long x, long y) { return y * 100000 + x; }
  static long cellKey(const cv::Point2d& p) {
    return key(static_cast<long>(std::floor(p.x / kCell)), static_cast<long>(std::floor(p.y / kCell)));
  }
  static double segmentDistance(const cv::Point2d& q, const cv::Point2d& a, const cv::Point2d& b) {
    const cv::Point2d ab = b - a;
    const double t = std::clamp((q - a).dot(ab) / ab.dot(ab), 0.0, 1.0);
    return cv::norm(q - (a + t * ab));
  }
  std::vector<cv::Point2d> samples_;
  std::unordered_map<long, std::vector<size_t>> cells_;
};

// How far a set of centres lies from the true line: the RMS and the median of the distances of
// those within 1 px, and the share beyond 1 px (or farther than 4 px from any of it).
struct Accuracy {
  double rms_px = 0, median_px = 0, beyond_1px = 0;
};

Accuracy accuracyOf(const std::vector<LinePoint>& points, const TrueLine& truth) {
  std::vector<double> near;
  size_t far = 0;
  for (const LinePoint& p : points) {
    const double d = truth.distance(p.u, p.v);
    if (d <= 1.0) {
      near.push_back(d);
    } else {
      ++far;
    }
  }
  Accuracy a;
  if (points.empty()) return a;
  a.beyond_1px = static_cast<double>(far) / points.size();
  if (near.empty()) return a;
  double sum2 = 0;
  for (double d : near) sum2 += d * d;
  a.rms_px = std::sqrt(sum2 / near.size());
  std::nth_element(near.begin(), near.begin() + near.size() / 2, near.end());
  a.median_px = near[near.size() / 2];
  return a;
}

std::vector<LinePoint> allPoints(const LineDetections& d) {
  std::vector<LinePoint> all;
  for (const LinePolyline& l : d.lines) all.insert(all.end(), l.points.begin(), l.points.end());
  return all;
}

}  // namespace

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
    // The grey centroid scans across the line: along rows for a line nearer vertical.
    const LineDetections first = extractor.extract(image, "bgr8");
    double across_u = 0;
    for (const LinePoint& p : allPoints(first)) across_u += std::abs(p.normal_u);
    PeakEstimatorOptions centroid_options;
    centroid_options.axis = across_u * 2 >= static_cast<double>(first.points())
                                ? ScanAxis::kRows : ScanAxis::kColumns;
    centroid_options.min_peak = options.segmentation.min_signal;
    std::vector<double> times, baseline, centroid_times;
    std::vector<LinePoint> ours, full_frame, centroid;
    size_t regions = 0;
    for (int i = 0; i < runs; ++i) {
      auto a = Clock::now();
      const LineDetections d = extractor.extract(image, "bgr8");
      times.push_back(ms(a, Clock::now()));
      if (i == 0) ours = allPoints(d);
      regions = d.regions.size();
      a = Clock::now();
      const std::vector<LinePoint> c = greyCentroidPeaks(image, centroid_options);
      centroid_times.push_back(ms(a, Clock::now()));
      if (i == 0) centroid = c;
      // The baseline runs once for every tenth run, interleaved, so both see the same load.
      if (with_baseline && i % 10 == 0) {
        const auto b = Clock::now();
        const cv::Mat signal = laserSignal(image, "bgr8", options.segmentation.color);
        const LineDetections full = extractFullFrame(signal, options.steger);
        baseline.push_back(ms(b, Clock::now()));
        if (i == 0) full_frame = allPoints(full);
      }
    }
    const TrueLine truth(renderer, frame, frame.lasers_on.front());
    const Accuracy ours_accuracy = accuracyOf(ours, truth),
                   full_accuracy = accuracyOf(full_frame, truth),
                   centroid_accuracy = accuracyOf(centroid, truth);
    // The measure must be able to fail: the same centres a third of a pixel along their normals.
    std::vector<LinePoint> shifted = ours;
    for (LinePoint& p : shifted) {
      p.u += p.normal_u / 3.0f;
      p.v += p.normal_v / 3.0f;
    }
    const Accuracy shifted_accuracy = accuracyOf(shifted, truth);
    auto accuracyJson = [](const std::string& name, const Accuracy& a) {
      std::ostringstream o;
      o << ", \"" << name << "_rms_px\": " << a.rms_px << ", \"" << name
        << "_median_px\": " << a.median_px << ", \"" << name << "_beyond_1px\": " << a.beyond_1px;
      return o.str();
    };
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
              << ", \"centroid_median_ms\": " << quantile(centroid_times, 0.5)
              << ", \"centroid_axis\": \""
              << (centroid_options.axis == ScanAxis::kRows ? "rows" : "columns") << "\""
              << ", \"vs_centroid\": " << median / quantile(centroid_times, 0.5)
              << ", \"points\": " << ours.size() << ", \"baseline_points\": " << full_frame.size()
              << ", \"centroid_points\": " << centroid.size()
              << ", \"true_line_samples\": " << truth.samples()
              << accuracyJson("accuracy", ours_accuracy)
              << accuracyJson("baseline_accuracy", full_accuracy)
              << accuracyJson("centroid_accuracy", centroid_accuracy)
              << accuracyJson("shifted_third_px_accuracy", shifted_accuracy)
              << ", \"regions\": " << regions << ", \"target\": \"no slower than the centroid, "
              << "at least 10x the full-frame Steger\""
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
