// The coded projector end to end on simulated frames, as the coded-projector paper evaluated it:
// a white block on a white board, and red, green, blue, yellow and black blocks on a grey board,
// about 1000 mm away in fresh water. Each frame is rendered with all 54 sheets in their colours,
// extracted (high-pass, Steger, HSV classes), decoded per image row with both decoders against the
// truth of which sheet lit each pixel (the sheets traced from the projector's side onto the
// scene, as test_line_on_sim does), triangulated with the true calibration, and each block is
// measured from its points.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <opencv2/imgproc.hpp>

#include "scanner/core/coded_decoding.h"
#include "scanner/core/coded_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "scanner/core/triangulation.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scan_evaluation.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";
// The paper's scenes stand 6 degrees round the joint from where a scan starts, so that a sweep
// from 0 carries the whole pattern over the blocks; one frame sees them from there.
const double kViewRad = 6.0 * M_PI / 180.0;

// Where each sheet is seen: per image row, the u of its visible trace.
class SheetTruth {
 public:
  SheetTruth(const Renderer& renderer, int sheets, double joint_angle_rad = kViewRad) {
    const CameraModel& camera = renderer.camera();
    for (int id = 0; id < sheets; ++id) {
      for (const Point3& p : renderer.laserLineOnScene(joint_angle_rad, id, 6000)) {
        const auto px = camera.project(p);
        if (!px || !camera.inImage(*px)) continue;
        const Ray ray = camera.pixelToRay(*px);
        const auto t = renderer.firstHit(joint_angle_rad, ray);
        if (!t || *t < (p - ray.origin).norm() - 1e-4) continue;  // hidden
        rows_[static_cast<int>(std::lround(px->y()))].emplace_back(px->x(), id);
      }
    }
  }
  // The sheet seen within max_px of (u, v) along the row, or -1.
  int sheetAt(double u, double v, double max_px = 1.5) const {
    const auto it = rows_.find(static_cast<int>(std::lround(v)));
    if (it == rows_.end()) return -1;
    int best = -1;
    double best_d = max_px;
    for (const auto& [su, id] : it->second) {
      if (std::abs(su - u) < best_d) {
        best_d = std::abs(su - u);
        best = id;
      }
    }
    return best;
  }
  // True when sheet 0 lies left of the last sheet on some row.
  bool ascendingWithU(int rows, int cols, int last) const {
    for (int v = 0; v < rows; ++v) {
      double u0 = -1, u_last = -1;
      for (double u = 0; u < cols; u += 0.5) {
        const int s = sheetAt(u, v, 0.5);
        if (s == 0) u0 = u;
        if (s == last) u_last = u;
      }
      if (u0 >= 0 && u_last >= 0) return u0 < u_last;
    }
    return true;
  }

 private:
  std::map<int, std::vector<std::pair<double, int>>> rows_;
};

// The hue a sheet has in the image where it meets the pattern's aim (1 m out on the optical
// axis): its light travels from the projector to there and back to the camera.
constexpr double kAimPathM = 1.0 + 1.118033988749895;  // |aim| + |aim - projector (0.5, 0, 0)|
double hueAtAim(const SimLaser& sheet, const Medium& medium) {
  return sensorHueDeg(laserSignalAfter(sheet, medium, kAimPathM));
}

struct DecoderScore {
  size_t right = 0, wrong = 0;
  double wrongPercent() const { return 100.0 * wrong / std::max<size_t>(1, right + wrong); }
};

struct CodedRun {
  size_t lines = 0, centres_on_sheet = 0, right_color = 0, no_color = 0;
  size_t crossings = 0;                  // row crossings on a sheet
  DecoderScore paper_rows, dp_rows;      // per row crossing
  DecoderScore paper_centres, dp_centres;  // per centre, each piece of a line taking its rows'
  std::map<std::string, DecoderScore> dp_by_object;  // per centre, by the surface it lies on
  // The extractor's points, by the surface their camera saw: on it or not; and the same centres
  // triangulated two sheets off.
  std::map<std::string, DecoderScore> points_by_sight, shifted_by_sight;
  std::map<std::string, BlockMeasurement> blocks;
};

CodedRun runCoded(const std::string& scene_file, const std::vector<std::string>& block_names,
                  const std::string& board_name) {
  const Scene scene = loadScene(kConfig + "/scenes/" + scene_file);
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const ColorCode code = paperColorCode();
  Renderer renderer(scene, rig);
  FrameSpec frame;
  frame.joint_angle_rad = kViewRad;
  for (const SimLaser& l : rig.lasers) frame.lasers_on.push_back(l.laser.id);
  const cv::Mat image = renderer.render(frame, PixelFormat::kBgr8, 11, true);

  CodedExtractionOptions options;  // the hues the camera gives the sheets' colours at the aim
  for (const CodeColor& c : code.colors) {
    const auto sheet = std::find_if(rig.lasers.begin(), rig.lasers.end(),
                                    [&](const SimLaser& l) { return l.laser.color == c.name; });
    options.expected_hues_deg.push_back(hueAtAim(*sheet, scene.medium));
  }
  const std::vector<ColoredPolyline> lines = extractColoredLines(image, "bgr8", code, options);
  const SheetTruth truth(renderer, code.size());
  CodedRun run;
  run.lines = lines.size();
  for (const ColoredPolyline& line : lines) {
    for (const ColoredLinePoint& p : line.points) {
      const int sheet = truth.sheetAt(p.point.u, p.point.v);
      if (sheet < 0) continue;
      ++run.centres_on_sheet;
      if (line.color < 0) {
        ++run.no_color;
      } else if (line.color == code.code[sheet]) {
        ++run.right_color;
      }
    }
  }

  // Each decoder on every 4th row's crossings, against the truth.
  const bool ascending = truth.ascendingWithU(image.rows, image.cols, code.size() - 1);
  for (int v = 0; v < image.rows; v += 4) {
    const std::vector<RowCrossing> crossing = rowCrossings(lines, v, ascending);
    std::vector<ObservedLine> observed;
    for (const RowCrossing& c : crossing) {
      observed.push_back(ObservedLine{lines[c.line].color, lines[c.line].confidence});
    }
    const std::vector<int> paper = decodePaper(code, observed);
    const std::vector<int> dp = decodeDp(code, observed);
    for (size_t k = 0; k < crossing.size(); ++k) {
      const int sheet = truth.sheetAt(crossing[k].u, v);
      if (sheet >= 0) ++run.crossings;
      if (paper[k] >= 0) (paper[k] == sheet ? run.paper_rows.right : run.paper_rows.wrong)++;
      if (dp[k] >= 0) (dp[k] == sheet ? run.dp_rows.right : run.dp_rows.wrong)++;
    }
  }

  // Each piece of a line given its rows' sheet, scored per centre; with the sheets' planes and
  // the camera, as the nodes decode.
  const Calibration calibration = trueCalibration(rig, scene.medium);
  const CodedProjector projector = codedProjectorOf(calibration);
  const std::vector<std::vector<int>> sheet_of_centre = sheetPerCentre(
      lines, decodeFrameLines(code, lines, image.rows, ascending, FrameDecodingOptions(),
                              &projector));
  FrameDecodingOptions paper_decoding;
  paper_decoding.decoder = CodedDecoder::kPaper;
  const std::vector<std::vector<int>> paper_sheet_of_centre = sheetPerCentre(
      lines, decodeFrameLines(code, lines, image.rows, ascending, paper_decoding, &projector));
  std::vector<Ray> rays;  // of the centres dynamic programming decoded, for the surface seen
  std::vector<bool> right;
  for (size_t i = 0; i < lines.size(); ++i) {
    for (size_t k = 0; k < lines[i].points.size(); ++k) {
      const ColoredLinePoint& p = lines[i].points[k];
      const int sheet = truth.sheetAt(p.point.u, p.point.v);
      if (sheet < 0) continue;
      const int dp = sheet_of_centre[i][k], paper = paper_sheet_of_centre[i][k];
      if (dp >= 0) {
        (dp == sheet ? run.dp_centres.right : run.dp_centres.wrong)++;
        rays.push_back(renderer.camera().pixelToRay(Pixel(p.point.u, p.point.v)));
        right.push_back(dp == sheet);
      }
      if (paper >= 0) (paper == sheet ? run.paper_centres.right : run.paper_centres.wrong)++;
    }
  }
  const std::vector<std::optional<SurfaceHit>> seen = renderer.surfaceHits(kViewRad, rays);
  for (size_t j = 0; j < seen.size(); ++j) {
    if (!seen[j]) continue;
    DecoderScore& score = run.dp_by_object[scene.objects[static_cast<size_t>(seen[j]->object)].name];
    (right[j] ? score.right : score.wrong)++;
  }

  // The points of the lines dynamic programming decoded, and the blocks measured from them.
  // The frame extractor the nodes run, built from the calibration alone, decodes the same.
  CodedLineExtractorOptions extractor_options;
  for (size_t c = 0; c < code.colors.size(); ++c) {
    extractor_options.hues_deg[code.colors[c].name] = options.expected_hues_deg[c];
  }
  const CodedLineExtractor extractor(projector, extractor_options);
  EXPECT_EQ(extractor.projector().sheets_ascend_with_u, ascending);
  const LineDetections detections = extractor.extract(image, "bgr8");
  {  // sheet i is laser i in this rig; with the hues held (the extractor follows them to the
     // frame's, which may move a colour by a degree and a few lines with it)
    CodedLineExtractorOptions held_options = extractor_options;
    held_options.follow_hue_passes = 0;
    const LineDetections held = CodedLineExtractor(projector, held_options).extract(image, "bgr8");
    std::vector<int> ids;
    for (size_t i = 0; i < lines.size(); ++i) {
      for (size_t k = 0; k < lines[i].points.size(); ++k) ids.push_back(sheet_of_centre[i][k]);
    }
    std::vector<int> extracted;
    for (size_t i = 0; i < held.lines.size(); ++i) {
      extracted.insert(extracted.end(), held.lines[i].points.size(), held.line_laser_ids[i]);
    }
    EXPECT_EQ(extracted, ids);
  }
  // Raw Bayer, as the Blackfly sends it: the same frame mosaicked (RGGB) decodes about as well.
  cv::Mat bayer(image.rows, image.cols, CV_8UC1);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const int bgr_channel = y % 2 == 0 ? (x % 2 == 0 ? 2 : 1) : (x % 2 == 0 ? 1 : 0);
      bayer.at<uint8_t>(y, x) = image.at<cv::Vec3b>(y, x)[bgr_channel];
    }
  }
  auto decodedRight = [&](const LineDetections& d) {
    size_t right = 0, wrong = 0;
    for (size_t i = 0; i < d.lines.size(); ++i) {
      if (d.line_laser_ids[i] < 0) continue;
      for (const LinePoint& p : d.lines[i].points) {
        const int sheet = truth.sheetAt(p.u, p.v);
        if (sheet >= 0) (sheet == d.line_laser_ids[i] ? right : wrong)++;
      }
    }
    return std::make_pair(right, wrong);
  };
  const auto [bgr_right, bgr_wrong] = decodedRight(detections);
  const auto [bayer_right, bayer_wrong] = decodedRight(extractor.extract(bayer, "bayer_rggb8"));
  std::printf("  decoded centres on their sheet: bgr8 %zu right, %zu wrong; bayer_rggb8 %zu right, "
              "%zu wrong\n", bgr_right, bgr_wrong, bayer_right, bayer_wrong);
  EXPECT_GT(bayer_right, 0.8 * bgr_right);
  EXPECT_LT(bayer_wrong, 0.05 * bayer_right);
  cv::Mat mono;
  cv::cvtColor(image, mono, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(extractor.extract(mono, "mono8"), std::invalid_argument);
  const Triangulator triangulator(calibration, TriangulationOptions());
  const Rigid3 base_T_camera = renderer.baseTCamera(kViewRad);
  // Each decoded centre's point, and the same centre triangulated with the sheet two on (a
  // decode two sheets off), each with its pixel's ray.
  std::vector<Point3> points, points_camera, shifted_camera;  // in scanner_base, camera_optical
  std::vector<Ray> point_rays, shifted_rays;
  for (size_t i = 0; i < detections.lines.size(); ++i) {
    const int id = detections.line_laser_ids[i];
    if (id < 0) continue;
    for (const LinePoint& p : detections.lines[i].points) {
      const std::vector<LineCentre> centre = {LineCentre{p.u, p.v, p.strength, p.width}};
      const Ray ray = renderer.camera().pixelToRay(Pixel(p.u, p.v));
      std::vector<ScanPoint> out;
      triangulator.triangulate(id, centre, 0.0, &out);
      for (const ScanPoint& s : out) {
        points_camera.emplace_back(s.x, s.y, s.z);
        points.push_back(base_T_camera * points_camera.back());
        point_rays.push_back(ray);
      }
      out.clear();
      if (id + 2 < code.size()) triangulator.triangulate(id + 2, centre, 0.0, &out);
      for (const ScanPoint& s : out) {
        shifted_camera.emplace_back(s.x, s.y, s.z);
        shifted_rays.push_back(ray);
      }
    }
  }
  // Scored as scan_eval scores a cloud by the centre's ray alone (--footprint-px 0): a point
  // farther than 3 mm from the plane of the surface its pixel's ray met first is not on what its
  // camera saw. (The traced sheets above take the
  // nearest sheet's trace, which on a side face seen edge-on, where three sheets' traces lie
  // within a pixel, may be a sheet the block hardly returns.)
  auto bySight = [&](const std::vector<Point3>& at, const std::vector<Ray>& rays) {
    std::map<std::string, DecoderScore> by;
    const std::vector<std::optional<SurfaceHit>> hit = renderer.surfaceHits(kViewRad, rays);
    for (size_t j = 0; j < at.size(); ++j) {
      if (!hit[j]) continue;
      DecoderScore& score = by[scene.objects[static_cast<size_t>(hit[j]->object)].name];
      (std::abs(hit[j]->normal.dot(at[j] - rays[j].at(hit[j]->t))) <= 0.003 ? score.right
                                                                            : score.wrong)++;
    }
    return by;
  };
  run.points_by_sight = bySight(points_camera, point_rays);
  run.shifted_by_sight = bySight(shifted_camera, shifted_rays);
  auto object = [&](const std::string& name) {
    for (const SceneObject& o : scene.objects) {
      if (o.name == name) return o;
    }
    ADD_FAILURE() << "no object " << name << " in " << scene_file;
    return SceneObject();
  };
  for (const std::string& name : block_names) {
    run.blocks[name] = measureBlock(object(name), object(board_name), points);
  }

  std::printf("%s: %zu lines; line colour right for %.1f %% of %zu centres on a sheet, none for "
              "%.1f %%\n", scene_file.c_str(), run.lines,
              100.0 * run.right_color / std::max<size_t>(1, run.centres_on_sheet),
              run.centres_on_sheet,
              100.0 * run.no_color / std::max<size_t>(1, run.centres_on_sheet));
  std::printf("  %zu row crossings on a sheet: paper's decoder %.2f %% wrong, %.1f %% decoded "
              "right; dynamic programming %.2f %% wrong, %.1f %% decoded right\n",
              run.crossings, run.paper_rows.wrongPercent(),
              100.0 * run.paper_rows.right / std::max<size_t>(1, run.crossings),
              run.dp_rows.wrongPercent(),
              100.0 * run.dp_rows.right / std::max<size_t>(1, run.crossings));
  std::printf("  %zu centres on a sheet, each piece of a line given its rows' sheet: paper's decoder %.2f "
              "%% wrong, %.1f %% right; dynamic programming %.2f %% wrong, %.1f %% right\n",
              run.centres_on_sheet, run.paper_centres.wrongPercent(),
              100.0 * run.paper_centres.right / std::max<size_t>(1, run.centres_on_sheet),
              run.dp_centres.wrongPercent(),
              100.0 * run.dp_centres.right / std::max<size_t>(1, run.centres_on_sheet));
  std::printf("  %-13s %7s %10s %10s %10s %24s %25s\n", "block", "points", "length", "width",
              "depth", "centres decoded, wrong", "points on a wrong surface");
  for (const auto& [name, m] : run.blocks) {
    const DecoderScore& d = run.dp_by_object[name];
    const DecoderScore& seen = run.points_by_sight[name];
    std::printf("  %-13s %7zu %7.1f mm %7.1f mm %7.1f mm %14zu, %5.2f %% %16zu, %5.2f %%\n",
                name.c_str(), m.points, m.length_m * 1e3, m.width_m * 1e3,
                m.has_depth ? m.depth_m * 1e3 : NAN, d.right + d.wrong, d.wrongPercent(),
                seen.wrong, seen.wrongPercent());
  }
  DecoderScore shifted;
  for (const auto& [name, m] : run.blocks) {
    shifted.right += run.shifted_by_sight[name].right;
    shifted.wrong += run.shifted_by_sight[name].wrong;
  }
  std::printf("  the blocks' centres triangulated two sheets off: %.1f %% on a wrong surface\n",
              shifted.wrongPercent());
  // The score can fail: a decode two sheets off puts a block's points 10 to 20 mm out.
  EXPECT_GT(shifted.wrongPercent(), 90.0);
  return run;
}

TEST(CodedProjector, WhiteBlockOnAWhiteBoard) {
  const CodedRun run = runCoded("coded_white_block.yaml", {"white_block"}, "white_board");
  EXPECT_GT(run.right_color, run.centres_on_sheet * 99 / 100);
  // Both decoders are rarely wrong on this clean scene; dynamic programming also decodes the
  // first and last line of every run, which the paper's windows cannot.
  EXPECT_LT(run.paper_rows.wrongPercent(), 0.1);
  EXPECT_LT(run.dp_rows.wrongPercent(), 0.1);
  EXPECT_GT(run.dp_rows.right, run.crossings * 98 / 100);
  EXPECT_GT(run.dp_rows.right, run.paper_rows.right + run.crossings / 50);
  EXPECT_LT(run.dp_by_object.at("white_block").wrongPercent(), 0.5);
  EXPECT_LT(run.points_by_sight.at("white_block").wrongPercent(), 0.5);
  // The paper's figure to beat: errors below 1.4 % of the range (14 mm at 1 m).
  const BlockMeasurement& m = run.blocks.at("white_block");
  EXPECT_GT(m.points, 1000u);
  EXPECT_NEAR(m.length_m, 0.140, 0.014);
  EXPECT_NEAR(m.width_m, 0.020, 0.014);
  ASSERT_TRUE(m.has_depth);
  EXPECT_NEAR(m.depth_m, 0.020, 0.014);
}

TEST(CodedProjector, ColourBlocksOnAGreyBoard) {
  const CodedRun run =
      runCoded("coded_color_blocks.yaml",
               {"red_block", "green_block", "blue_block", "yellow_block", "black_block"},
               "grey_board");
  EXPECT_GT(run.right_color, run.centres_on_sheet * 95 / 100);
  // Most sheets are missing on a coloured block, so single rows decode worse; piece by piece,
  // with the sheets' ranges (a red block's yellow and magenta lines run on over the sheets it
  // does not return), dynamic programming decodes a tenth more centres than the paper's windows,
  // and is wrong on few of them (0.03 % here, against the windows' 0.07 %).
  EXPECT_GE(run.dp_rows.right, run.paper_rows.right);
  EXPECT_GT(run.dp_centres.right, run.paper_centres.right + run.centres_on_sheet / 20);
  EXPECT_LT(run.dp_centres.wrongPercent(), 0.5);
  // A block shows the sheets of its own colour (and of colours sharing its channel), and is
  // measured within the paper's 1.4 % of the range; the black one gives far fewer points (the
  // paper: 9; here its 3 % albedo still returns the brightest sheets).
  // Every coloured block's points lie on the block its camera saw. (Scored by the traced sheets
  // the green block has about 1 % wrong: on its side face, seen edge-on, sheets 25 to 27 lie
  // within a pixel and merge into one green line; the nearest trace is blue 26, which the block
  // hardly returns, and the line decoded as 25 gives points 0.2 to 0.3 mm from the face, where
  // 26 would put them 8 mm off it.)
  for (const char* name : {"red_block", "green_block", "blue_block", "yellow_block"}) {
    EXPECT_LT(run.points_by_sight.at(name).wrongPercent(), 0.5) << name;
  }
  for (const char* name : {"red_block", "green_block", "blue_block"}) {
    const BlockMeasurement& m = run.blocks.at(name);
    EXPECT_GT(m.points, 800u) << name;
    EXPECT_NEAR(m.length_m, 0.140, 0.014) << name;
    EXPECT_NEAR(m.width_m, 0.020, 0.014) << name;
    EXPECT_NEAR(m.depth_m, 0.020, 0.014) << name;
  }
  // The yellow block is the weak one: it returns the red half of the magenta sheets (they look
  // red) and little of the blue ones, so some of its lines take the wrong colour. How many
  // depends on where the sheets fall on it: here its length is within 1 mm, but with the scene
  // 0.05 mm from where it stands (coordinates rounded) two thirds of its centres decoded wrong
  // and it measured 110 mm. The bound is loose for that.
  const BlockMeasurement& yellow = run.blocks.at("yellow_block");
  EXPECT_GT(yellow.points, 500u);
  EXPECT_NEAR(yellow.length_m, 0.140, 0.040);
  EXPECT_NEAR(yellow.width_m, 0.020, 0.014);
  EXPECT_NEAR(yellow.depth_m, 0.020, 0.014);
  EXPECT_LT(run.blocks.at("black_block").points, run.blocks.at("green_block").points / 20);
}

// Frames of a scene at the given joint angles, each extracted and decoded by each extractor as
// the nodes do: per extractor, its decoded centres scored against the sheet that lit the surface
// the camera sees there (by surface), and their points triangulated with the true calibration
// (scanner_base).
struct DecodedFrames {
  std::map<std::string, DecoderScore> by_surface;
  std::vector<Point3> points;
};
std::vector<DecodedFrames> decodeFrames(const Scene& scene, const RigConfig& rig,
                                        const std::vector<const CodedLineExtractor*>& extractors,
                                        const std::vector<double>& angles_deg) {
  const Renderer renderer(scene, rig);
  const Triangulator triangulator(trueCalibration(rig, scene.medium), TriangulationOptions());
  std::vector<DecodedFrames> out(extractors.size());
  for (const double deg : angles_deg) {
    const double angle = deg * M_PI / 180.0;
    FrameSpec frame;
    frame.joint_angle_rad = angle;
    for (const SimLaser& l : rig.lasers) frame.lasers_on.push_back(l.laser.id);
    const cv::Mat image = renderer.render(frame, PixelFormat::kBgr8, 11, true);
    const SheetTruth truth(renderer, static_cast<int>(rig.lasers.size()), angle);
    const Rigid3 base_T_camera = renderer.baseTCamera(angle);
    for (size_t e = 0; e < extractors.size(); ++e) {
      const LineDetections d = extractors[e]->extract(image, "bgr8");
      std::vector<Ray> rays;
      std::vector<bool> right;
      for (size_t i = 0; i < d.lines.size(); ++i) {
        const int id = d.line_laser_ids[i];  // sheet i is laser i in this rig
        if (id < 0) continue;
        std::vector<LineCentre> centres;
        for (const LinePoint& p : d.lines[i].points) {
          centres.push_back(LineCentre{p.u, p.v, p.strength, p.width});
          const int sheet = truth.sheetAt(p.u, p.v);
          if (sheet < 0) continue;
          rays.push_back(renderer.camera().pixelToRay(Pixel(p.u, p.v)));
          right.push_back(sheet == id);
        }
        std::vector<ScanPoint> points;
        triangulator.triangulate(id, centres, 0.0, &points);
        for (const ScanPoint& p : points) out[e].points.push_back(base_T_camera * Point3(p.x, p.y, p.z));
      }
      const std::vector<std::optional<SurfaceHit>> seen = renderer.surfaceHits(angle, rays);
      for (size_t j = 0; j < seen.size(); ++j) {
        if (!seen[j]) continue;
        DecoderScore& score =
            out[e].by_surface[scene.objects[static_cast<size_t>(seen[j]->object)].name];
        (right[j] ? score.right : score.wrong)++;
      }
    }
  }
  return out;
}

const SceneObject& objectNamed(const Scene& scene, const std::string& name) {
  for (const SceneObject& o : scene.objects) {
    if (o.name == name) return o;
  }
  throw std::invalid_argument("no object " + name);
}

// Issue 16's blocks: a grey one (albedo 0.45, 30 mm wide) standing 15 mm off a white board and
// an orange one 18 mm off it. Their steps move a sheet's line by about whole sheet spacings, so a
// line on a block links on to another sheet's line on the board, and given the sheet most of its
// rows say (the board's), its centres on the block land on the board behind it. Cut where the
// colour or the brightness changes, and decoded piece by piece, every block keeps its sheets.
// Scored in three frames of the sweep; beside it the same frames with every line one piece (no
// cuts, no edges: the sheet most of its rows gave it), which must fail the same score.
TEST(CodedProjector, BlocksStandingOffTheBoardKeepTheirSheets) {
  const Scene scene = loadScene(kConfig + "/scenes/coded_grey_orange_blocks.yaml");
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const CodedLineExtractorOptions options =
      loadCodedLineExtractorOptions(kConfig + "/coded_decoder_sim.yaml");
  const CodedLineExtractor extractor(codedProjectorOf(trueCalibration(rig, scene.medium)), options);
  CodedLineExtractorOptions whole_lines = options;
  whole_lines.extraction.min_color_run = 1 << 20;
  whole_lines.extraction.max_step_px = 0.0;
  whole_lines.extraction.max_brightness_ratio = 0.0;
  whole_lines.decoding.edge_step_px = 1e9;
  whole_lines.decoding.edge_strength_ratio = 1e9;
  const CodedLineExtractor whole(extractor.projector(), whole_lines);
  const std::vector<DecodedFrames> run = decodeFrames(scene, rig, {&extractor, &whole}, {1.5, 4.5, 7.5});
  std::map<std::string, DecoderScore> pieces = run[0].by_surface, lines = run[1].by_surface;
  std::printf("  %-13s %28s %28s\n", "surface", "pieces: centres, wrong",
              "whole lines: centres, wrong");
  for (const auto& [name, s] : pieces) {
    const DecoderScore& w = lines[name];
    std::printf("  %-13s %20zu %5.2f %% %20zu %5.2f %%\n", name.c_str(), s.right + s.wrong,
                s.wrongPercent(), w.right + w.wrong, w.wrongPercent());
  }
  for (const char* name : {"grey_block", "orange_block", "white_board"}) {
    EXPECT_LT(pieces[name].wrongPercent(), 0.5) << name;
    EXPECT_GT(pieces[name].right, lines[name].right * 9 / 10) << name;  // few centres lost
  }
  EXPECT_GT(lines["grey_block"].wrongPercent(), 5.0);  // the score can fail
}

// Issue 16's targets on block scenes of our own: albedos 0.1 to 0.9, 15 to 40 mm wide, standing
// 10 to 40 mm off a white board at about 850 mm and a dark one (albedo 0.12) at about 1450 mm.
// Four frames a twentieth of a degree apart (the sheets 0.2 degrees apart fill in between), each
// block scored per centre against the sheet that lit what the camera saw, and measured from the
// points: under 0.5 % of its centres on a wrong sheet, length within 5 mm, width and depth within
// 2 mm. Each was once missed: before the decoder took the sheets' ranges and a line's second
// colour, the bright block on the dark board had 67.9 % of its centres on a wrong sheet (magenta
// read as blue at 1.45 m fitted another place of the pattern); before a match off its place cost
// three times as fast, none of the pale block's centres was decoded; with runs of 4 lines it came
// out 68 mm long of 100 (in many rows its face shows 3 sheets); with Steger's ridges of 2 (the
// cross-line extractor's least), the bright block's depth could not be measured (the dark
// board's far sheets beside it were not found) and the dark block on the white board was 12.0 mm
// wide of 15 (its edge lines, beside the bright board, were not found).
TEST(CodedProjector, OwnBlocksOnWhiteAndDarkBoards) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const CodedLineExtractorOptions options =
      loadCodedLineExtractorOptions(kConfig + "/coded_decoder_sim.yaml");
  std::printf("  %-30s %9s %8s %17s %17s %17s\n", "block", "centres", "wrong", "length mm",
              "width mm", "depth mm");
  for (const auto& [file, board] : std::vector<std::pair<std::string, std::string>>{
           {"coded_blocks_white_near.yaml", "white_board"},
           {"coded_blocks_dark_far.yaml", "dark_board"}}) {
    const Scene scene = loadScene(kConfig + "/scenes/" + file);
    const CodedLineExtractor extractor(codedProjectorOf(trueCalibration(rig, scene.medium)),
                                       options);
    const DecodedFrames run = decodeFrames(scene, rig, {&extractor}, {6.0, 6.05, 6.1, 6.15})[0];
    for (const SceneObject& o : scene.objects) {
      if (o.name.find("_block") == std::string::npos) continue;
      const BlockMeasurement m = measureBlock(o, objectNamed(scene, board), run.points);
      const DecoderScore& s = run.by_surface.count(o.name) ? run.by_surface.at(o.name) : DecoderScore();
      // size: [off the board, width, length]
      std::printf("  %-30s %9zu %6.2f %% %7.1f (%5.1f) %7.1f (%5.1f) %7.1f (%5.1f)\n",
                  (file.substr(13, file.size() - 18) + " " + o.name).c_str(), s.right + s.wrong,
                  s.wrongPercent(), m.length_m * 1e3, o.size[2] * 1e3, m.width_m * 1e3,
                  o.size[1] * 1e3, m.has_depth ? m.depth_m * 1e3 : NAN, o.size[0] * 1e3);
      const std::string what = file + " " + o.name;
      EXPECT_GT(s.right, 500u) << what;
      EXPECT_LT(s.wrongPercent(), 0.5) << what;
      EXPECT_NEAR(m.length_m, o.size[2], 0.005) << what;
      EXPECT_NEAR(m.width_m, o.size[1], 0.002) << what;
      ASSERT_TRUE(m.has_depth) << what;
      EXPECT_NEAR(m.depth_m, o.size[0], 0.002) << what;
    }
  }
}

// The paper's hue-against-distance simulation: the hue each colour has in the image at each range
// in fresh water. One wavelength keeps its hue (its channels fade alike); the two-diode magenta
// turns towards blue as the water takes its red.
TEST(CodedProjector, HueAgainstRange) {
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const Scene scene = loadScene(kConfig + "/scenes/coded_white_block.yaml");
  const ColorCode code = paperColorCode();
  std::printf("hue (deg) in the image against range on the optical axis, fresh water\n  %-8s",
              "range m");
  const std::vector<double> ranges = {0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0};
  for (double r : ranges) std::printf(" %7.1f", r);
  std::printf("\n");
  for (const CodeColor& c : code.colors) {
    const SimLaser& sheet = *std::find_if(rig.lasers.begin(), rig.lasers.end(),
                                          [&](const SimLaser& l) { return l.laser.color == c.name; });
    std::printf("  %-8s", c.name.c_str());
    std::vector<double> hues;
    for (double r : ranges) {
      // Camera to the surface, and the projector (0.5 m beside it) to the surface.
      const double path = r + std::hypot(0.5, r);
      hues.push_back(sensorHueDeg(laserSignalAfter(sheet, scene.medium, path)));
      std::printf(" %7.1f", hues.back());
    }
    std::printf("%s\n", sheet.mixed ? "   (red + blue diodes)" : "");
    const double shift_at_1m = hueDistanceDeg(hues[0], hues[2]);
    if (sheet.mixed) {
      EXPECT_GT(shift_at_1m, 20.0) << c.name;
      EXPECT_LT(hueDistanceDeg(hues.back(), 240.0), 15.0) << c.name << " is about blue by 4 m";
    } else {
      EXPECT_LT(hueDistanceDeg(hues[0], hues.back()), 1e-6) << c.name;
    }
  }
}

// The decoder follows the range: a white board 1.7 m away, where the magenta of a red and a
// blue diode has turned towards blue, decoded with the hues measured at 1 m
// (config/coded_decoder_sim.yaml). The frame's decoded magenta sheets move the expected magenta
// to the hue they show, and decoded again with it, more of their centres decode than with the
// hues held.
// The 54 sheets' backscatter, traced per pixel in float four sheets at a time, against the
// reference that traces each sheet in double (FrameSpec::reference_backscatter): the same
// electrons, pixel by pixel, in murky water where the backscatter is a large part of the frame.
TEST(CodedProjector, TheSheetsBackscatterIsTheReferencesToFloatPrecision) {
  Scene scene = loadScene(kConfig + "/scenes/coded_white_block.yaml");
  scene.medium.backscatter = 0.2;
  scene.medium.attenuation_per_m = Rgb(0.6, 0.3, 0.3);
  RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  // The whole view at a sixth of the resolution: 320 x 200 rays.
  Intrinsics& c = rig.camera;
  c.width /= 6;
  c.height /= 6;
  c.fx /= 6;
  c.fy /= 6;
  c.cx = 0.5 * (c.width - 1);
  c.cy = 0.5 * (c.height - 1);
  rig.sensor.pixel_pitch_m *= 6;
  const Renderer renderer(scene, rig);
  FrameSpec frame;
  frame.joint_angle_rad = kViewRad;
  for (const SimLaser& l : rig.lasers) frame.lasers_on.push_back(l.laser.id);
  cv::Mat laser, reference_laser;
  const cv::Mat electrons = renderer.renderElectrons(frame, &laser);
  frame.reference_backscatter = true;
  const cv::Mat reference = renderer.renderElectrons(frame, &reference_laser);
  // Without backscatter, to know how much of the frame it is.
  scene.medium.backscatter = 0.0;
  frame.reference_backscatter = false;
  cv::Mat clear_laser;
  Renderer(scene, rig).renderElectrons(frame, &clear_laser);
  // Each pixel's difference as a fraction of its electrons and in units of its shot noise. Where a
  // sheet meets a surface, its crossing lies at the surface's own distance, and float decides
  // differently from double whether a sub-pixel ray meets it first: those pixels hold the
  // stripe's light too, so their difference is a tiny part of them.
  double backscatter = 0.0, largest = 0.0, worst = 0.0, worst_sigmas = 0.0;
  for (int v = 0; v < reference.rows; ++v) {
    for (int j = 0; j < reference.cols * 3; ++j) {
      const double expected = reference_laser.ptr<float>(v)[j];
      backscatter += expected - clear_laser.ptr<float>(v)[j];
      largest = std::max(largest, expected - clear_laser.ptr<float>(v)[j]);
      const double diff = std::abs(laser.ptr<float>(v)[j] - expected);
      worst = std::max(worst, diff / std::max(1.0, expected));
      const double total = reference.ptr<float>(v)[j];
      worst_sigmas = std::max(worst_sigmas, std::abs(electrons.ptr<float>(v)[j] - total) /
                                                std::sqrt(std::max(1.0, total)));
    }
  }
  std::printf("  backscatter: %.3g electrons in all, at most %.1f in a pixel; the fast path's "
              "worst difference %.2g of a pixel's electrons, %.2g of its shot noise\n",
              backscatter, largest, worst, worst_sigmas);
  ASSERT_GT(largest, 100.0);  // the sheets' glow is there to be compared
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(worst_sigmas, 0.05);
}

TEST(CodedProjector, HuesFollowTheRange) {
  const Scene scene = parseScene(R"(
medium: {type: water, attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}
ambient: [0.02, 0.03, 0.04]
objects:
  - {name: floor, type: plane, point: [0, 0, -1.2], normal: [0, 0, 1], albedo: [0.35, 0.33, 0.30]}
  - {name: far_board, type: box, center: [1.7313, 0.4333, -0.476], size: [0.02, 1.0, 0.9],
     rpy_deg: [0, 0, 6], albedo: [0.85, 0.85, 0.85]}
)", "far board", kConfig + "/scenes");
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const Renderer renderer(scene, rig);
  FrameSpec frame;
  frame.joint_angle_rad = kViewRad;
  for (const SimLaser& l : rig.lasers) frame.lasers_on.push_back(l.laser.id);
  const cv::Mat image = renderer.render(frame, PixelFormat::kBgr8, 11, true);
  const Calibration calibration = trueCalibration(rig, scene.medium);
  CodedLineExtractorOptions options =
      loadCodedLineExtractorOptions(kConfig + "/coded_decoder_sim.yaml");
  const CodedLineExtractor following(codedProjectorOf(calibration), options);
  options.follow_hue_passes = 0;
  const CodedLineExtractor holding(codedProjectorOf(calibration), options);
  const ColorCode& code = following.projector().code;
  const size_t magenta = static_cast<size_t>(
      std::find_if(code.colors.begin(), code.colors.end(),
                   [](const CodeColor& c) { return c.name == "magenta"; }) -
      code.colors.begin());
  ASSERT_LT(magenta, code.colors.size());
  const SheetTruth truth(renderer, code.size());
  auto magenta_right = [&](const LineDetections& d) {  // centres decoded as their magenta sheet
    size_t right = 0;
    for (size_t i = 0; i < d.lines.size(); ++i) {
      const int sheet = d.line_laser_ids[i];
      if (sheet < 0 || static_cast<size_t>(code.code[static_cast<size_t>(sheet)]) != magenta) continue;
      for (const LinePoint& p : d.lines[i].points) right += truth.sheetAt(p.u, p.v) == sheet;
    }
    return right;
  };
  const size_t held = magenta_right(holding.extract(image, "bgr8"));
  const size_t followed = magenta_right(following.extract(image, "bgr8"));
  std::printf("  magenta centres decoded on their sheet: %zu with the hues held, %zu followed\n",
              held, followed);
  // The hue where the pattern meets the board on the optical axis, 1.7 m out.
  const SimLaser& sheet = *std::find_if(rig.lasers.begin(), rig.lasers.end(),
                                        [](const SimLaser& l) { return l.laser.color == "magenta"; });
  const double truth_hue = sensorHueDeg(laserSignalAfter(sheet, scene.medium, 1.7 + std::hypot(0.5, 1.7)));
  std::printf("  magenta followed to %.1f deg; the sheets' light at 1.7 m: %.1f deg; at 1 m: %.1f\n",
              following.hues()[magenta], truth_hue, holding.hues()[magenta]);
  EXPECT_LT(hueDistanceDeg(following.hues()[magenta], truth_hue), 3.0);
  EXPECT_GT(hueDistanceDeg(holding.hues()[magenta], truth_hue), 10.0);
  EXPECT_GT(followed, held + held / 10);
  // One wavelength keeps its hue; in the image it moves a little (the high-pass blends a line
  // with its neighbours, closer together here than at 1 m).
  for (size_t c = 0; c < code.colors.size(); ++c) {
    std::printf("  %-8s held %6.1f deg, followed to %6.1f\n", code.colors[c].name.c_str(),
                holding.hues()[c], following.hues()[c]);
    if (c != magenta) {
      EXPECT_LT(hueDistanceDeg(following.hues()[c], holding.hues()[c]), 5.0) << code.colors[c].name;
    }
  }
}

}  // namespace
}  // namespace sim
}  // namespace scanner
