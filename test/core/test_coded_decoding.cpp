// The two decoders of the coded projector on synthetic columns with a known answer: missing,
// extra and wrongly coloured lines at set rates, fixed seeds. The wrong-decode rates are printed
// side by side and the dynamic programming must beat the paper's windows.
#include <gtest/gtest.h>

#include <cstdio>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "scanner/core/coded_decoding.h"

namespace scanner {
namespace {

// ---- The rows each line crosses ---------------------------------------------------------------

ColoredPolyline lineThrough(const std::vector<std::pair<float, float>>& uv) {
  ColoredPolyline line;
  for (const auto& [u, v] : uv) {
    ColoredLinePoint p;
    p.point.u = u;
    p.point.v = v;
    line.points.push_back(p);
  }
  return line;
}

TEST(RowCrossings, NearestCentreWithinHalfAPixelOrderedAcrossTheImage) {
  // Line 0 at u = 100: centres at v = 9.8, 10.2 (equally near row 10: the later wins) and 10.5
  // (halfway between rows 10 and 11: near both, nearer neither). Line 1 at u = 50: v = 10.6 (row
  // 11 only) and 12.0. Line 2 at u = 70: v = 14 only.
  const std::vector<ColoredPolyline> lines = {
      lineThrough({{100.0f, 9.8f}, {101.0f, 10.2f}, {102.0f, 10.5f}}),
      lineThrough({{50.0f, 10.6f}, {51.0f, 12.0f}}),
      lineThrough({{70.0f, 14.0f}})};
  const RowCrossingIndex index(lines);
  auto centres = [&](int row, bool ascending) {
    std::vector<std::pair<size_t, size_t>> out;
    const std::vector<RowCrossing> c = index.crossings(row, ascending);
    // The index and the one-row function agree.
    const std::vector<RowCrossing> one = rowCrossings(lines, row, ascending);
    EXPECT_EQ(one.size(), c.size());
    for (size_t k = 0; k < c.size() && k < one.size(); ++k) {
      EXPECT_EQ(one[k].line, c[k].line);
      EXPECT_EQ(one[k].centre, c[k].centre);
      EXPECT_EQ(one[k].u, c[k].u);
      out.emplace_back(c[k].line, c[k].centre);
    }
    return out;
  };
  using Crossings = std::vector<std::pair<size_t, size_t>>;
  EXPECT_EQ(centres(10, true), (Crossings{{0, 1}}));  // 9.8 and 10.2 tie; 10.5 is farther
  EXPECT_EQ(centres(11, true), (Crossings{{1, 0}, {0, 2}}));  // u 50 before u 102
  EXPECT_EQ(centres(11, false), (Crossings{{0, 2}, {1, 0}}));
  EXPECT_EQ(centres(12, true), (Crossings{{1, 1}}));
  EXPECT_EQ(centres(13, true), Crossings{});
  EXPECT_EQ(centres(14, true), (Crossings{{2, 0}}));
  EXPECT_EQ(centres(9, true), Crossings{});  // 9.8 is 0.8 from it
}

struct Column {
  std::vector<ObservedLine> lines;
  std::vector<int> truth;  // sheet per line, -1 for an extra line
};

// A visible run of sheets [first, last] along a column, with each sheet missing with p_missing, an
// extra line after a sheet with p_extra, and a wrong colour with p_wrong.
Column makeColumn(const ColorCode& code, std::mt19937& rng, double p_missing, double p_extra,
                  double p_wrong) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> any_color(0, static_cast<int>(code.colors.size()) - 1);
  std::uniform_int_distribution<int> first_sheet(0, code.size() / 3);
  const int first = first_sheet(rng);
  const int last = code.size() - 1 - first_sheet(rng);
  Column c;
  for (int s = first; s <= last; ++s) {
    if (u(rng) >= p_missing) {
      ObservedLine line;
      line.color = code.code[s];
      if (u(rng) < p_wrong) {
        while (line.color == code.code[s]) line.color = any_color(rng);
        line.confidence = 0.5;
      }
      c.lines.push_back(line);
      c.truth.push_back(s);
    }
    if (u(rng) < p_extra) {
      c.lines.push_back(ObservedLine{any_color(rng), 0.5});
      c.truth.push_back(-1);
    }
  }
  return c;
}

struct Rates {
  double wrong = 0;     // decoded lines given another sheet (extras given any), of decoded ones
  double decoded = 0;   // true lines decoded correctly, of the true lines
};

template <typename Decode>
Rates score(const ColorCode& code, double p_missing, double p_extra, double p_wrong, int columns,
            Decode decode) {
  std::mt19937 rng(20261213);
  size_t decoded = 0, wrong = 0, right = 0, true_lines = 0;
  for (int k = 0; k < columns; ++k) {
    const Column c = makeColumn(code, rng, p_missing, p_extra, p_wrong);
    const std::vector<int> sheet = decode(c.lines);
    for (size_t i = 0; i < sheet.size(); ++i) {
      if (c.truth[i] >= 0) ++true_lines;
      if (sheet[i] < 0) continue;
      ++decoded;
      if (sheet[i] == c.truth[i]) {
        ++right;
      } else {
        ++wrong;
      }
    }
  }
  return Rates{decoded ? static_cast<double>(wrong) / decoded : 0.0,
               true_lines ? static_cast<double>(right) / true_lines : 0.0};
}

TEST(CodedDecoding, CleanColumnsDecodeExactlyWithBothDecoders) {
  const ColorCode code = paperColorCode();
  std::mt19937 rng(7);
  for (int k = 0; k < 50; ++k) {
    const Column c = makeColumn(code, rng, 0.0, 0.0, 0.0);
    const std::vector<int> dp = decodeDp(code, c.lines);
    const std::vector<int> paper = decodePaper(code, c.lines);
    ASSERT_EQ(dp, c.truth);
    // The paper's windows need both neighbours: the first and last line stay undecoded.
    for (size_t i = 1; i + 1 < c.lines.size(); ++i) EXPECT_EQ(paper[i], c.truth[i]);
    EXPECT_EQ(paper.front(), -1);
    EXPECT_EQ(paper.back(), -1);
  }
}

TEST(CodedDecoding, BadLinesCostFewerLinesWithDynamicProgramming) {
  const ColorCode code = paperColorCode();
  std::vector<ObservedLine> lines;
  std::vector<int> truth;
  for (int s = 10; s < 30; ++s) {
    lines.push_back(ObservedLine{code.code[s], 1.0});
    truth.push_back(s);
  }
  // Sheet 18 missing, an extra line before sheet 24, sheet 14 in a wrong colour.
  lines.erase(lines.begin() + 8);
  truth.erase(truth.begin() + 8);
  lines.insert(lines.begin() + 13, ObservedLine{(code.code[24] + 3) % 6, 0.5});
  truth.insert(truth.begin() + 13, -1);
  lines[4].color = (code.code[14] + 2) % 6;
  const std::vector<int> dp = decodeDp(code, lines);
  const std::vector<int> paper = decodePaper(code, lines);
  int dp_wrong = 0, dp_undecoded = 0, paper_undecoded = 0, paper_wrong = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (dp[i] != truth[i]) (dp[i] < 0 ? dp_undecoded : dp_wrong)++;
    if (paper[i] != truth[i]) (paper[i] < 0 ? paper_undecoded : paper_wrong)++;
  }
  std::printf("one missing, one extra, one miscoloured line of 20: DP %d wrong, %d undecoded; "
              "paper %d wrong, %d undecoded\n", dp_wrong, dp_undecoded, paper_wrong,
              paper_undecoded);
  EXPECT_EQ(dp_wrong, 0);
  EXPECT_EQ(paper_wrong, 0);
  // The extra line is left undecoded (right: it is no sheet). The alignment keeps runs of at
  // least min_run lines on consecutive sheets: the run of three between the miscoloured line and
  // the missing sheet (15..17) is given up with the miscoloured line itself. The extra line has
  // the colour of sheet 23 before it, so which of the two is the sheet is a guess: sheet 23 is
  // left undecoded too. Nothing else is lost.
  ASSERT_EQ(lines[13].color, code.code[23]);
  EXPECT_EQ(dp[13], -1);
  const std::vector<int> undecoded_expected = {4, 5, 6, 7, 12};
  std::vector<int> undecoded;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (dp[i] < 0 && truth[i] >= 0) undecoded.push_back(static_cast<int>(i));
  }
  EXPECT_EQ(undecoded, undecoded_expected);
  // Each bad line spoils the three windows it is part of.
  EXPECT_EQ(paper_undecoded, 12);
}

// A line that may be either of two colours (the two-diode magenta turned towards blue at
// range) is decoded where the pattern has one place for the run, and left undecoded where two
// places fit it: sheets 10..13 are yellow, magenta, yellow, cyan and 17..20 yellow, blue,
// yellow, cyan, so a magenta read as blue fits both. Read as blue with no second colour, the
// run goes to 17..20, four sheets wrong.
TEST(CodedDecoding, ALineOfTwoPossibleColoursIsDecodedOnlyWhereOnePlaceFits) {
  const ColorCode code = paperColorCode();
  const int blue = code.code[18], magenta = code.code[11];
  ASSERT_NE(blue, magenta);
  auto run = [&](int first, int last, int misread) {  // sheets first..last, `misread` as blue
    std::vector<ObservedLine> lines;
    for (int s = first; s <= last; ++s) {
      ObservedLine line{code.code[s], 0.9};
      if (s == misread) {
        line.color = blue;
        line.alt_color = magenta;
      }
      lines.push_back(line);
    }
    return lines;
  };
  std::vector<ObservedLine> ambiguous = run(10, 13, 11);
  EXPECT_EQ(decodeDp(code, ambiguous), std::vector<int>(4, -1));
  ambiguous[1].alt_color = -1;  // a blue line for sure: the other place, wrongly
  EXPECT_EQ(decodeDp(code, ambiguous), (std::vector<int>{17, 18, 19, 20}));
  // With sheet 9 (blue) seen before it, only 9..13 fits: decoded, the ambiguous line too.
  EXPECT_EQ(decodeDp(code, run(9, 13, 11)), (std::vector<int>{9, 10, 11, 12, 13}));
}

// One image row over a scene of planes, with the projector's geometry: the camera at the origin
// looking along z, sheet k through the projector at x = baseline with slope tan_k = t0 + k dt in
// x/z. A surface's inverse depth is linear in the ray's x = (u - c)/f on a plane: 1/z = a + g x.
struct RowScene {
  double f = 1700, c = 960, baseline = 1.0, t0 = -0.3, dt = 0.00606;
  double tanOf(int k) const { return t0 + k * dt; }
  // Where each sheet's plane meets the ray of column u: its depth (NaN behind the camera).
  std::vector<float> ranges(const ColorCode& code, double u) const {
    std::vector<float> r(static_cast<size_t>(code.size()));
    for (int k = 0; k < code.size(); ++k) {
      const double z = baseline / ((u - c) / f - tanOf(k));
      r[static_cast<size_t>(k)] = z > 0 ? static_cast<float>(z) : NAN;
    }
    return r;
  }
  // The column where sheet k meets the plane 1/z = a + g x.
  double columnOn(int k, double a, double g) const {
    return c + f * (tanOf(k) + baseline * a) / (1 - baseline * g);
  }
};

ObservedLine rowLine(const ColorCode& code, const RowScene& scene, int sheet, double u) {
  ObservedLine line{code.code[sheet], 0.9};
  line.u = u;
  line.sheet_range_m = scene.ranges(code, u);
  return line;
}

// One row over a block standing before a board (both facing the camera, at depths board_z and
// block_z): the lines of the sheets first..last on the block, the board's lines beside it (the
// block hides the board where it stands before it), in column order, each with its true sheet.
struct BlockRow {
  std::vector<ObservedLine> lines;
  std::vector<int> truth;
  // Of a decode: the lines given a wrong sheet, and the block's lines given their own.
  int wrong(const std::vector<int>& sheet) const {
    int n = 0;
    for (size_t i = 0; i < sheet.size(); ++i) n += sheet[i] >= 0 && sheet[i] != truth[i];
    return n;
  }
  int blockRight(const std::vector<int>& sheet, int first, int last) const {
    int n = 0;
    for (size_t i = 0; i < sheet.size(); ++i) {
      n += truth[i] >= first && truth[i] <= last && sheet[i] == truth[i];
    }
    return n;
  }
};
BlockRow blockRow(const ColorCode& code, const RowScene& scene, double board_z, double block_z,
                  int first, int last) {
  const double board = 1 / board_z, block = 1 / block_z;
  std::vector<std::pair<double, int>> seen;  // column, sheet
  const double u1 = scene.columnOn(first, block, 0) - 3, u2 = scene.columnOn(last, block, 0) + 3;
  for (int k = 0; k < code.size(); ++k) {
    const double on_board = scene.columnOn(k, board, 0), on_block = scene.columnOn(k, block, 0);
    if (on_block >= u1 && on_block <= u2) {
      seen.emplace_back(on_block, k);
    } else if (on_board < u1 || on_board > u2) {
      seen.emplace_back(on_board, k);
    }
  }
  std::sort(seen.begin(), seen.end());
  BlockRow row;
  for (const auto& [u, k] : seen) {
    row.lines.push_back(rowLine(code, scene, k, u));
    row.truth.push_back(k);
  }
  return row;
}

// A block 20 mm before a board at 1.08 m shifts its lines by 2.8 sheets: they fall near the
// board's places about three sheets on, where those sheets' planes put them on the board. Taken
// so, with the board's run through them, the block's points would lie on the board (the white
// block of the paper's scene at 7.3 degrees: 0.66 % of its points). A cost that grows slowly off
// a sheet's place lets a path through a miscoloured line do that; the default's does not, and
// the block's five lines are decoded as their own sheets.
TEST(CodedDecoding, ABlocksLinesNearTheBoardsPlacesAreNotTakenForTheBoard) {
  const ColorCode code = paperColorCode();
  RowScene scene;
  scene.baseline = 0.96;
  const BlockRow row = blockRow(code, scene, 1.08, 1.06, 36, 40);
  DpDecoderOptions ramp;  // a shallow cost for a match off its place: the board's run wins
  ramp.depth_edge_cost_per_sheet = 1.0;
  const std::vector<int> shallow = decodeDp(code, row.lines, ramp), dp = decodeDp(code, row.lines);
  std::printf("%zu lines, 5 on the block: %d wrong with a shallow cost off the places, %d with "
              "the default; the block's own decoded %d and %d\n", row.lines.size(),
              row.wrong(shallow), row.wrong(dp), row.blockRight(shallow, 36, 40),
              row.blockRight(dp, 36, 40));
  EXPECT_GT(row.wrong(shallow), 0);  // the case is the hard one
  EXPECT_EQ(row.wrong(dp), 0);
  EXPECT_EQ(row.blockRight(dp, 36, 40), 5);
}

// A block 15 mm wide standing 40 mm off a board 1.45 m away shows three sheets across its face
// (the pale block of OwnBlocksOnWhiteAndDarkBoards). Runs of four lines leave them undecoded;
// with the sheets' ranges a run of three, each line where the last one's range puts the next
// sheet, decodes them, and none of the row wrong. The lines a first pass leaves over are
// decoded in runs of four only: without their neighbours three fit the pattern far off.
TEST(CodedDecoding, ANarrowFaceShowingThreeSheetsIsDecoded) {
  const ColorCode code = paperColorCode();
  RowScene scene;  // the coded rig's: the projector 0.5 m beside the camera, sheets 0.2 deg apart
  scene.baseline = 0.5;
  scene.dt = 0.00349;
  scene.t0 = -0.5 / 1.45 - 27 * scene.dt;  // the pattern's middle on the image's at 1.45 m
  // The block's lines 2.6 sheets from the board's places, as the pale block's are.
  const BlockRow row = blockRow(code, scene, 1.45, 1 / (1 / 1.45 + 2.6 * scene.dt / 0.5), 36, 38);
  DpDecoderOptions fours;
  fours.min_run_with_ranges = 4;
  const std::vector<int> four = decodeDp(code, row.lines, fours), dp = decodeDp(code, row.lines);
  std::printf("%zu lines, 3 on the block: runs of 4 decode %d of them (%d wrong), runs of 3 %d "
              "(%d wrong)\n", row.lines.size(), row.blockRight(four, 36, 38), row.wrong(four),
              row.blockRight(dp, 36, 38), row.wrong(dp));
  EXPECT_EQ(row.blockRight(four, 36, 38), 0);
  EXPECT_EQ(row.wrong(four), 0);
  EXPECT_EQ(row.blockRight(dp, 36, 38), 3);
  EXPECT_EQ(row.wrong(dp), 0);
  // The block's three lines alone: decoded with their ranges, not without (a run of three
  // colours alone fits the pattern wrongly too often).
  BlockRow alone;
  for (size_t i = 0; i < row.lines.size(); ++i) {
    if (row.truth[i] < 36 || row.truth[i] > 38) continue;
    alone.lines.push_back(row.lines[i]);
    alone.truth.push_back(row.truth[i]);
  }
  ASSERT_EQ(alone.lines.size(), 3u);
  EXPECT_EQ(alone.blockRight(decodeDp(code, alone.lines), 36, 38), 3);
  for (ObservedLine& l : alone.lines) l.sheet_range_m.clear();
  EXPECT_EQ(alone.blockRight(decodeDp(code, alone.lines), 36, 38), 0);
}

TEST(CodedDecoding, WrongDecodeRatesSideBySide) {
  const ColorCode code = paperColorCode();
  std::printf("%-34s %12s %12s %12s %12s\n", "column noise", "paper wrong", "paper found",
              "DP wrong", "DP found");
  struct Case {
    const char* name;
    double missing, extra, wrong;
  };
  for (const Case& c : {Case{"clean", 0, 0, 0}, Case{"5 % missing", 0.05, 0, 0},
                        Case{"5 % extra", 0, 0.05, 0}, Case{"5 % wrong colour", 0, 0, 0.05},
                        Case{"5 % of each", 0.05, 0.05, 0.05},
                        Case{"10 % of each", 0.10, 0.10, 0.10}}) {
    const Rates paper = score(code, c.missing, c.extra, c.wrong, 400,
                              [&](const std::vector<ObservedLine>& l) { return decodePaper(code, l); });
    const Rates dp = score(code, c.missing, c.extra, c.wrong, 400,
                           [&](const std::vector<ObservedLine>& l) { return decodeDp(code, l); });
    std::printf("%-34s %11.2f%% %11.1f%% %11.2f%% %11.1f%%\n", c.name, 100 * paper.wrong,
                100 * paper.decoded, 100 * dp.wrong, 100 * dp.decoded);
    EXPECT_LE(dp.wrong, paper.wrong + 1e-12) << c.name;
    EXPECT_GE(dp.decoded, paper.decoded) << c.name;
    if (c.missing + c.extra + c.wrong <= 0.05 + 1e-9) {
      EXPECT_LT(dp.wrong, 0.005) << c.name;
      EXPECT_GT(dp.decoded, 0.93) << c.name;
    }
  }
}

// A calibration's sheets as the decoder's pattern: colours, order across the image, and what is
// refused.
Calibration codedCalibration(const ColorCode& code, bool reversed) {
  Calibration cal;
  cal.projector = ProjectorKind::kCoded;
  cal.camera.width = 1920;
  cal.camera.height = 1200;
  cal.camera.fx = cal.camera.fy = 2000;
  cal.camera.cx = 959.5;
  cal.camera.cy = 599.5;
  const std::vector<double> angles = sheetAnglesDeg(code.size());
  for (int i = 0; i < code.size(); ++i) {
    Laser l;
    l.id = 10 + i;
    l.name = "sheet_" + std::to_string(i);
    l.color = code.colors[code.code[i]].name;
    l.wavelength_nm = 520;
    // Sheets through the projector at x = 0.5 m, turned about y; sheet i further left the larger
    // its angle (or the reverse).
    const double a = (reversed ? -1 : 1) * angles[i] * 3.14159265358979 / 180.0;
    const Point3 apex(0.5, 0, 0);
    const Vector3 along = (Point3(0, 0, 1) - apex).normalized();
    const Vector3 dir(std::cos(a) * along.x() + std::sin(a) * along.z(), 0,
                      -std::sin(a) * along.x() + std::cos(a) * along.z());
    l.plane.normal = Vector3(0, 1, 0).cross(dir).normalized();
    l.plane.d = -l.plane.normal.dot(apex);
    cal.lasers.push_back(l);
  }
  return cal;
}

TEST(CodedProjector, FromTheCalibrationsSheets) {
  const ColorCode paper = paperColorCode();
  for (bool reversed : {false, true}) {
    const Calibration cal = codedCalibration(paper, reversed);
    const CodedProjector p = codedProjectorOf(cal);
    EXPECT_EQ(p.code.code, paper.code);
    EXPECT_EQ(p.code.window, 3);  // the shortest window that names every sheet
    ASSERT_EQ(p.laser_ids.size(), 54u);
    EXPECT_EQ(p.laser_ids.front(), 10);
    // Where the sheets cross x at z = 1 m decides the order; the two fans are mirror images.
    const auto x_at = [](const Plane& q) { return -(q.normal.z() + q.d) / q.normal.x(); };
    EXPECT_EQ(p.sheets_ascend_with_u,
              x_at(cal.lasers.front().plane) < x_at(cal.lasers.back().plane));
    EXPECT_NE(p.sheets_ascend_with_u, codedProjectorOf(codedCalibration(paper, !reversed))
                                          .sheets_ascend_with_u);
  }
  // The sheets are read in id order, whatever order the file lists them in.
  Calibration shuffled = codedCalibration(paper, false);
  std::reverse(shuffled.lasers.begin(), shuffled.lasers.end());
  EXPECT_EQ(codedProjectorOf(shuffled).code.code, paper.code);
}

TEST(CodedProjector, RefusesWhatNoDecoderCanRead) {
  const ColorCode paper = paperColorCode();
  auto message = [](const Calibration& cal) {
    try {
      codedProjectorOf(cal);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Calibration cal = codedCalibration(paper, false);
  cal.lasers[5].color = "white";
  EXPECT_NE(message(cal).find("laser 15 is white"), std::string::npos) << message(cal);
  cal = codedCalibration(paper, false);
  cal.lasers[6].color = cal.lasers[5].color;
  EXPECT_NE(message(cal).find("lasers 15 and 16 are neighbouring sheets of one colour"),
            std::string::npos) << message(cal);
  cal = codedCalibration(paper, false);
  cal.lasers.resize(2);
  EXPECT_NE(message(cal).find("at least 3 sheets"), std::string::npos) << message(cal);
  cal = codedCalibration(paper, false);
  for (Laser& l : cal.lasers) l.plane = Plane{Vector3(0, 1, 0), 0.1};
  EXPECT_NE(message(cal).find("parallel to the image rows"), std::string::npos) << message(cal);
  // Two colours in turn: every window repeats, whatever its length.
  cal = codedCalibration(paper, false);
  for (size_t i = 0; i < cal.lasers.size(); ++i) cal.lasers[i].color = i % 2 ? "red" : "cyan";
  EXPECT_NE(message(cal).find("no window of up to 6 sheets"), std::string::npos) << message(cal);

  // The calibration file refuses a coded projector whose lasers are no pattern, naming the key.
  const std::string coded_yaml = calibrationToYaml(codedCalibration(paper, false));
  EXPECT_NO_THROW(parseCalibration(coded_yaml, "coded.yaml"));
  std::string two = "projector: coded\n" + coded_yaml.substr(coded_yaml.find("camera:"));
  two = two.substr(0, two.find("  - id: 12")) + two.substr(two.find("rotor_T_camera:"));
  try {
    parseCalibration(two, "two.yaml");
    ADD_FAILURE() << "a coded calibration of 2 sheets was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("projector"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at least 3 sheets"), std::string::npos) << e.what();
  }
  EXPECT_EQ(parseCalibration(coded_yaml, "coded.yaml").projector, ProjectorKind::kCoded);
}

TEST(CodedProjector, ColorCodeFromASequenceRefusesRepeatedWindows) {
  const ColorCode paper = paperColorCode();
  EXPECT_EQ(colorCodeFromSequence(paper.colors, 3, paper.code).sheetOfWindow(
                {paper.code[7], paper.code[8], paper.code[9]}), 7);
  std::vector<int> repeated = paper.code;
  repeated.insert(repeated.end(), paper.code.begin(), paper.code.begin() + 3);
  try {
    colorCodeFromSequence(paper.colors, 3, repeated);
    ADD_FAILURE() << "a repeated window was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("repeat those of sheets 0..2"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(colorCodeFromSequence(paper.colors, 3, {0, 1, 9}), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
