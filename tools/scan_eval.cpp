// Measures a scanned cloud against the scene it was scanned from: per object the distance of its
// points to the surface their camera saw, the points on a surface it did not see there, and the
// fraction of its visible surface the cloud covers; the same pooled by range, and the outliers.
//   scan_eval --cloud FILE.ply --scene SCENE.yaml [--rig RIG.yaml] [--frames FILE | --nearest]
//             [--no-coverage] [--json] [--outlier-mm 10] [--wrong-surface-mm 3]
//             [--coverage-step-deg 2] [--coverage-radius-mm 20] [--blocks BOARD]
// The frames file saved beside the cloud (FILE.frames.csv) traces each point to its frame and
// camera ray; without one (or with --nearest) points are scored against the nearest surface,
// which a point on a hidden surface fools, and the report says so.
// --blocks measures every box of the scene whose name ends in _block as the coded-projector
// paper did (points, length, width, depth, against the board it stands on), from the points
// scored on the block and the board.
// The cloud is in scanner_base, metres (what the accumulator saves). Exit status: 0 on success,
// 2 for bad options or input (nothing is reported), 1 for anything else that fails.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanner/core/cloud_files.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/scan_frames.h"
#include "scanner/core/trajectory_optimization.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"
#include "tool_args.h"

namespace {

constexpr const char* kUsage =
    "usage: scan_eval --cloud FILE.ply --scene SCENE.yaml [--rig RIG.yaml]\n"
    "                 [--frames FILE | --nearest] [--no-coverage] [--json] [--outlier-mm MM]\n"
    "                 [--wrong-surface-mm MM] [--footprint-px PX] [--coverage-step-deg DEG]\n"
    "                 [--coverage-radius-mm MM] [--blocks BOARD]\n"
    "                 [--true-path FILE [--path FILE] [--align]]\n"
    "  --cloud FILE             the scanned cloud, PLY in scanner_base metres\n"
    "  --scene FILE             the scene it was scanned from (config/scenes/*.yaml)\n"
    "  --rig FILE               the rig the scan used: its camera and joint (default\n"
    "                           config/sim_rig.yaml)\n"
    "  --frames FILE            the cloud's frames (default: FILE.frames.csv beside the\n"
    "                           cloud, when there): score each point against the surface its\n"
    "                           camera saw\n"
    "  --nearest                score each point against the nearest true surface instead\n"
    "  --no-coverage            skip the coverage ray casting\n"
    "  --json                   a JSON document on stdout instead of the tables\n"
    "  --outlier-mm MM          points farther than this from their surface are outliers (10)\n"
    "  --wrong-surface-mm MM    a point farther than this from what its camera saw, and within\n"
    "                           it of another surface, is on a wrong surface (3)\n"
    "  --footprint-px PX        what a pixel saw lies within this of its centre: a point off\n"
    "                           its own ray's surface is scored against the rays this far to\n"
    "                           either side (an occluding edge within the pixel; 0.5; 0: off)\n"
    "  --coverage-step-deg DEG  joint angle step of the visibility ray casting (2)\n"
    "  --coverage-radius-mm MM  a visible sample is covered by a point of its object within\n"
    "                           this distance (20)\n"
    "  --true-path FILE         a mobile scan: where the scanner's base truly stood at each\n"
    "                           frame (the simulator's truth_dir/base_truth.csv); each point's\n"
    "                           pixel is found from where it was placed, its ray traced from\n"
    "                           there, so the navigation's error counts (no coverage)\n"
    "  --path FILE              the poses the cloud was placed with (default: FILE.trajectory.csv\n"
    "                           beside the cloud)\n"
    "  --align                  with --true-path: first move the cloud by the rigid transform\n"
    "                           that fits its path best onto the true one (what the overlap\n"
    "                           cannot see taken out: the scan's shape is scored)\n"
    "  --blocks BOARD           also measure each box named *_block standing on the object\n"
    "                           BOARD: points, length, width, depth (the coded-projector\n"
    "                           paper's table)\n";

// Thrown for a bad command line or input: the message names the option or file and the fix.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Arguments {
  std::string cloud, scene;
  std::string rig = std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml";
  bool json = false, nearest = false, align = false;
  std::string frames;        // --frames, or the cloud's when it has one
  std::string blocks_board;  // --blocks
  std::string true_path, path;  // --true-path, --path
  scanner::sim::EvaluationOptions options;
};

Arguments parseArguments(int argc, char** argv) {
  const scanner::tools::ToolArgs args(
      argc, argv, kUsage, {"no-coverage", "json", "nearest", "align"},
      {"cloud", "scene", "rig", "frames", "blocks", "outlier-mm", "wrong-surface-mm", "footprint-px",
       "coverage-step-deg", "coverage-radius-mm", "true-path", "path"});
  Arguments a;
  a.cloud = args.get("cloud");
  a.scene = args.get("scene");
  a.rig = args.get("rig", a.rig);
  a.options.coverage = !args.has("no-coverage");
  a.json = args.has("json");
  a.nearest = args.has("nearest");
  if (a.nearest && args.has("frames")) args.fail("--frames and --nearest exclude each other");
  a.frames = args.get("frames", a.frames);
  if (a.frames.empty() && !a.nearest &&
      std::filesystem::is_regular_file(scanner::framesPathFor(a.cloud))) {
    a.frames = scanner::framesPathFor(a.cloud);
  }
  a.blocks_board = args.get("blocks", a.blocks_board);
  a.true_path = args.get("true-path", a.true_path);
  a.path = args.get("path", a.path);
  a.align = args.has("align");
  if (a.align && !args.has("true-path")) args.fail("--align needs --true-path");
  if (!a.true_path.empty()) {
    if (a.nearest) args.fail("--true-path scores by sight: it excludes --nearest");
    if (a.path.empty()) a.path = scanner::trajectoryPathFor(a.cloud);
    a.options.coverage = false;
  } else if (!a.path.empty()) {
    args.fail("--path is the placed poses of a mobile scan: give --true-path with it");
  }
  a.options.outlier_mm = args.number("outlier-mm", a.options.outlier_mm);
  a.options.wrong_surface_mm =
      args.number("wrong-surface-mm", std::min(a.options.wrong_surface_mm, a.options.outlier_mm));
  a.options.footprint_px = args.number("footprint-px", a.options.footprint_px);
  a.options.coverage_step_deg = args.number("coverage-step-deg", a.options.coverage_step_deg);
  a.options.coverage_radius_mm = args.number("coverage-radius-mm", a.options.coverage_radius_mm);
  try {
    scanner::sim::validate(a.options);
  } catch (const std::invalid_argument& e) {
    args.fail(e.what());
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const Arguments args = parseArguments(argc, argv);

  std::vector<ScanPoint> cloud;
  sim::Scene scene;
  sim::RigConfig rig;
  std::vector<PlacedFrame> frames;
  std::optional<sim::MovingBase> moving;
  const bool need_rig = args.options.coverage || !args.frames.empty();
  try {
    if (!std::filesystem::is_regular_file(args.cloud)) {
      throw InputError("no cloud file '" + args.cloud +
                       "'; give the PLY the accumulator saved with --cloud");
    }
    try {
      cloud = loadCloud(args.cloud);
    } catch (const std::runtime_error& e) {
      throw InputError(std::string(e.what()) +
                       "; --cloud needs a PLY with float or double x y z vertices");
    }
    if (cloud.empty()) {
      throw InputError("cloud '" + args.cloud +
                       "' has no points; check that the scan produced any (is the laser seen?)");
    }
    try {
      scene = sim::loadScene(args.scene);
    } catch (const ConfigError& e) {
      throw InputError(std::string(e.what()) + " (--scene)");
    }
    if (need_rig) {
      try {
        rig = sim::loadRig(args.rig);
      } catch (const ConfigError& e) {
        throw InputError(std::string(e.what()) + " (--rig)");
      }
    }
    if (!args.frames.empty()) {
      try {
        frames = loadFrames(args.frames);
      } catch (const std::runtime_error& e) {
        throw InputError(std::string(e.what()) + " (--frames; or --nearest to score without)");
      }
    }
    if (!args.true_path.empty()) {
      if (args.frames.empty()) {
        throw InputError("--true-path needs the cloud's frames file (FILE.frames.csv, or --frames)");
      }
      moving.emplace();
      try {
        moving->placed = loadPoses(args.path);
      } catch (const std::runtime_error& e) {
        throw InputError(std::string(e.what()) + " (--path: the trajectory saved beside the cloud)");
      }
      try {
        moving->truth = loadPoses(args.true_path);
      } catch (const std::runtime_error& e) {
        throw InputError(std::string(e.what()) + " (--true-path)");
      }
      if (args.align) {
        Rigid3 fit;
        try {
          fit = alignPath(moving->placed, moving->truth);
        } catch (const std::invalid_argument& e) {
          throw InputError(std::string(e.what()) + " (--true-path: not this scan's truth?)");
        }
        for (PathPose& p : moving->placed) p.world_T_base = fit * p.world_T_base;
        for (PlacedFrame& f : frames) f.base_T_camera = fit * f.base_T_camera;
        for (ScanPoint& p : cloud) {
          const Point3 q = fit * Point3(p.x, p.y, p.z);
          p.x = static_cast<float>(q.x());
          p.y = static_cast<float>(q.y());
          p.z = static_cast<float>(q.z());
        }
      }
    }
  } catch (const InputError& e) {
    std::cerr << "scan_eval: " << e.what() << "\n";
    return 2;
  }

  try {
    const auto start = std::chrono::steady_clock::now();
    sim::ScanEvaluation evaluation;
    try {
      evaluation = sim::evaluateScan(scene, need_rig ? &rig : nullptr, cloud, args.options,
                                     args.frames.empty() ? nullptr : &frames,
                                     moving ? &*moving : nullptr);
    } catch (const std::invalid_argument& e) {
      throw InputError(e.what());
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (args.json) {
      std::cout << sim::toJson(evaluation);
    } else {
      std::cout << "Cloud " << args.cloud << " against scene " << args.scene;
      if (!args.frames.empty()) std::cout << ", its frames " << args.frames;
      if (moving) std::cout << ", placed by " << args.path << ", truly at " << args.true_path;
      if (args.align) std::cout << " (rigidly aligned onto it first)";
      std::cout << "\n\n"
                << sim::toTable(evaluation);
    }
    if (!args.blocks_board.empty()) {
      const sim::SceneObject* board = nullptr;
      for (const sim::SceneObject& o : scene.objects) {
        if (o.name == args.blocks_board) board = &o;
      }
      if (!board) throw InputError("--blocks: the scene has no object '" + args.blocks_board + "'");
      // The points scored on some surface: scored by sight, none its camera did not see there.
      std::vector<Point3> points;
      for (size_t i = 0; i < cloud.size(); ++i) {
        if (evaluation.verdicts[i] >= 0 || !evaluation.scored_by_sight) {
          points.emplace_back(cloud[i].x, cloud[i].y, cloud[i].z);
        }
      }
      std::printf("\nBlocks on %s (the coded-projector paper's measures; errors against the "
                  "true size)\n%-14s %8s %18s %18s %18s\n", args.blocks_board.c_str(), "block",
                  "points", "length mm", "width mm", "depth mm");
      for (const sim::SceneObject& o : scene.objects) {
        const std::string suffix = "_block";
        if (o.type != sim::SceneObject::Type::kBox || o.name.size() < suffix.size() ||
            o.name.compare(o.name.size() - suffix.size(), suffix.size(), suffix) != 0) {
          continue;
        }
        const sim::BlockMeasurement m = sim::measureBlock(o, *board, points);
        std::vector<double> size = {o.size.x(), o.size.y(), o.size.z()};
        std::sort(size.begin(), size.end());
        auto cell = [](double measured, double truth, bool known) {
          char text[64];
          if (!known) return std::string("-");
          std::snprintf(text, sizeof(text), "%.1f (%+.1f)", measured * 1e3,
                        (measured - truth) * 1e3);
          return std::string(text);
        };
        std::printf("%-14s %8zu %18s %18s %18s\n", o.name.c_str(), m.points,
                    cell(m.length_m, size[2], m.points > 0).c_str(),
                    cell(m.width_m, size[1], m.points > 0).c_str(),
                    cell(m.depth_m, size[0], m.has_depth).c_str());
      }
    }
    std::cout.flush();  // the tables before the timing when both go to a terminal
    std::cerr << "scan_eval: evaluated " << cloud.size() << " points in " << seconds << " s\n";
  } catch (const InputError& e) {
    std::cerr << "scan_eval: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "scan_eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
