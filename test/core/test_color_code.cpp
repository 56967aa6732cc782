#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "scanner/core/calibration.h"
#include "scanner/core/color_code.h"

namespace scanner {
namespace {

TEST(DeBruijn, EveryWindowOnceCyclically) {
  for (auto [k, n] : {std::pair<int, int>{2, 3}, {3, 3}, {6, 3}, {4, 4}}) {
    const std::vector<int> s = deBruijnSequence(k, n);
    ASSERT_EQ(static_cast<double>(s.size()), std::pow(k, n)) << k << "," << n;
    std::set<std::vector<int>> windows;
    for (size_t i = 0; i < s.size(); ++i) {
      std::vector<int> w;
      for (int j = 0; j < n; ++j) w.push_back(s[(i + j) % s.size()]);
      windows.insert(w);
    }
    EXPECT_EQ(windows.size(), s.size()) << k << "," << n;
  }
  // B(2, 3) in the FKM order.
  EXPECT_EQ(deBruijnSequence(2, 3), (std::vector<int>{0, 0, 0, 1, 0, 1, 1, 1}));
  EXPECT_THROW(deBruijnSequence(1, 3), std::invalid_argument);
}

TEST(ColorCode, ThePapersPatternFiftyFourSheetsInSixColours) {
  const ColorCode code = paperColorCode();
  ASSERT_EQ(code.size(), 54);
  EXPECT_EQ(code.colors.size(), 6u);
  EXPECT_TRUE(isValidColorCode(code, 120.0));
  // Six colours, each with three possible neighbours: 6 x 3 x 3 = 54 windows, so at most 56
  // sheets; the pattern uses 52 of the windows.
  EXPECT_EQ(maxColorCodeLength(ColorCodeOptions()), 56);
  // Every window of three is found again, at its own sheet.
  for (int s = 0; s + 3 <= code.size(); ++s) {
    EXPECT_EQ(code.sheetOfWindow({code.code[s], code.code[s + 1], code.code[s + 2]}), s);
  }
  // Every colour is used, none more than twice as often as another, and all are laser colours.
  std::vector<int> uses(6, 0);
  for (int c : code.code) ++uses[c];
  EXPECT_GE(*std::min_element(uses.begin(), uses.end()) * 2,
            *std::max_element(uses.begin(), uses.end()));
  for (const CodeColor& c : code.colors) {
    EXPECT_NE(std::find(laserColors().begin(), laserColors().end(), c.name), laserColors().end());
  }
  // Neighbours are never next to each other on the hue wheel (red-yellow, green-cyan, ...).
  for (int s = 1; s < code.size(); ++s) {
    const int d = std::abs(code.code[s] - code.code[s - 1]);
    EXPECT_TRUE(d >= 2 && d <= 4) << "sheets " << s - 1 << " and " << s;
  }
}

TEST(ColorCode, ImpossibleRequestsSayWhatIsPossible) {
  ColorCodeOptions o;
  o.length = 57;
  try {
    generateColorCode(o);
    FAIL() << "57 sheets accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at most 56 sheets"), std::string::npos) << e.what();
  }
  o.length = 56;  // the longest there is: every window used once
  EXPECT_TRUE(isValidColorCode(generateColorCode(o), 120.0));
  o.min_neighbour_hue_deg = 60.0;  // any two different colours
  o.length = 150;                  // 6 x 5 x 5 windows
  EXPECT_TRUE(isValidColorCode(generateColorCode(o), 60.0));
}

TEST(ColorCode, ValidityCheckCatchesRepeatsAndCloseHues) {
  ColorCode code = paperColorCode();
  ColorCode repeated = code;
  repeated.code[10] = repeated.code[9];
  EXPECT_FALSE(isValidColorCode(repeated, 120.0));
  ColorCode doubled = code;
  // Copy the first window over a later one: it occurs twice.
  std::copy(code.code.begin(), code.code.begin() + 3, doubled.code.begin() + 30);
  EXPECT_FALSE(isValidColorCode(doubled, 0.0));
}

TEST(ColorCode, SheetAnglesSpanThePapersRange) {
  const std::vector<double> a = sheetAnglesDeg(54);
  ASSERT_EQ(a.size(), 54u);
  EXPECT_DOUBLE_EQ(a.front(), -5.4);
  EXPECT_DOUBLE_EQ(a.back(), 3.5);
  EXPECT_NEAR(a[1] - a[0], 8.9 / 53, 1e-12);
}

}  // namespace
}  // namespace scanner
