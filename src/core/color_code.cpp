#include "scanner/core/color_code.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <stdexcept>

namespace scanner {
namespace {

// Colour pairs that may be neighbours.
std::vector<std::vector<bool>> allowedNeighbours(const ColorCodeOptions& o) {
  const size_t k = o.colors.size();
  std::vector<std::vector<bool>> ok(k, std::vector<bool>(k, false));
  for (size_t a = 0; a < k; ++a) {
    for (size_t b = 0; b < k; ++b) {
      ok[a][b] = a != b &&
                 hueDistanceDeg(o.colors[a].hue_deg, o.colors[b].hue_deg) >=
                     o.min_neighbour_hue_deg - 1e-9;
    }
  }
  return ok;
}

void checkOptions(const ColorCodeOptions& o) {
  if (o.colors.size() < 2) throw std::invalid_argument("a colour code needs at least 2 colours");
  if (o.window < 1 || o.window > 8) throw std::invalid_argument("the window must lie in 1..8");
  if (o.length < o.window) {
    throw std::invalid_argument("a colour code of " + std::to_string(o.length) +
                                " sheets is shorter than its window (" +
                                std::to_string(o.window) + ")");
  }
}

}  // namespace

double hueDistanceDeg(double a_deg, double b_deg) {
  const double d = std::fmod(std::abs(a_deg - b_deg), 360.0);
  return std::min(d, 360.0 - d);
}

const std::vector<CodeColor>& sixColors() {
  static const std::vector<CodeColor> colors = {{"red", 0.0},   {"yellow", 60.0},
                                                {"green", 120.0}, {"cyan", 180.0},
                                                {"blue", 240.0},  {"magenta", 300.0}};
  return colors;
}

int ColorCode::sheetOfWindow(const std::vector<int>& colors_in_window) const {
  const auto it = window_start_.find(colors_in_window);
  return it == window_start_.end() ? -1 : it->second;
}

std::vector<int> deBruijnSequence(int k, int n) {
  if (k < 2 || n < 1 || std::pow(static_cast<double>(k), n) > 1e6) {
    throw std::invalid_argument("de Bruijn B(k, n) needs k >= 2, n >= 1 and k^n <= 10^6");
  }
  // The FKM algorithm: the concatenation of the Lyndon words whose length divides n.
  std::vector<int> a(static_cast<size_t>(k * n), 0), sequence;
  std::function<void(int, int)> db = [&](int t, int p) {
    if (t > n) {
      if (n % p == 0) sequence.insert(sequence.end(), a.begin() + 1, a.begin() + p + 1);
    } else {
      a[t] = a[t - p];
      db(t + 1, p);
      for (int j = a[t - p] + 1; j < k; ++j) {
        a[t] = j;
        db(t + 1, t);
      }
    }
  };
  db(1, 1);
  return sequence;
}

int maxColorCodeLength(const ColorCodeOptions& o) {
  checkOptions(o);
  const auto ok = allowedNeighbours(o);
  // Windows are paths of `window` colours along allowed neighbour pairs: count them.
  const size_t k = o.colors.size();
  std::vector<double> paths(k, 1.0);
  for (int step = 1; step < o.window; ++step) {
    std::vector<double> next(k, 0.0);
    for (size_t a = 0; a < k; ++a) {
      for (size_t b = 0; b < k; ++b) {
        if (ok[a][b]) next[b] += paths[a];
      }
    }
    paths = next;
  }
  double windows = 0;
  for (double p : paths) windows += p;
  return static_cast<int>(std::min(windows + o.window - 1, 1e6));
}

ColorCode generateColorCode(const ColorCodeOptions& o) {
  checkOptions(o);
  const int most = maxColorCodeLength(o);
  if (o.length > most) {
    throw std::invalid_argument(
        "no colour code of " + std::to_string(o.length) + " sheets exists with " +
        std::to_string(o.colors.size()) + " colours, unique windows of " +
        std::to_string(o.window) + " and neighbours at least " +
        std::to_string(o.min_neighbour_hue_deg) + " degrees apart in hue; at most " +
        std::to_string(most) + " sheets (more colours, a longer window or a smaller separation "
        "allow more)");
  }
  const auto ok = allowedNeighbours(o);
  const int k = static_cast<int>(o.colors.size());
  // Depth-first search over colours with backtracking: extend by the allowed colour whose new
  // window is unused, trying colours in an order that rotates with the position, so that the
  // pattern uses every colour about equally.
  std::vector<int> code;
  std::set<std::vector<int>> used;
  std::function<bool()> extend = [&]() -> bool {
    if (static_cast<int>(code.size()) == o.length) return true;
    for (int j = 0; j < k; ++j) {
      const int c = (j + static_cast<int>(code.size())) % k;
      if (!code.empty() && !ok[code.back()][c]) continue;
      std::vector<int> window;
      if (static_cast<int>(code.size()) + 1 >= o.window) {
        window.assign(code.end() - (o.window - 1), code.end());
        window.push_back(c);
        if (used.count(window)) continue;
        used.insert(window);
      }
      code.push_back(c);
      if (extend()) return true;
      code.pop_back();
      if (!window.empty()) used.erase(window);
    }
    return false;
  };
  if (!extend()) {
    throw std::invalid_argument("no colour code of " + std::to_string(o.length) +
                                " sheets found for these constraints");
  }
  return colorCodeFromSequence(o.colors, o.window, code);
}

ColorCode colorCodeFromSequence(const std::vector<CodeColor>& colors, int window,
                                const std::vector<int>& code) {
  if (window < 1) throw std::invalid_argument("a colour code's window must be at least 1");
  ColorCode result;
  result.colors = colors;
  result.window = window;
  result.code = code;
  for (size_t s = 0; s < code.size(); ++s) {
    if (code[s] < 0 || code[s] >= static_cast<int>(colors.size())) {
      throw std::invalid_argument("sheet " + std::to_string(s) + " has colour index " +
                                  std::to_string(code[s]) + " of " +
                                  std::to_string(colors.size()) + " colours");
    }
  }
  for (int s = 0; s + window <= static_cast<int>(code.size()); ++s) {
    const auto [at, fresh] = result.window_start_.emplace(
        std::vector<int>(code.begin() + s, code.begin() + s + window), s);
    if (!fresh) {
      throw std::invalid_argument("the colours of sheets " + std::to_string(s) + ".." +
                                  std::to_string(s + window - 1) + " repeat those of sheets " +
                                  std::to_string(at->second) + ".." +
                                  std::to_string(at->second + window - 1) +
                                  ": a window of " + std::to_string(window) +
                                  " neighbouring colours must name one sheet");
    }
  }
  return result;
}

bool isValidColorCode(const ColorCode& code, double min_neighbour_hue_deg) {
  std::set<std::vector<int>> seen;
  for (int s = 0; s < code.size(); ++s) {
    const int c = code.code[s];
    if (c < 0 || c >= static_cast<int>(code.colors.size())) return false;
    if (s > 0) {
      const int b = code.code[s - 1];
      if (b == c || hueDistanceDeg(code.colors[b].hue_deg, code.colors[c].hue_deg) <
                        min_neighbour_hue_deg - 1e-9) {
        return false;
      }
    }
    if (s + code.window <= code.size() &&
        !seen.insert(std::vector<int>(code.code.begin() + s, code.code.begin() + s + code.window))
             .second) {
      return false;
    }
  }
  return true;
}

ColorCode paperColorCode() { return generateColorCode(ColorCodeOptions()); }

std::vector<double> sheetAnglesDeg(int sheets, double first_deg, double last_deg) {
  if (sheets < 1) throw std::invalid_argument("a pattern needs at least one sheet");
  std::vector<double> angles(static_cast<size_t>(sheets), first_deg);
  for (int i = 1; i < sheets; ++i) {
    angles[i] = first_deg + (last_deg - first_deg) * i / (sheets - 1);
  }
  return angles;
}

}  // namespace scanner
