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

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "scanner/core/calibration.h"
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

// The coded projector as a calibration file describes it: its lasers in id order are the
// pattern's sheets, each with its colour.
struct CodedProjector {
  ColorCode code;               // the colours used (in sixColors() order) and each sheet's
  std::vector<int> laser_ids;   // laser id of sheet i
  // The sheets' order in the image: sheet 0 is left of the last one (smaller u). Taken from the
  // planes where they cross the optical axis's row 1 m out; their order is the same at every range
  // in front of the projector.
  bool sheets_ascend_with_u = true;
};

// Throws std::invalid_argument naming what is wrong: fewer than 3 lasers, a laser whose colour
// is not one of sixColors(), two neighbouring sheets of one colour, no window length up to 6
// under which every window of neighbouring colours is unique (the shortest is taken), or sheets
// that do not cross the image's rows.
CodedProjector codedProjectorOf(const Calibration& calibration);

struct CodedLineExtractorOptions {
  CodedExtractionOptions extraction;
  CodedDecoder decoder = CodedDecoder::kDp;
  int row_step = 2;  // every row_step-th image row is decoded
  // The hue each colour has in this camera's images, by colour name (e.g. {"red", 4.1}); a
  // colour not named keeps its nominal hue (sixColors()). The camera's filters move them:
  // sensorHueDeg of the colour's channel response.
  std::map<std::string, double> hues_deg;
};

// The coded projector's frame extractor: the coloured lines (extractColoredLines), each line's
// sheet (decodeFrameLines), and its laser id in LineDetections::line_laser_ids.
class CodedLineExtractor : public FrameLineExtractor {
 public:
  // Throws std::invalid_argument for impossible options (a hue for a colour the projector lacks).
  CodedLineExtractor(const CodedProjector& projector, const CodedLineExtractorOptions& options);

  LineDetections extract(const cv::Mat& image, const std::string& encoding) const override;

  const CodedProjector& projector() const { return projector_; }
  const CodedLineExtractorOptions& options() const { return options_; }

 private:
  CodedProjector projector_;
  CodedLineExtractorOptions options_;
};

}  // namespace scanner
