// The coded projector end to end on simulated frames: the paper's white block, rendered with all
// 54 sheets in their colours, extracted (high-pass, Steger, HSV classes) and decoded per image
// row with both decoders, against the truth of which sheet lit each pixel (the sheets traced from
// the projector's side onto the scene, as test_line_on_sim does).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "scanner/core/coded_decoding.h"
#include "scanner/core/coded_extraction.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

// Where each sheet is seen: per image row, the u of its visible trace.
class SheetTruth {
 public:
  SheetTruth(const Renderer& renderer, int sheets) {
    const CameraModel& camera = renderer.camera();
    for (int id = 0; id < sheets; ++id) {
      for (const Point3& p : renderer.laserLineOnScene(0.0, id, 6000)) {
        const auto px = camera.project(p);
        if (!px || !camera.inImage(*px)) continue;
        const Ray ray = camera.pixelToRay(*px);
        const auto t = renderer.firstHit(0.0, ray);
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

 private:
  std::map<int, std::vector<std::pair<double, int>>> rows_;
};

TEST(CodedProjector, WhiteBlockLinesAreClassifiedAndDecodedPerRow) {
  const Scene scene = loadScene(kConfig + "/scenes/coded_white_block.yaml");
  const RigConfig rig = loadRig(kConfig + "/sim_rig_coded.yaml");
  const ColorCode code = paperColorCode();
  Renderer renderer(scene, rig);
  FrameSpec frame;
  for (const SimLaser& l : rig.lasers) frame.lasers_on.push_back(l.laser.id);
  const cv::Mat image = renderer.render(frame, PixelFormat::kBgr8, 11, true);

  // The hues the camera gives the sheets' colours.
  CodedExtractionOptions options;
  for (const CodeColor& c : code.colors) {
    const auto sheet = std::find_if(rig.lasers.begin(), rig.lasers.end(),
                                    [&](const SimLaser& l) { return l.laser.color == c.name; });
    ASSERT_NE(sheet, rig.lasers.end());
    options.expected_hues_deg.push_back(sensorHueDeg(sheet->channel_response));
    std::printf("%-8s nominal hue %5.1f, through the camera's filters %5.1f\n", c.name.c_str(),
                c.hue_deg, options.expected_hues_deg.back());
  }
  const std::vector<ColoredPolyline> lines = extractColoredLines(image, "bgr8", code, options);
  const SheetTruth truth(renderer, code.size());

  // Colours of the centres against the sheets that made them.
  size_t centres = 0, on_sheet = 0, right_color = 0, no_color = 0;
  for (const ColoredPolyline& line : lines) {
    for (const ColoredLinePoint& p : line.points) {
      ++centres;
      const int sheet = truth.sheetAt(p.point.u, p.point.v);
      if (sheet < 0) continue;
      ++on_sheet;
      if (line.color < 0) {
        ++no_color;
      } else if (line.color == code.code[sheet]) {
        ++right_color;
      }
    }
  }
  std::printf("%zu lines, %zu centres, %zu on a sheet: line colour right for %.1f %%, none for "
              "%.1f %%\n", lines.size(), centres, on_sheet, 100.0 * right_color / on_sheet,
              100.0 * no_color / on_sheet);
  EXPECT_GT(on_sheet, centres * 9 / 10);
  EXPECT_GT(right_color, on_sheet * 9 / 10);

  // Decoding along each row, in the order the sheets run across the image.
  const bool ascending = [&] {
    for (int v = 0; v < image.rows; ++v) {
      double u0 = -1, u53 = -1;
      for (double u = 0; u < image.cols; u += 0.5) {
        const int s = truth.sheetAt(u, v, 0.5);
        if (s == 0) u0 = u;
        if (s == code.size() - 1) u53 = u;
      }
      if (u0 >= 0 && u53 >= 0) return u0 < u53;
    }
    return true;
  }();
  size_t rows = 0, truths = 0;
  size_t paper_right = 0, paper_wrong = 0, dp_right = 0, dp_wrong = 0;
  for (int v = 0; v < image.rows; v += 4) {
    std::vector<std::pair<float, size_t>> crossing;  // u, line index
    for (size_t i = 0; i < lines.size(); ++i) {
      for (const ColoredLinePoint& p : lines[i].points) {
        if (std::abs(p.point.v - v) <= 0.5f) {
          crossing.emplace_back(p.point.u, i);
          break;
        }
      }
    }
    if (crossing.size() < 4) continue;
    std::sort(crossing.begin(), crossing.end());
    if (!ascending) std::reverse(crossing.begin(), crossing.end());
    std::vector<ObservedLine> observed;
    std::vector<int> sheet;
    for (const auto& [u, i] : crossing) {
      observed.push_back(ObservedLine{lines[i].color, lines[i].confidence});
      sheet.push_back(truth.sheetAt(u, v));
    }
    const std::vector<int> paper = decodePaper(code, observed);
    const std::vector<int> dp = decodeDp(code, observed);
    ++rows;
    for (size_t k = 0; k < observed.size(); ++k) {
      if (sheet[k] >= 0) ++truths;
      if (paper[k] >= 0) (paper[k] == sheet[k] ? paper_right : paper_wrong)++;
      if (dp[k] >= 0) (dp[k] == sheet[k] ? dp_right : dp_wrong)++;
    }
  }
  std::printf("%zu rows, %zu line crossings on a sheet: paper's decoder %.2f %% wrong, %.1f %% "
              "decoded right; dynamic programming %.2f %% wrong, %.1f %% decoded right\n",
              rows, truths, 100.0 * paper_wrong / std::max<size_t>(1, paper_right + paper_wrong),
              100.0 * paper_right / truths,
              100.0 * dp_wrong / std::max<size_t>(1, dp_right + dp_wrong),
              100.0 * dp_right / truths);
  ASSERT_GT(rows, 100u);
  // Both are rarely wrong on this clean scene (the few wrong ones lie where the block's edge
  // breaks the lines); dynamic programming decodes the first and last line of every run too.
  EXPECT_LT(paper_wrong, (paper_right + paper_wrong) / 1000 + 1);
  EXPECT_LT(dp_wrong, (dp_right + dp_wrong) / 1000 + 1);
  EXPECT_GT(dp_right, truths * 98 / 100);
  EXPECT_GT(dp_right, paper_right + truths / 50);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
