// Colour-coded sheet sequences for the single-shot multi-line projector: every window of n
// neighbouring sheets has a colour sequence that occurs once in the pattern (a De Bruijn-type
// sequence), so the sheet of a detected line is known from its own colour and its neighbours'.
// ROS-free.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace scanner {

// A projector colour, with its hue (degrees on the HSV wheel) for the separation constraint.
struct CodeColor {
  std::string name;     // one of laserColors() (calibration.h)
  double hue_deg = 0.0;
};

// The distance of two hues on the colour wheel, degrees (0..180).
double hueDistanceDeg(double a_deg, double b_deg);

// The six colours of the preset pattern, 60 degrees apart on the hue wheel: red 0, yellow 60,
// green 120, cyan 180, blue 240, magenta 300.
const std::vector<CodeColor>& sixColors();

struct ColorCodeOptions {
  std::vector<CodeColor> colors = sixColors();  // the alphabet, k = colors.size()
  int window = 3;                  // n: every run of n neighbouring colours is unique
  int length = 54;                 // sheets in the pattern
  // Neighbouring sheets differ in hue by at least this (circular): so that under water, where
  // red fades first and hues shift, neighbours stay apart. 120 on six colours leaves each colour
  // three possible neighbours.
  double min_neighbour_hue_deg = 120.0;
};

// A colour sequence: sheet i has colour colors[code[i]].
struct ColorCode {
  std::vector<CodeColor> colors;
  int window = 3;
  std::vector<int> code;  // colour index per sheet, in projection order

  // The sheet whose window [s, s + window) has these colour indices, or -1 if none.
  int sheetOfWindow(const std::vector<int>& colors_in_window) const;
  // How many sheets the pattern has.
  int size() const { return static_cast<int>(code.size()); }

 private:
  friend ColorCode colorCodeFromSequence(const std::vector<CodeColor>& colors, int window,
                                         const std::vector<int>& code);
  std::map<std::vector<int>, int> window_start_;
};

// The classic De Bruijn sequence B(k, n) (Lyndon words, in lexicographic order; cyclic, length
// k^n). Throws std::invalid_argument for k < 2 or n < 1 or k^n beyond 10^6.
std::vector<int> deBruijnSequence(int k, int n);

// The longest-first search for a sequence of options.length colours in which every window is
// unique and neighbours keep the hue separation; deterministic. Throws std::invalid_argument when
// the options are impossible (e.g. more sheets than distinct windows allow), saying the most
// sheets they allow.
ColorCode generateColorCode(const ColorCodeOptions& options);

// The code of a given sequence (code[i]: the colour index of sheet i), e.g. the sheets a
// calibration file lists. Throws std::invalid_argument naming the sheets when a colour index is out
// of range or two windows of `window` colours repeat.
ColorCode colorCodeFromSequence(const std::vector<CodeColor>& colors, int window,
                                const std::vector<int>& code);

// The longest sequence the constraints allow: (number of allowed windows) + window - 1.
int maxColorCodeLength(const ColorCodeOptions& options);

// True when every window is unique and every neighbour pair keeps the hue separation.
bool isValidColorCode(const ColorCode& code, double min_neighbour_hue_deg);

// The preset of the coded-projector paper: 54 sheets in 6 colours, every window of 3 unique.
ColorCode paperColorCode();

// Evenly spaced sheet angles in degrees, from first_deg to last_deg (the paper's -5.4 to 3.5).
std::vector<double> sheetAnglesDeg(int sheets, double first_deg = -5.4, double last_deg = 3.5);

}  // namespace scanner
