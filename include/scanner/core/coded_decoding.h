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

#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>
#include <string>
#include <unordered_map>
#include <vector>

#include "scanner/core/calibration.h"
#include "scanner/core/camera_model.h"
#include "scanner/core/coded_extraction.h"
#include "scanner/core/color_code.h"

namespace scanner {

// One detected line crossing the column.
struct ObservedLine {
  int color = -1;            // index into the code's colours; -1: unclassified
  double confidence = 1.0;   // of the colour, 0..1
  // The sheets it can be: where the line lies, only these sheets' light falls within the working
  // range (sheetBand). The decoders match it to no other.
  int first_sheet = 0;
  int last_sheet = std::numeric_limits<int>::max();
  int alt_color = -1;        // the other colour it may be (ColoredPolyline::alt_color)
  float strength = 0.0f;     // its ridge strength there (0: not known)
  // Where each sheet's plane meets its pixel's ray: the range (metres) per sheet, NaN where
  // none lies in front (sheetRanges); empty when the projector's geometry is not known. Two
  // neighbouring lines on one surface lie at about one range, which puts the next line's sheet
  // where the gap between them says, however many sheets between them are not seen.
  std::vector<float> sheet_range_m = {};
  // The column where the row crosses it, px (NaN: not known). Along one surface the range
  // changes smoothly with it: on a sloped face the last two lines' ranges say where the next
  // lies, not the last one's alone.
  double u = std::numeric_limits<double>::quiet_NaN();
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
  // With the sheets' ranges, in the first pass, a run of this many suffices (a later pass, over
  // the lines the first left without their neighbours, keeps min_run): each of its lines lies
  // where the last one's range puts a sheet, so an extra line of another surface seldom joins it, and a block
  // 15 mm wide at 1.5 m shows only 3 sheets across its face (issue 16: with 4, a pale block
  // 100 mm long came out 68 mm, its rows of 3 left undecoded; with 3, 98 mm and none wrong).
  int min_run_with_ranges = 3;
  // A line that may be either of two colours (ObservedLine::alt_color) matched to a sheet of
  // its second colour. A run with such lines is kept only where no other place in the pattern
  // fits all its colours.
  double alt_color_cost = 0.2;
  // With the sheets' ranges (ObservedLine::sheet_range_m): a line matched to a sheet farther than
  // this (in sheets) from where the last matched line's range puts it is across a depth edge ...
  double continuity_tolerance_sheets = 0.35;
  // ... which costs up to this (a line's worth: the surface is mostly continuous); the sheets
  // skipped between two matched lines then cost only this each, since the range says how many
  // lie between them (those of a colour the surface does not return are not seen) ...
  double depth_edge_cost = 1.0;
  // A match e sheets off its predicted place, beyond the tolerance, costs this per sheet of e,
  // up to depth_edge_cost. The prediction follows a sloped face, so even a fraction of a sheet
  // off it is another surface: a block's lines that nearly fall on the board's places a few
  // sheets on must not be taken for the board's.
  double depth_edge_cost_per_sheet = 3.0;
  double unseen_sheet_cost = 0.05;
  // Skips of more sheets than this are taken as across an edge (bounds the work).
  int max_continuous_skip = 16;
  // A run of lines on consecutive sheets (min_run) ends at a line that lies more than
  // continuity_tolerance_sheets from every sheet's place on the last line's surface.
  // A run also ends between two neighbouring lines whose strengths differ by more than this
  // ratio: the albedo changes there, an edge of the surface (sheets of one surface differ by
  // about 2 at most). Across it, a line of the one surface may take the sheets of the other.
  double max_run_strength_ratio = 3.0;
  // With the geometry, a run goes on over sheets not seen (a red block returns only the sheets
  // with red in them) where the range puts the next line on the next sheet it has, up to this
  // many sheets on: a longer gap leaves room for a line of another surface to fit the pattern.
  int max_run_step_sheets = 4;
};

std::vector<int> decodeDp(const ColorCode& code, const std::vector<ObservedLine>& lines,
                          const DpDecoderOptions& options = DpDecoderOptions());

enum class CodedDecoder { kPaper, kDp };

// The lines one image row crosses, in the order the sheets run across the image: each line's
// index into `lines`, the centre nearest the row and the u where it crosses.
struct RowCrossing {
  size_t line = 0;
  size_t centre = 0;
  float u = 0.0f;
};
std::vector<RowCrossing> rowCrossings(const std::vector<ColoredPolyline>& lines, int row,
                                      bool sheets_ascend_with_u);

// The same for many rows of one frame: each centre is filed under the rows it is near once, so
// that a row's crossings cost the lines it crosses, not every centre of the frame. Keeps a
// reference to `lines`, which must outlive it.
class RowCrossingIndex {
 public:
  explicit RowCrossingIndex(const std::vector<ColoredPolyline>& lines);
  std::vector<RowCrossing> crossings(int row, bool sheets_ascend_with_u) const;

 private:
  struct Nearest {
    size_t line, centre;
    float distance;
  };
  const std::vector<ColoredPolyline>& lines_;
  std::unordered_map<int, std::vector<Nearest>> rows_;  // per row, by line (ascending)
};

// The centres [first, end) of lines[line], decoded as one sheet (-1: not decoded).
struct DecodedPiece {
  size_t line = 0;
  size_t first = 0, end = 0;
  int sheet = -1;
};

struct FrameDecodingOptions {
  CodedDecoder decoder = CodedDecoder::kDp;
  int row_step = 2;  // every row_step-th image row is decoded
  // A piece of a line is decoded when at least this many of its rows in a row gave it one sheet
  // (fewer are noise: they neither decode nor cut a piece)...
  int min_rows = 3;
  // ... and that sheet has at least this share of the piece's decoded rows.
  double min_agreement = 2.0 / 3.0;
  // Where the rows' sheet changes along a line, the line is cut only where it shows an edge of
  // the surface: it steps sideways by more than this (px, lineStepPx) ...
  double edge_step_px = 0.15;
  // ... or its brightness changes by this ratio (median strength either side). Elsewhere a row
  // decoder erred over a stretch of one surface, and the sheet with more rows is kept.
  double edge_strength_ratio = 1.4;
  // A line whose colour has less than this share of its centres' weight is read as one of no
  // colour (a piece of one colour has about 0.9).
  double min_color_confidence = 0.6;
};

// The working range of the coded decoder: a line's sheet must put its points this far from the
// camera (metres), which bands each sheet's line into part of the image.
struct SheetBandRange {
  double min_m = 0.4;
  double max_m = 3.0;
};

// Throws std::invalid_argument naming what is wrong: row_step or min_rows below 1, min_agreement
// outside (0.5, 1].
void validate(const FrameDecodingOptions& options);

struct CodedProjector;

// The sheet of every piece of every coloured line of a frame. Each image row (every row_step-th)
// is decoded across the lines it crosses; then each line is cut where its rows' sheets change
// for good, and each piece takes the sheet its rows gave it. A line is not one sheet's: at a
// depth edge one sheet's line on the near surface links on to another's on the far one (and the
// colour cut, cutAtColorChanges, misses the sheets of one colour), and the majority of its rows
// would give the near piece the far sheet, moving it onto the far surface. The centres between
// two pieces of different sheets, and at a line's end past its last decoded row, are left out;
// so is a piece whose rows do not agree (min_rows, min_agreement). The pieces of each line
// cover its centres in order, the undecoded ones with sheet -1.
// With `band`, each crossing can only be the sheets sheetBand gives its centre.
std::vector<DecodedPiece> decodeFrameLines(const ColorCode& code,
                                           const std::vector<ColoredPolyline>& lines,
                                           int image_rows, bool sheets_ascend_with_u,
                                           const FrameDecodingOptions& options =
                                               FrameDecodingOptions(),
                                           const CodedProjector* band_projector = nullptr,
                                           const SheetBandRange& band = SheetBandRange());

// Each centre's sheet (-1: none) from the pieces, per line.
std::vector<std::vector<int>> sheetPerCentre(const std::vector<ColoredPolyline>& lines,
                                             const std::vector<DecodedPiece>& pieces);

// The coded projector as a calibration file describes it: its lasers in id order are the
// pattern's sheets, each with its colour.
struct CodedProjector {
  ColorCode code;               // the colours used (in sixColors() order) and each sheet's
  std::vector<int> laser_ids;   // laser id of sheet i
  // The sheets' order in the image: sheet 0 is left of the last one (smaller u). Taken from the
  // planes where they cross the optical axis's row 1 m out; their order is the same at every range
  // in front of the projector.
  bool sheets_ascend_with_u = true;
  // Sheet i's plane (camera_optical) and the camera, for the sheets a pixel can see (sheetBand).
  std::vector<Plane> planes;
  std::optional<CameraModel> camera;
};

// The sheets whose planes the pixel's ray meets within the range, as (first, last) sheet indices;
// (0, -1) when none. Every sheet when the projector has no camera.
std::pair<int, int> sheetBand(const CodedProjector& projector, const Pixel& pixel,
                              const SheetBandRange& range);
// Where the pixel's ray meets each sheet's plane: the range from the camera (metres) per sheet,
// NaN where it meets it behind the camera or not at all; empty when the projector has no camera.
std::vector<float> sheetRanges(const CodedProjector& projector, const Pixel& pixel);
// The sheets of those ranges that fall within the range, as sheetBand gives them.
std::pair<int, int> sheetBandOf(const std::vector<float>& ranges, const SheetBandRange& range);

// Throws std::invalid_argument naming what is wrong: fewer than 3 lasers, a laser whose colour
// is not one of sixColors(), two neighbouring sheets of one colour, no window length up to 6
// under which every window of neighbouring colours is unique (the shortest is taken), or sheets
// that do not cross the image's rows.
CodedProjector codedProjectorOf(const Calibration& calibration);

struct CodedLineExtractorOptions {
  CodedExtractionOptions extraction;
  FrameDecodingOptions decoding;
  SheetBandRange band;  // where the projector has its planes and camera (codedProjectorOf)
  // The hue each colour has in this camera's images, by colour name (e.g. {"red", 4.1}); a
  // colour not named keeps its nominal hue (sixColors()). The camera's filters move them:
  // sensorHueDeg of the colour's channel response.
  std::map<std::string, double> hues_deg;
  // The hues follow the range through a scan: each frame is decoded with the hues given, then
  // each colour's hue is moved to the median hue of the centres decoded as its sheets and the
  // frame's colours decoded again, up to this many times (0: the hues are held as given; a hue
  // is never moved to within half ambiguous_hue_deg of another colour's). A
  // colour of two diodes changes hue with range (magenta: 254 degrees at 1 m, 237 at 2 m). Each
  // frame starts from the hues given, so that a frame decodes the same whatever came before it
  // (live, and offline in any order).
  int follow_hue_passes = 2;
  int follow_min_centres = 100;  // a colour with fewer such centres in a frame is left as it is
  double follow_min_shift_deg = 1.0;  // smaller corrections are not worth another pass
};

// The coded projector's frame extractor: the coloured lines (extractColoredLines), the sheet of
// each piece of them (decodeFrameLines), one LineDetections line per piece and its laser id in
// LineDetections::line_laser_ids (-1 for the pieces not decoded).
class CodedLineExtractor : public FrameLineExtractor {
 public:
  // Throws std::invalid_argument for impossible options (a hue for a colour the projector lacks).
  CodedLineExtractor(const CodedProjector& projector, const CodedLineExtractorOptions& options);

  LineDetections extract(const cv::Mat& image, const std::string& encoding) const override;

  const CodedProjector& projector() const { return projector_; }
  const CodedLineExtractorOptions& options() const { return options_; }
  // The hues (in the code's colour order) the last frame was decoded with: the ones given, as
  // that frame's own decoded lines moved them (follow_hue_passes). For reports.
  std::vector<double> hues() const;

 private:
  CodedProjector projector_;
  CodedLineExtractorOptions options_;
  mutable std::mutex hues_mutex_;
  mutable std::vector<double> hues_now_;
};

// Where each colour's hue lies in a frame, from the centres of the pieces decoded as its
// sheets whose lines were read as that colour (saturated enough to have a hue): per colour, the
// median of their hues' signed distances from `expected` (degrees), or nullopt with fewer than
// min_centres.
std::vector<std::optional<double>> decodedHueOffsets(const ColorCode& code,
                                                     const std::vector<ColoredPolyline>& lines,
                                                     const std::vector<DecodedPiece>& pieces,
                                                     const std::vector<double>& expected,
                                                     double min_saturation, int min_centres);

}  // namespace scanner
