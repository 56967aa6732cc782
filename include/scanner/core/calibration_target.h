// Calibration targets (Kalibr's target YAML and our own 3D ones) and what a detector finds of
// them in an image: the target's corners, each with a stable id, its position in the target frame
// and, once detected, its pixel.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {

// One flat board: a checkerboard or a grid of AprilTags, lying in its own z = 0 plane (x along the
// columns, y along the rows; the printed face is the one +z looks out of, so that seen from the
// front x runs right and y up, as Kalibr's aprilgrid has it), placed in the target frame by
// target_T_board.
struct TargetBoard {
  enum class Pattern { kCheckerboard, kAprilGrid };
  Pattern pattern = Pattern::kCheckerboard;
  // Checkerboard: inner corners along x (cols) and y (rows), and the square size along each,
  // metres (Kalibr's targetCols, targetRows, colSpacingMeters, rowSpacingMeters).
  // AprilGrid: tags along x (cols) and y (rows) (Kalibr's tagCols, tagRows).
  int cols = 0;
  int rows = 0;
  double col_spacing_m = 0.0;  // checkerboard only
  double row_spacing_m = 0.0;  // checkerboard only
  double tag_size_m = 0.0;     // AprilGrid: a tag's black square, edge length
  double tag_spacing = 0.0;    // AprilGrid: gap between tags as a fraction of tag_size_m
  int first_tag_id = 0;        // AprilGrid: id of the tag at column 0, row 0; ids run along x
  Rigid3 target_T_board = Rigid3::Identity();
};

// One tag of an apriltag_fixture: its four corners in the fixture (target) frame, in the order of
// libapriltag's detection corners (counter-clockwise in the image seen from the front, starting
// bottom-left in the tag's own frame).
struct FixtureTag {
  int id = 0;
  std::array<Point3, 4> corners;
};

struct CalibrationTarget {
  enum class Type { kCheckerboard, kAprilGrid, kAprilTagFixture, kAprilTagLTarget };
  Type type = Type::kCheckerboard;
  std::string tag_family = "tag36h11";  // every AprilTag type
  std::vector<TargetBoard> boards;      // checkerboard, aprilgrid: one; apriltag_l_target: two
  std::vector<FixtureTag> fixture_tags; // apriltag_fixture only
  std::string source;                   // the file it came from, for messages
};

// A corner of a target: checkerboard ids are row * cols + col; AprilTag corner ids are
// tag_id * 4 + corner index (as Kalibr and the corner CSV number them).
struct TargetPoint {
  int id = 0;
  Point3 position;  // target frame, metres
  int board = 0;    // index into CalibrationTarget::boards; 0 for a fixture
};

// Every corner the target has, ordered by id.
std::vector<TargetPoint> targetPoints(const CalibrationTarget& target);

// Parses target YAML: Kalibr's `checkerboard` and `aprilgrid` files as they are, and our
// `apriltag_fixture` and `apriltag_l_target` (see config/targets/). `source` names it in errors.
// Throws ConfigError naming the key: missing, unknown, or impossible (overlapping tags, ids used
// twice, a board too small to detect).
CalibrationTarget parseTarget(const std::string& yaml_text, const std::string& source);
CalibrationTarget loadTarget(const std::string& path);
// The target type's name as the YAML spells it ("checkerboard", "aprilgrid", ...).
std::string targetTypeName(CalibrationTarget::Type type);

// What was found of a target in one image: corresponding entries of the vectors belong together.
struct TargetDetection {
  std::vector<int> point_ids;
  std::vector<Pixel> pixels;      // OpenCV pixel convention
  std::vector<Point3> points;     // the same corners in the target frame, metres
  std::vector<int> boards;        // the board of each corner
  int image_width = 0;
  int image_height = 0;
  std::string source;             // image path or CSV file, for reports
  bool empty() const { return point_ids.empty(); }
  size_t size() const { return point_ids.size(); }
};

}  // namespace scanner
