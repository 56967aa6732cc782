#include "scanner/core/coded_decoding.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace scanner {

std::vector<int> decodePaper(const ColorCode& code, const std::vector<ObservedLine>& lines,
                             const PaperDecoderOptions& options) {
  const int m = static_cast<int>(lines.size());
  const int n = code.window;
  const int half = n / 2;
  std::vector<int> index(lines.size(), -1);
  // The window centred on each line (for n = 3: the line and its two neighbours).
  for (int i = half; i + (n - 1 - half) < m; ++i) {
    std::vector<int> window;
    for (int j = i - half; j <= i + (n - 1 - half); ++j) window.push_back(lines[j].color);
    if (std::find(window.begin(), window.end(), -1) != window.end()) continue;
    const int start = code.sheetOfWindow(window);
    if (start >= 0) index[i] = start + half;
  }
  // Far from the moving average of (index - position): removed. Then along v the index never
  // decreases: an index below the last one kept is removed.
  std::vector<int> out(index.size(), -1);
  int last = -1;
  for (int i = 0; i < m; ++i) {
    if (index[i] < 0) continue;
    double sum = 0;
    int count = 0;
    for (int j = std::max(0, i - options.average_window);
         j <= std::min(m - 1, i + options.average_window); ++j) {
      if (j != i && index[j] >= 0) {
        sum += index[j] - j;
        ++count;
      }
    }
    if (count > 0 && std::abs((index[i] - i) - sum / count) > options.max_deviation) continue;
    if (index[i] <= last) continue;
    out[i] = index[i];
    last = index[i];
  }
  return out;
}

namespace {

// One monotone alignment of the lines `which` (in order) to the sheets; sheet per entry or -1.
std::vector<int> alignOnce(const ColorCode& code, const std::vector<ObservedLine>& lines,
                           const std::vector<int>& which, const DpDecoderOptions& o) {
  const int m = static_cast<int>(which.size());
  const int sheets = code.size();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // cost[i][s + 1]: the best alignment of the first i lines whose last matched sheet is s
  // (s = -1: none yet). Leading and trailing sheets are free to be unseen.
  std::vector<std::vector<double>> cost(m + 1, std::vector<double>(sheets + 1, kInf));
  std::vector<std::vector<int>> from(m + 1, std::vector<int>(sheets + 1, -2));
  cost[0][0] = 0.0;
  for (int i = 0; i < m; ++i) {
    const ObservedLine& line = lines[which[i]];
    // Extra: the state carries over.
    for (int s = 0; s <= sheets; ++s) {
      if (cost[i][s] + o.extra_line_cost < cost[i + 1][s]) {
        cost[i + 1][s] = cost[i][s] + o.extra_line_cost;
        from[i + 1][s] = s;
      }
    }
    // Matched to sheet t after the last matched s: the skipped sheets in between cost, unless
    // nothing was matched yet. A running minimum over s makes it linear in the sheets.
    double best = kInf;  // min over s of cost[i][s + 1] - missing * s, for s < t
    int best_s = -2;
    for (int t = 0; t < sheets; ++t) {
      // candidates: s = -1 (free start), or s in [0, t - 1]
      double start = cost[i][0];
      double via = best + o.missing_sheet_cost * (t - 1);
      double prior;
      int prior_state;
      if (start <= via) {
        prior = start;
        prior_state = 0;
      } else {
        prior = via;
        prior_state = best_s;
      }
      const double color_cost = line.color < 0 ? o.unknown_color_cost
                                : line.color == code.code[t]
                                    ? 0.0
                                    : o.wrong_color_cost * std::max(0.1, line.confidence);
      if (prior + color_cost < cost[i + 1][t + 1]) {
        cost[i + 1][t + 1] = prior + color_cost;
        from[i + 1][t + 1] = -3 - prior_state;  // matched; came from state prior_state
      }
      const double here = cost[i][t + 1] - o.missing_sheet_cost * t;
      if (here < best) {
        best = here;
        best_s = t + 1;
      }
    }
  }
  int state = static_cast<int>(std::min_element(cost[m].begin(), cost[m].end()) - cost[m].begin());
  std::vector<int> sheet(m, -1);
  for (int i = m; i > 0; --i) {
    const int f = from[i][state];
    if (f <= -3) {
      sheet[i - 1] = state - 1;
      state = -3 - f;
    } else {
      state = f;
    }
  }
  // Keep the matches that lie in runs of lines with their own colours on consecutive sheets
  // (allowing an unseen sheet inside a run doubles the wrong decodes caused by extra lines).
  std::vector<int> kept(m, -1);
  int run_start = 0;
  for (int i = 0; i <= m; ++i) {
    const bool continues = i < m && sheet[i] >= 0 && lines[which[i]].color == code.code[sheet[i]] &&
                           i > run_start && sheet[i - 1] >= 0 && sheet[i] == sheet[i - 1] + 1;
    if (!continues) {
      if (i - run_start >= o.min_run) {
        for (int j = run_start; j < i; ++j) kept[j] = sheet[j];
      }
      run_start = i;
      if (i < m && !(sheet[i] >= 0 && lines[which[i]].color == code.code[sheet[i]])) {
        run_start = i + 1;
      }
    }
  }
  // Lines inside a run's span whose colour was wrong still take their sheet when both
  // neighbours are kept and the sheets around them leave exactly their place.
  for (int i = 1; i + 1 < m; ++i) {
    if (kept[i] < 0 && sheet[i] >= 0 && kept[i - 1] >= 0 && kept[i + 1] >= 0 &&
        kept[i - 1] + 1 == sheet[i] && sheet[i] + 1 == kept[i + 1]) {
      kept[i] = sheet[i];
    }
  }
  // Two neighbouring lines of one colour, only one of them kept, cannot be neighbouring sheets
  // (those differ in colour) unless the alignment put an unseen sheet between them: otherwise
  // which one is the extra is a guess, so neither is decoded.
  for (int i = 0; i + 1 < m; ++i) {
    const bool sheet_between = sheet[i] >= 0 && sheet[i + 1] >= sheet[i] + 2;
    if (lines[which[i]].color >= 0 && lines[which[i]].color == lines[which[i + 1]].color &&
        (kept[i] < 0) != (kept[i + 1] < 0) && !sheet_between) {
      kept[i] = kept[i + 1] = -1;
    }
  }
  return kept;
}

}  // namespace

std::vector<int> decodeDp(const ColorCode& code, const std::vector<ObservedLine>& lines,
                          const DpDecoderOptions& options) {
  std::vector<int> out(lines.size(), -1);
  std::vector<int> left(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) left[i] = static_cast<int>(i);
  for (int pass = 0; pass < options.passes && left.size() >= static_cast<size_t>(options.min_run);
       ++pass) {
    const std::vector<int> sheet = alignOnce(code, lines, left, options);
    std::vector<int> next;
    for (size_t j = 0; j < left.size(); ++j) {
      if (sheet[j] >= 0) {
        out[left[j]] = sheet[j];
      } else {
        next.push_back(left[j]);
      }
    }
    if (next.size() == left.size()) break;
    left.swap(next);
  }
  return out;
}

std::vector<RowCrossing> rowCrossings(const std::vector<ColoredPolyline>& lines, int row,
                                      bool sheets_ascend_with_u) {
  std::vector<RowCrossing> crossing;
  for (size_t i = 0; i < lines.size(); ++i) {
    // The centre nearest the row, if one lies within half a pixel of it.
    float best = 0.5f;
    const ColoredLinePoint* at = nullptr;
    for (const ColoredLinePoint& p : lines[i].points) {
      const float d = std::abs(p.point.v - static_cast<float>(row));
      if (d <= best) {
        best = d;
        at = &p;
      }
    }
    if (at) crossing.push_back(RowCrossing{i, at->point.u});
  }
  std::sort(crossing.begin(), crossing.end(), [&](const RowCrossing& a, const RowCrossing& b) {
    return sheets_ascend_with_u ? a.u < b.u : a.u > b.u;
  });
  return crossing;
}

std::vector<int> decodeFrameLines(const ColorCode& code, const std::vector<ColoredPolyline>& lines,
                                  int image_rows, bool sheets_ascend_with_u, CodedDecoder decoder,
                                  int row_step) {
  std::vector<std::map<int, int>> votes(lines.size());
  std::vector<int> decoded_rows(lines.size(), 0);
  for (int row = 0; row < image_rows; row += std::max(1, row_step)) {
    const std::vector<RowCrossing> crossing = rowCrossings(lines, row, sheets_ascend_with_u);
    if (crossing.empty()) continue;
    std::vector<ObservedLine> observed;
    for (const RowCrossing& c : crossing) {
      observed.push_back(ObservedLine{lines[c.line].color, lines[c.line].confidence});
    }
    const std::vector<int> sheet =
        decoder == CodedDecoder::kDp ? decodeDp(code, observed) : decodePaper(code, observed);
    for (size_t k = 0; k < crossing.size(); ++k) {
      if (sheet[k] < 0) continue;
      ++votes[crossing[k].line][sheet[k]];
      ++decoded_rows[crossing[k].line];
    }
  }
  std::vector<int> result(lines.size(), -1);
  for (size_t i = 0; i < lines.size(); ++i) {
    for (const auto& [sheet, n] : votes[i]) {
      if (2 * n > decoded_rows[i]) result[i] = sheet;
    }
  }
  return result;
}

CodedProjector codedProjectorOf(const Calibration& calibration) {
  std::vector<Laser> sheets = calibration.lasers;
  std::sort(sheets.begin(), sheets.end(), [](const Laser& a, const Laser& b) { return a.id < b.id; });
  if (sheets.size() < 3) {
    throw std::invalid_argument("a coded projector needs at least 3 sheets; the calibration has " +
                                std::to_string(sheets.size()));
  }
  std::vector<CodeColor> colors;  // those the sheets use, in sixColors() order
  for (const CodeColor& c : sixColors()) {
    for (const Laser& l : sheets) {
      if (l.color == c.name) {
        colors.push_back(c);
        break;
      }
    }
  }
  CodedProjector projector;
  std::vector<int> code;
  for (size_t i = 0; i < sheets.size(); ++i) {
    const Laser& l = sheets[i];
    const auto at = std::find_if(colors.begin(), colors.end(),
                                 [&](const CodeColor& c) { return c.name == l.color; });
    if (at == colors.end()) {
      throw std::invalid_argument("laser " + std::to_string(l.id) + " is " + l.color +
                                  ", which is no colour of the coded pattern (red, yellow, green, "
                                  "cyan, blue, magenta)");
    }
    code.push_back(static_cast<int>(at - colors.begin()));
    if (i > 0 && code[i] == code[i - 1]) {
      throw std::invalid_argument("lasers " + std::to_string(sheets[i - 1].id) + " and " +
                                  std::to_string(l.id) + " are neighbouring sheets of one colour (" +
                                  l.color + "), which no decoder can tell apart");
    }
    projector.laser_ids.push_back(l.id);
  }
  std::string last_error;
  for (int window = 1; window <= 6 && projector.code.code.empty(); ++window) {
    try {
      projector.code = colorCodeFromSequence(colors, window, code);
    } catch (const std::invalid_argument& e) {
      last_error = e.what();
    }
  }
  if (projector.code.code.empty()) {
    throw std::invalid_argument("no window of up to 6 sheets names one sheet (" + last_error + ")");
  }
  // Where sheets 0 and N-1 cross the row of the optical axis at z = 1 m: x = -(n_z + d) / n_x.
  auto crossing_x = [](const Plane& p) {
    if (std::abs(p.normal.x()) < 1e-3) {
      throw std::invalid_argument("a sheet's plane is parallel to the image rows (normal " +
                                  std::to_string(p.normal.x()) + ", " +
                                  std::to_string(p.normal.y()) + ", " +
                                  std::to_string(p.normal.z()) +
                                  "); the decoder reads the sheets across the rows");
    }
    return -(p.normal.z() + p.d) / p.normal.x();
  };
  projector.sheets_ascend_with_u = crossing_x(sheets.front().plane) < crossing_x(sheets.back().plane);
  return projector;
}

CodedLineExtractor::CodedLineExtractor(const CodedProjector& projector,
                                       const CodedLineExtractorOptions& options)
    : projector_(projector), options_(options) {
  if (options_.row_step < 1) throw std::invalid_argument("row_step must be at least 1");
  if (!(options_.extraction.high_pass_sigma_px > 0)) {
    throw std::invalid_argument("the coded projector's high-pass sigma must be > 0 px (the "
                                "paper's image minus its blur; 5 px by default)");
  }
  std::vector<double>& hues = options_.extraction.expected_hues_deg;
  hues.clear();
  for (const CodeColor& c : projector_.code.colors) {
    const auto named = options_.hues_deg.find(c.name);
    hues.push_back(named == options_.hues_deg.end() ? c.hue_deg : named->second);
  }
  for (const auto& named : options_.hues_deg) {
    const auto& colors = projector_.code.colors;
    if (std::none_of(colors.begin(), colors.end(),
                     [&](const CodeColor& c) { return c.name == named.first; })) {
      throw std::invalid_argument("a hue is given for " + named.first +
                                  ", which no sheet of the projector has");
    }
  }
}

LineDetections CodedLineExtractor::extract(const cv::Mat& image, const std::string& encoding) const {
  const std::vector<ColoredPolyline> lines =
      extractColoredLines(image, encoding, projector_.code, options_.extraction);
  const std::vector<int> sheets =
      decodeFrameLines(projector_.code, lines, image.rows, projector_.sheets_ascend_with_u,
                       options_.decoder, options_.row_step);
  LineDetections out;
  out.lines.resize(lines.size());
  out.line_laser_ids.resize(lines.size(), -1);
  for (size_t i = 0; i < lines.size(); ++i) {
    out.lines[i].points.reserve(lines[i].points.size());
    for (const ColoredLinePoint& p : lines[i].points) out.lines[i].points.push_back(p.point);
    if (sheets[i] >= 0) out.line_laser_ids[i] = projector_.laser_ids[static_cast<size_t>(sheets[i])];
  }
  return out;
}

}  // namespace scanner
