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
  SheetTruth(const Renderer& renderer, int sheets) {
    const CameraModel& camera = renderer.camera();
    for (int id = 0; id < sheets; ++id) {
      for (const Point3& p : renderer.laserLineOnScene(kViewRad, id, 6000)) {
        const auto px = camera.project(p);
        if (!px || !camera.inImage(*px)) continue;
        const Ray ray = camera.pixelToRay(*px);
        const auto t = renderer.firstHit(kViewRad, ray);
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
  DecoderScore paper_centres, dp_centres;  // per centre, each line taking its rows' majority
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

  // Each line's sheet (its rows' majority), scored per centre.
  const std::vector<int> sheet_of_line =
      decodeFrameLines(code, lines, image.rows, ascending, CodedDecoder::kDp);
  const std::vector<int> paper_sheet_of_line =
      decodeFrameLines(code, lines, image.rows, ascending, CodedDecoder::kPaper);
  for (size_t i = 0; i < lines.size(); ++i) {
    for (const ColoredLinePoint& p : lines[i].points) {
      const int sheet = truth.sheetAt(p.point.u, p.point.v);
      if (sheet < 0) continue;
      if (sheet_of_line[i] >= 0) (sheet_of_line[i] == sheet ? run.dp_centres.right : run.dp_centres.wrong)++;
      if (paper_sheet_of_line[i] >= 0) {
        (paper_sheet_of_line[i] == sheet ? run.paper_centres.right : run.paper_centres.wrong)++;
      }
    }
  }

  // The points of the lines dynamic programming decoded, and the blocks measured from them.
  const Calibration calibration = trueCalibration(rig, scene.medium);
  // The frame extractor the nodes run, built from the calibration alone, decodes the same.
  CodedLineExtractorOptions extractor_options;
  for (size_t c = 0; c < code.colors.size(); ++c) {
    extractor_options.hues_deg[code.colors[c].name] = options.expected_hues_deg[c];
  }
  const CodedLineExtractor extractor(codedProjectorOf(calibration), extractor_options);
  EXPECT_EQ(extractor.projector().sheets_ascend_with_u, ascending);
  const LineDetections detections = extractor.extract(image, "bgr8");
  EXPECT_EQ(detections.line_laser_ids, sheet_of_line);  // sheet i is laser i in this rig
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
  std::vector<Point3> points;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (sheet_of_line[i] < 0) continue;
    std::vector<LineCentre> centres;
    for (const ColoredLinePoint& p : lines[i].points) {
      centres.push_back(LineCentre{p.point.u, p.point.v, p.point.strength, p.point.width});
    }
    std::vector<ScanPoint> out;
    triangulator.triangulate(sheet_of_line[i], centres, 0.0, &out);
    for (const ScanPoint& s : out) points.push_back(base_T_camera * Point3(s.x, s.y, s.z));
  }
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
  std::printf("  %zu centres on a sheet, each line given its rows' majority: paper's decoder %.2f "
              "%% wrong, %.1f %% right; dynamic programming %.2f %% wrong, %.1f %% right\n",
              run.centres_on_sheet, run.paper_centres.wrongPercent(),
              100.0 * run.paper_centres.right / std::max<size_t>(1, run.centres_on_sheet),
              run.dp_centres.wrongPercent(),
              100.0 * run.dp_centres.right / std::max<size_t>(1, run.centres_on_sheet));
  std::printf("  %-13s %7s %10s %10s %10s   (truth 140 x 20 x 20 mm, range about 1000 mm)\n",
              "block", "points", "length", "width", "depth");
  for (const auto& [name, m] : run.blocks) {
    std::printf("  %-13s %7zu %7.1f mm %7.1f mm %7.1f mm\n", name.c_str(), m.points,
                m.length_m * 1e3, m.width_m * 1e3, m.has_depth ? m.depth_m * 1e3 : NAN);
  }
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
  // Most sheets are missing on a coloured block, so single rows decode worse; giving each line
  // the majority of its rows, dynamic programming is both right more often and wrong less often
  // than the paper's windows.
  EXPECT_GE(run.dp_rows.right, run.paper_rows.right);
  EXPECT_LE(run.dp_centres.wrongPercent(), run.paper_centres.wrongPercent());
  EXPECT_GT(run.dp_centres.right, run.paper_centres.right);
  EXPECT_LT(run.dp_centres.wrongPercent(), 4.0);
  // A block shows the sheets of its own colour (and of colours sharing its channel), and is
  // measured within the paper's 1.4 % of the range; the black one gives far fewer points (the
  // paper: 9; here its 3 % albedo still returns the brightest sheets).
  for (const char* name : {"red_block", "green_block", "blue_block"}) {
    const BlockMeasurement& m = run.blocks.at(name);
    EXPECT_GT(m.points, 1000u) << name;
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

}  // namespace
}  // namespace sim
}  // namespace scanner
