// Which sheet of the coded projector made each detected line: the lines met along one image
// column, in order of v, each with its classified colour, are matched to the pattern's sheets
// (color_code.h). ROS-free.
//
// Two decoders:
//  - the coded-projector paper's: each line's window of colours (itself and its neighbours along
//    v) is looked up in the pattern; then the index must change slowly and never decrease along
//    v, and indices far from the moving average are removed;
//  - dynamic programming over the whole column: the monotone alignment of the observed colours to
//    the pattern that costs least, where a missing line (a sheet not seen), an extra line (not a
//    sheet) and a wrong colour each cost about one line, so one bad line cannot shift a run of
//    indices. A second pass aligns the lines the first left over (a surface in front of another
//    breaks the order: the multi-pass dynamic programming of colour structured light). Two
//    neighbouring lines of one colour, one of which the alignment left out, are both left
//    undecoded: neighbouring sheets never share a colour, and which is the extra is a guess.
// The costs were chosen on synthetic columns (test_coded_decoding.cpp) with 5 % missing, extra
// and miscoloured lines.
#pragma once

#include <vector>

#include "scanner/core/coded_extraction.h"
#include "scanner/core/color_code.h"

namespace scanner {

// One detected line crossing the column.
struct ObservedLine {
  int color = -1;            // index into the code's colours; -1: unclassified
  double confidence = 1.0;   // of the colour, 0..1
};

struct PaperDecoderOptions {
  int average_window = 5;       // lines in the moving average of (index - position)
  double max_deviation = 2.0;   // sheets from that average before an index is removed
};

// Sheet index per line (-1: not decoded).
std::vector<int> decodePaper(const ColorCode& code, const std::vector<ObservedLine>& lines,
                             const PaperDecoderOptions& options = PaperDecoderOptions());

struct DpDecoderOptions {
  double wrong_color_cost = 1.0;   // a line matched to a sheet of another colour (x confidence)
  double unknown_color_cost = 0.5; // a line with no colour matched to any sheet
  double extra_line_cost = 1.0;    // a line that is no sheet
  double missing_sheet_cost = 0.5; // per sheet skipped between two matched lines
  int passes = 2;                  // alignments; each pass takes the lines the last left over
  // A pass's match is kept only where it lies in a run of at least this many lines matched to
  // consecutive sheets with their right colours (fewer cannot tell the sheet: windows of 3; one
  // more halves the wrong decodes on noisy columns for 3 % fewer lines found).
  int min_run = 4;
};

std::vector<int> decodeDp(const ColorCode& code, const std::vector<ObservedLine>& lines,
                          const DpDecoderOptions& options = DpDecoderOptions());

enum class CodedDecoder { kPaper, kDp };

// The lines one image row crosses, in the order the sheets run across the image: each line's
// index into `lines` and the u where it crosses.
struct RowCrossing {
  size_t line = 0;
  float u = 0.0f;
};
std::vector<RowCrossing> rowCrossings(const std::vector<ColoredPolyline>& lines, int row,
                                      bool sheets_ascend_with_u);

// The sheet of every coloured line of a frame: each image row (every row_step-th) is decoded
// across the lines it crosses, and each line takes the sheet most of its rows gave it (-1 when
// none, or when no sheet has more than half of its decoded rows).
std::vector<int> decodeFrameLines(const ColorCode& code, const std::vector<ColoredPolyline>& lines,
                                  int image_rows, bool sheets_ascend_with_u, CodedDecoder decoder,
                                  int row_step = 2);

}  // namespace scanner
