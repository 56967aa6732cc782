#include "scanner/core/coded_decoding.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <tuple>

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
    if (start >= 0 && start + half >= lines[i].first_sheet && start + half <= lines[i].last_sheet) {
      index[i] = start + half;
    }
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

bool fitsColor(const ObservedLine& line, int color) {
  return line.color >= 0 && (line.color == color || line.alt_color == color);
}

// The fractional sheet at which the line's ray meets range r (between the two sheets whose
// ranges bracket it; the ranges run monotonically over the sheets that meet it in front). Up to
// one sheet beyond the first or the last it is extrapolated (a surface's range followed to the
// pattern's last line falls a little either side of it); NaN farther out.
double sheetAtRange(const std::vector<float>& ranges, double r) {
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  int lo = 0, hi = static_cast<int>(ranges.size()) - 1;
  while (lo <= hi && std::isnan(ranges[static_cast<size_t>(lo)])) ++lo;
  while (hi >= lo && std::isnan(ranges[static_cast<size_t>(hi)])) --hi;
  if (hi <= lo || std::isnan(r)) return kNan;
  const double first = ranges[static_cast<size_t>(lo)], last = ranges[static_cast<size_t>(hi)];
  if (r < std::min(first, last) || r > std::max(first, last)) {
    const double second = ranges[static_cast<size_t>(lo + 1)];
    const double before = ranges[static_cast<size_t>(hi - 1)];
    const bool below_first = (r - first) * (last - first) < 0;
    const double out = below_first ? lo + (r - first) / (second - first)
                                   : hi + (r - last) / (last - before);
    if (std::isnan(out) || out < lo - 1.0 || out > hi + 1.0) return kNan;
    return out;
  }
  const bool rising = last > first;
  while (hi - lo > 1) {  // r lies between the ranges of sheets lo and hi
    const int mid = (lo + hi) / 2;
    const double at = ranges[static_cast<size_t>(mid)];
    if (std::isnan(at)) return kNan;
    ((at <= r) == rising ? lo : hi) = mid;
  }
  const double a = ranges[static_cast<size_t>(lo)], b = ranges[static_cast<size_t>(hi)];
  return a == b ? lo : lo + (r - a) / (b - a);
}

// Whether another place in the pattern fits every line of the run [a, b) (each its colour or
// its second, within its band) as well as sheets sheet[a..b).
bool placedUniquely(const ColorCode& code, const std::vector<ObservedLine>& lines,
                    const std::vector<int>& which, const std::vector<int>& sheet, int a, int b) {
  const int sheets = code.size();
  for (int shift = -sheets; shift <= sheets; ++shift) {
    if (shift == 0) continue;
    bool fits = true;
    for (int j = a; j < b && fits; ++j) {
      const ObservedLine& line = lines[which[j]];
      const int t = sheet[j] + shift;
      fits = t >= 0 && t < sheets && t >= line.first_sheet && t <= line.last_sheet &&
             fitsColor(line, code.code[t]);
    }
    if (fits) return false;
  }
  return true;
}

// A rows x cols table in one allocation, read and written as t[i][j]: the alignment runs for
// every decoded image row, and a vector per table row would cost more than its arithmetic.
template <typename T>
class Table {
 public:
  Table(int rows, int cols, T value)
      : cols_(cols), cells_(static_cast<size_t>(rows) * cols, value) {}
  T* operator[](int row) { return cells_.data() + static_cast<size_t>(row) * cols_; }
  const T* operator[](int row) const { return cells_.data() + static_cast<size_t>(row) * cols_; }

 private:
  int cols_;
  std::vector<T> cells_;
};

// One monotone alignment of the lines `which` (in order) to the sheets; sheet per entry or -1.
std::vector<int> alignOnce(const ColorCode& code, const std::vector<ObservedLine>& lines,
                           const std::vector<int>& which, const DpDecoderOptions& o,
                           bool first_pass) {
  const int m = static_cast<int>(which.size());
  const int sheets = code.size();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double kNoRange = std::numeric_limits<double>::quiet_NaN();
  const bool geometry = std::all_of(which.begin(), which.end(), [&](int w) {
    return static_cast<int>(lines[w].sheet_range_m.size()) == sheets;
  });
  // With the geometry, skipped sheets cost little and an edge costs; without, each skip costs.
  const double skip_cost = geometry ? o.unseen_sheet_cost : o.missing_sheet_cost;
  const int near = geometry ? std::max(1, o.max_continuous_skip + 1) : 0;
  // cost[i][s + 1]: the best alignment of the first i lines whose last matched sheet is s
  // (s = -1: none yet). Leading and trailing sheets are free to be unseen. range[i][s + 1]: the
  // range of that alignment's last matched line, column[i][s + 1] its column and slope[i][s + 1]
  // how its range changed from the match before it on the same surface (per px; 0 after an
  // edge or without the columns).
  Table<double> cost(m + 1, sheets + 1, kInf), range(m + 1, sheets + 1, kNoRange),
      column(m + 1, sheets + 1, kNoRange), slope(m + 1, sheets + 1, 0.0);
  Table<int> from(m + 1, sheets + 1, -2);
  cost[0][0] = 0.0;
  // Cost of a match e sheets from where the last range puts it: none within the tolerance, then
  // growing with e up to a depth edge's.
  auto offPlace = [&](double e) {
    return e <= o.continuity_tolerance_sheets
               ? 0.0
               : std::min(o.depth_edge_cost,
                          o.depth_edge_cost_per_sheet * (e - o.continuity_tolerance_sheets));
  };
  std::vector<double> at(sheets);  // per line: where each state's last range puts it, in sheets
  for (int i = 0; i < m; ++i) {
    const ObservedLine& line = lines[which[i]];
    // Extra: the state carries over.
    for (int s = 0; s <= sheets; ++s) {
      if (cost[i][s] + o.extra_line_cost < cost[i + 1][s]) {
        cost[i + 1][s] = cost[i][s] + o.extra_line_cost;
        from[i + 1][s] = s;
        range[i + 1][s] = range[i][s];
        column[i + 1][s] = column[i][s];
        slope[i + 1][s] = slope[i][s];
      }
    }
    // Where each state's last range, followed along its slope to this line's column, puts this
    // line, in sheets (with the geometry).
    std::fill(at.begin(), at.end(), std::numeric_limits<double>::quiet_NaN());
    if (geometry) {
      for (int s = 0; s < sheets; ++s) {
        if (!(cost[i][s + 1] < kInf)) continue;
        const double du = line.u - column[i][s + 1];
        const double r = range[i][s + 1] + (std::isnan(du) ? 0.0 : slope[i][s + 1] * du);
        at[s] = sheetAtRange(line.sheet_range_m, r);
      }
    }
    // Matched to sheet t after the last matched s. Far back (s < t - near, and every s without
    // the geometry) the skipped sheets cost, plus an edge with the geometry: a running minimum
    // over s keeps that linear in the sheets. Near, each s is costed by where its range puts t.
    double best = kInf;  // min over s < t - near of cost[i][s + 1] - skip_cost * s
    int best_s = -2;
    for (int t = 0; t < sheets; ++t) {
      if (t - near - 1 >= 0) {
        const int s = t - near - 1;
        const double here = cost[i][s + 1] - skip_cost * s;
        if (here < best) {
          best = here;
          best_s = s + 1;
        }
      }
      const bool in_band = t >= line.first_sheet && t <= line.last_sheet;
      if (!in_band) continue;
      double prior = cost[i][0];  // the first match: free
      int prior_state = 0;
      const double far = best + skip_cost * (t - 1) + (geometry ? o.depth_edge_cost : 0.0);
      if (far < prior) {
        prior = far;
        prior_state = best_s;
      }
      for (int s = std::max(0, t - near); s < t; ++s) {
        if (!(cost[i][s + 1] < kInf)) continue;
        double step = skip_cost * (t - s - 1);
        if (geometry) {
          step += offPlace(std::isnan(at[s]) ? kInf : std::abs(t - at[s]));
        }
        if (cost[i][s + 1] + step < prior) {
          prior = cost[i][s + 1] + step;
          prior_state = s + 1;
        }
      }
      const double color_cost = line.color < 0 ? o.unknown_color_cost
                                : line.color == code.code[t] ? 0.0
                                : line.alt_color == code.code[t]
                                    ? o.alt_color_cost
                                    : o.wrong_color_cost * std::max(0.1, line.confidence);
      if (prior + color_cost < cost[i + 1][t + 1]) {
        cost[i + 1][t + 1] = prior + color_cost;
        from[i + 1][t + 1] = -3 - prior_state;  // matched; came from state prior_state
        const double r =
            geometry ? static_cast<double>(line.sheet_range_m[static_cast<size_t>(t)]) : kNoRange;
        range[i + 1][t + 1] = r;
        column[i + 1][t + 1] = line.u;
        // On the same surface as the last match (a sheet's place from it): the slope from it.
        const int ps = prior_state - 1;
        const double du = line.u - column[i][prior_state];
        const bool same_surface = geometry && ps >= 0 && ps >= t - near && !std::isnan(at[ps]) &&
                                  std::abs(t - at[ps]) <= o.continuity_tolerance_sheets;
        slope[i + 1][t + 1] =
            same_surface && std::abs(du) >= 1.0 ? (r - range[i][prior_state]) / du : 0.0;
      }
    }
  }
  int state = static_cast<int>(std::min_element(cost[m], cost[m] + sheets + 1) - cost[m]);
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
  // Keep the matches that lie in runs of lines with their own colours on consecutive sheets,
  // placed where no other part of the pattern fits them. Without the geometry a run allows no
  // unseen sheet (that doubles the wrong decodes caused by extra lines); with it, a run goes on
  // over up to max_run_step_sheets where the last line's range puts the next one.
  auto matched = [&](int i) {
    return sheet[i] >= 0 && fitsColor(lines[which[i]], code.code[sheet[i]]);
  };
  std::vector<int> kept(m, -1);
  // A shorter run only in the first pass: the lines a pass left over have lost their
  // neighbours, and three of them (a block's last two and the side face beyond) fit the
  // pattern's colours somewhere far off.
  const int min_run = geometry && first_pass ? o.min_run_with_ranges : o.min_run;
  int run_start = 0;
  for (int i = 0; i <= m; ++i) {
    bool continues = i < m && matched(i) && i > run_start && sheet[i - 1] >= 0 &&
                     (sheet[i] == sheet[i - 1] + 1 ||
                      (geometry && sheet[i] > sheet[i - 1] + 1 &&
                       sheet[i] <= sheet[i - 1] + o.max_run_step_sheets));
    if (continues) {
      const float a = lines[which[i - 1]].strength, b = lines[which[i]].strength;
      continues = !(a > 0 && b > 0 && std::max(a, b) > o.max_run_strength_ratio * std::min(a, b));
    }
    if (continues && geometry) {
      // Where the last line's range puts this one: on its surface a sheet's place, or across
      // an edge anywhere; halfway between two sheets' places it is on neither for sure (a side
      // face, a corner).
      const ObservedLine& last = lines[which[i - 1]];
      const double at = sheetAtRange(lines[which[i]].sheet_range_m,
                                     last.sheet_range_m[static_cast<size_t>(sheet[i - 1])]);
      const double off = std::abs(at - std::round(at));
      continues = sheet[i] == sheet[i - 1] + 1
                      ? std::isnan(at) || off <= o.continuity_tolerance_sheets
                      : std::abs(sheet[i] - at) <= o.continuity_tolerance_sheets;
    }
    if (!continues) {
      if (i - run_start >= min_run && placedUniquely(code, lines, which, sheet, run_start, i)) {
        for (int j = run_start; j < i; ++j) kept[j] = sheet[j];
      }
      run_start = i;
      if (i < m && !matched(i)) run_start = i + 1;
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
  for (int pass = 0; pass < options.passes; ++pass) {
    const int min_run =
        pass == 0 ? std::min(options.min_run, options.min_run_with_ranges) : options.min_run;
    if (left.size() < static_cast<size_t>(min_run)) break;
    const std::vector<int> sheet = alignOnce(code, lines, left, options, pass == 0);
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

RowCrossingIndex::RowCrossingIndex(const std::vector<ColoredPolyline>& lines) : lines_(lines) {
  // Each centre is within half a pixel of one row, or of two when it lies halfway between them.
  // Among a line's centres the nearest to a row wins; of equals, the last in the line's order.
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::vector<ColoredLinePoint>& points = lines[i].points;
    for (size_t k = 0; k < points.size(); ++k) {
      const float v = points[k].point.v;
      if (!(std::abs(v) < 1e8f)) continue;
      const int last = static_cast<int>(std::ceil(v + 0.5f));
      for (int row = static_cast<int>(std::floor(v - 0.5f)); row <= last; ++row) {
        const float d = std::abs(v - static_cast<float>(row));
        if (d > 0.5f) continue;
        std::vector<Nearest>& at = rows_[row];
        if (at.empty() || at.back().line != i) {
          at.push_back(Nearest{i, k, d});
        } else if (d <= at.back().distance) {
          at.back() = Nearest{i, k, d};
        }
      }
    }
  }
}

std::vector<RowCrossing> RowCrossingIndex::crossings(int row, bool sheets_ascend_with_u) const {
  std::vector<RowCrossing> crossing;
  const auto it = rows_.find(row);
  if (it == rows_.end()) return crossing;
  for (const Nearest& n : it->second) {
    crossing.push_back(RowCrossing{n.line, n.centre, lines_[n.line].points[n.centre].point.u});
  }
  std::sort(crossing.begin(), crossing.end(), [&](const RowCrossing& a, const RowCrossing& b) {
    return sheets_ascend_with_u ? a.u < b.u : a.u > b.u;
  });
  return crossing;
}

std::vector<RowCrossing> rowCrossings(const std::vector<ColoredPolyline>& lines, int row,
                                      bool sheets_ascend_with_u) {
  return RowCrossingIndex(lines).crossings(row, sheets_ascend_with_u);
}

namespace {

// One decoded row of a line: the centre where the row crosses it and the sheet the row gave it
// (-1: none).
struct RowVote {
  size_t centre;
  int sheet;
};

// Whether the line shows an edge of the surface between its centres a and b (a < b): it steps
// sideways there, or its brightness changes (the median strength of the kEdgeSide centres on
// either side differs by the ratio).
constexpr size_t kEdgeSide = 6;
bool edgeBetween(const std::vector<ColoredLinePoint>& points, size_t a, size_t b,
                 const FrameDecodingOptions& o) {
  const size_t n = points.size();
  for (size_t k = a > 2 ? a - 2 : 1; k <= std::min(n - 1, b + 2); ++k) {
    if (lineStepPx(points, k) > o.edge_step_px) return true;
  }
  const double before = medianStrength(points, a + 1 > kEdgeSide ? a + 1 - kEdgeSide : 0, a + 1);
  const double after = medianStrength(points, b, b + kEdgeSide);
  return before > o.edge_strength_ratio * after || after > o.edge_strength_ratio * before;
}

// A line's pieces from its rows' votes (in the order of its centres): see decodeFrameLines.
void piecesOfLine(const std::vector<ColoredLinePoint>& points, size_t line,
                  const std::vector<RowVote>& votes, const FrameDecodingOptions& o,
                  std::vector<DecodedPiece>* out) {
  const size_t centres = points.size();
  // Runs of one sheet over the decoded votes (an undecoded row neither breaks nor joins one).
  struct Run {
    int sheet;
    size_t first, last;  // vote indices
    int count;
  };
  std::vector<Run> runs;
  for (size_t k = 0; k < votes.size(); ++k) {
    if (votes[k].sheet < 0) continue;
    if (!runs.empty() && runs.back().sheet == votes[k].sheet) {
      runs.back().last = k;
      ++runs.back().count;
    } else {
      runs.push_back(Run{votes[k].sheet, k, k, 1});
    }
  }
  // Short runs are noise; the runs either side are joined when they agree, and when they do not
  // but the line shows no edge of the surface between them: then a row decoder erred over a
  // stretch of one surface, and the run with more rows is taken (its agreement checked below).
  std::vector<Run> lasting;
  for (const Run& r : runs) {
    if (r.count < o.min_rows) continue;
    if (!lasting.empty() && lasting.back().sheet == r.sheet) {
      lasting.back().last = r.last;
      lasting.back().count += r.count;
    } else if (!lasting.empty() &&
               !edgeBetween(points, votes[lasting.back().last].centre, votes[r.first].centre, o)) {
      Run& l = lasting.back();
      if (r.count > l.count) l.sheet = r.sheet;
      l.last = r.last;
      l.count = std::max(l.count, r.count);
    } else {
      lasting.push_back(r);
    }
  }
  // Each lasting run's centres: to halfway to the votes either side of it, and at the line's
  // ends as far as the rows not sampled (row_step - 1 centres) past its first and last vote.
  const size_t reach = static_cast<size_t>(std::max(0, o.row_step - 1));
  size_t next = 0;  // the first centre not yet in a piece
  auto undecoded_until = [&](size_t end) {
    if (end > next) out->push_back(DecodedPiece{line, next, end, -1});
    next = std::max(next, end);
  };
  for (const Run& r : lasting) {
    const size_t a = votes[r.first].centre, b = votes[r.last].centre;
    const size_t first = r.first > 0 ? (votes[r.first - 1].centre + a) / 2 + 1
                                     : (a > reach ? a - reach : 0);
    const size_t end = r.last + 1 < votes.size() ? (b + votes[r.last + 1].centre) / 2 + 1
                                                 : std::min(centres, b + reach + 1);
    int decoded = 0, agreeing = 0;
    for (size_t k = r.first; k <= r.last; ++k) {
      decoded += votes[k].sheet >= 0 ? 1 : 0;
      agreeing += votes[k].sheet == r.sheet ? 1 : 0;
    }
    const bool agreed = agreeing >= o.min_agreement * decoded;
    undecoded_until(std::max(first, next));
    const size_t from = next;
    if (end > from) {
      out->push_back(DecodedPiece{line, from, end, agreed ? r.sheet : -1});
      next = end;
    }
  }
  undecoded_until(centres);
}

}  // namespace

void validate(const FrameDecodingOptions& options) {
  if (options.row_step < 1) throw std::invalid_argument("row_step must be at least 1");
  if (options.min_rows < 1 || !(options.min_agreement > 0.5) || options.min_agreement > 1.0) {
    throw std::invalid_argument("a piece of a coded line needs min_rows >= 1 rows and a "
                                "min_agreement in (0.5, 1] of them");
  }
}

std::vector<DecodedPiece> decodeFrameLines(const ColorCode& code,
                                           const std::vector<ColoredPolyline>& lines,
                                           int image_rows, bool sheets_ascend_with_u,
                                           const FrameDecodingOptions& options,
                                           const CodedProjector* band_projector,
                                           const SheetBandRange& band) {
  validate(options);
  std::vector<std::vector<RowVote>> votes(lines.size());
  const RowCrossingIndex index(lines);
  for (int row = 0; row < image_rows; row += options.row_step) {
    const std::vector<RowCrossing> crossing = index.crossings(row, sheets_ascend_with_u);
    if (crossing.empty()) continue;
    std::vector<ObservedLine> observed;
    for (const RowCrossing& c : crossing) {
      ObservedLine o{lines[c.line].color, lines[c.line].confidence};
      o.alt_color = lines[c.line].alt_color;
      o.strength = lines[c.line].points[c.centre].point.strength;
      o.u = c.u;
      if (o.confidence < options.min_color_confidence) o.color = o.alt_color = -1;
      if (band_projector && band_projector->camera) {
        const LinePoint& p = lines[c.line].points[c.centre].point;
        o.sheet_range_m = sheetRanges(*band_projector, Pixel(p.u, p.v));
        std::tie(o.first_sheet, o.last_sheet) = sheetBandOf(o.sheet_range_m, band);
      }
      observed.push_back(o);
    }
    const std::vector<int> sheet = options.decoder == CodedDecoder::kDp
                                       ? decodeDp(code, observed)
                                       : decodePaper(code, observed);
    for (size_t k = 0; k < crossing.size(); ++k) {
      votes[crossing[k].line].push_back(RowVote{crossing[k].centre, sheet[k]});
    }
  }
  std::vector<DecodedPiece> pieces;
  for (size_t i = 0; i < lines.size(); ++i) {
    std::vector<RowVote>& v = votes[i];
    std::stable_sort(v.begin(), v.end(),
                     [](const RowVote& a, const RowVote& b) { return a.centre < b.centre; });
    // One row crossing a line twice (a line folding back) keeps its first vote.
    v.erase(std::unique(v.begin(), v.end(),
                        [](const RowVote& a, const RowVote& b) { return a.centre == b.centre; }),
            v.end());
    piecesOfLine(lines[i].points, i, v, options, &pieces);
  }
  return pieces;
}

std::vector<std::vector<int>> sheetPerCentre(const std::vector<ColoredPolyline>& lines,
                                             const std::vector<DecodedPiece>& pieces) {
  std::vector<std::vector<int>> sheets(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) sheets[i].assign(lines[i].points.size(), -1);
  for (const DecodedPiece& p : pieces) {
    for (size_t k = p.first; k < p.end; ++k) sheets[p.line][k] = p.sheet;
  }
  return sheets;
}

std::vector<float> sheetRanges(const CodedProjector& projector, const Pixel& pixel) {
  if (!projector.camera) return {};
  const Ray ray = projector.camera->pixelToRay(pixel);
  std::vector<float> ranges(projector.planes.size(), std::numeric_limits<float>::quiet_NaN());
  for (size_t i = 0; i < projector.planes.size(); ++i) {
    const Plane& plane = projector.planes[i];
    const double along = plane.normal.dot(ray.direction);
    if (std::abs(along) < 1e-12) continue;
    const double t = -plane.signedDistance(ray.origin) / along;
    if (t > 0) ranges[i] = static_cast<float>(ray.at(t).norm());
  }
  return ranges;
}

std::pair<int, int> sheetBandOf(const std::vector<float>& ranges, const SheetBandRange& range) {
  int first = std::numeric_limits<int>::max(), last = -1;
  for (size_t i = 0; i < ranges.size(); ++i) {
    if (ranges[i] >= range.min_m && ranges[i] <= range.max_m) {  // false for NaN
      first = std::min(first, static_cast<int>(i));
      last = std::max(last, static_cast<int>(i));
    }
  }
  if (last < 0) return {0, -1};
  return {first, last};
}

std::pair<int, int> sheetBand(const CodedProjector& projector, const Pixel& pixel,
                              const SheetBandRange& range) {
  if (!projector.camera) return {0, std::numeric_limits<int>::max()};
  return sheetBandOf(sheetRanges(projector, pixel), range);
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
    projector.planes.push_back(l.plane);
  }
  projector.camera = calibration.cameraModel();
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
  validate(options_.decoding);
  if (!(options_.band.min_m >= 0) || !(options_.band.max_m > options_.band.min_m)) {
    throw std::invalid_argument("the coded decoder's working range needs 0 <= band_min_m < "
                                "band_max_m (metres from the camera)");
  }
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
  hues_now_ = hues;
  if (options_.follow_hue_passes < 0 || options_.follow_min_centres < 1) {
    throw std::invalid_argument("follow_hue_passes must be >= 0 (0: the hues are held) and "
                                "follow_min_centres >= 1");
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

std::vector<std::optional<double>> decodedHueOffsets(const ColorCode& code,
                                                     const std::vector<ColoredPolyline>& lines,
                                                     const std::vector<DecodedPiece>& pieces,
                                                     const std::vector<double>& expected,
                                                     double min_saturation, int min_centres) {
  std::vector<std::vector<double>> offsets(code.colors.size());
  for (const DecodedPiece& piece : pieces) {
    if (piece.sheet < 0) continue;
    const size_t color = static_cast<size_t>(code.code[static_cast<size_t>(piece.sheet)]);
    // Only lines read as that colour: one decoded as its second colour lies between two
    // expected hues, and would pull this one towards the other (and the next pass further).
    if (lines[piece.line].color != static_cast<int>(color)) continue;
    for (size_t k = piece.first; k < piece.end; ++k) {
      const ColoredLinePoint& p = lines[piece.line].points[k];
      if (p.saturation < min_saturation) continue;
      offsets[color].push_back(std::remainder(p.hue_deg - expected[color], 360.0));
    }
  }
  std::vector<std::optional<double>> out(code.colors.size());
  for (size_t c = 0; c < offsets.size(); ++c) {
    std::vector<double>& o = offsets[c];
    if (static_cast<int>(o.size()) < std::max(1, min_centres)) continue;
    std::nth_element(o.begin(), o.begin() + static_cast<std::ptrdiff_t>(o.size() / 2), o.end());
    out[c] = o[o.size() / 2];
  }
  return out;
}

std::vector<double> CodedLineExtractor::hues() const {
  std::lock_guard<std::mutex> lock(hues_mutex_);
  return hues_now_;
}

LineDetections CodedLineExtractor::extract(const cv::Mat& image, const std::string& encoding) const {
  CodedExtractionOptions extraction = options_.extraction;
  const LineCentres centres = findLineCentres(image, encoding, extraction);
  std::vector<ColoredPolyline> lines;
  std::vector<DecodedPiece> pieces;
  for (int pass = 0;; ++pass) {
    lines = colorLines(centres, projector_.code, extraction);
    pieces = decodeFrameLines(projector_.code, lines, image.rows, projector_.sheets_ascend_with_u,
                              options_.decoding, &projector_, options_.band);
    if (pass >= options_.follow_hue_passes) break;
    const std::vector<std::optional<double>> offsets =
        decodedHueOffsets(projector_.code, lines, pieces, extraction.expected_hues_deg,
                          extraction.min_saturation, options_.follow_min_centres);
    bool moved = false;
    std::vector<double>& hues = extraction.expected_hues_deg;
    for (size_t c = 0; c < offsets.size(); ++c) {
      if (!offsets[c] || std::abs(*offsets[c]) < options_.follow_min_shift_deg) continue;
      const double to = std::fmod(hues[c] + *offsets[c] + 360.0, 360.0);
      // Never to within half ambiguous_hue_deg of another colour: the two would be one.
      bool apart = true;
      for (size_t other = 0; other < hues.size(); ++other) {
        if (other != c && hueDistanceDeg(to, hues[other]) < 0.5 * extraction.ambiguous_hue_deg) {
          apart = false;
        }
      }
      if (apart) {
        hues[c] = to;
        moved = true;
      }
    }
    if (!moved) break;
  }
  {
    std::lock_guard<std::mutex> lock(hues_mutex_);
    hues_now_ = extraction.expected_hues_deg;
  }
  LineDetections out;
  out.lines.reserve(pieces.size());
  out.line_laser_ids.reserve(pieces.size());
  for (const DecodedPiece& piece : pieces) {
    LinePolyline line;
    line.points.reserve(piece.end - piece.first);
    for (size_t k = piece.first; k < piece.end; ++k) {
      line.points.push_back(lines[piece.line].points[k].point);
    }
    out.lines.push_back(std::move(line));
    out.line_laser_ids.push_back(
        piece.sheet >= 0 ? projector_.laser_ids[static_cast<size_t>(piece.sheet)] : -1);
  }
  return out;
}

}  // namespace scanner
