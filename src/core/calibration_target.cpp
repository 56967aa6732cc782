#include "scanner/core/calibration_target.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace {

const std::vector<std::string> kTagFamilies = {"tag36h11", "tag25h9", "tag16h5", "tagStandard41h12"};
// How many tags each family has (libapriltag's ncodes): ids run from 0 to one less.
const std::map<std::string, int> kTagFamilyCodes = {
    {"tag36h11", 587}, {"tag25h9", 35}, {"tag16h5", 30}, {"tagStandard41h12", 2115}};

// Kalibr's aprilgrid keys, plus where the board sits in the target (our L target only).
TargetBoard readAprilGrid(StrictMap& map, bool with_pose) {
  TargetBoard board;
  board.pattern = TargetBoard::Pattern::kAprilGrid;
  board.cols = map.integer("tagCols");
  board.rows = map.integer("tagRows");
  if (board.cols < 1 || board.rows < 1 || board.cols * board.rows < 2) {
    map.fail("tagCols", "an aprilgrid needs at least 2 tags (tagCols x tagRows); got " +
                            std::to_string(board.cols) + " x " + std::to_string(board.rows));
  }
  board.tag_size_m = map.inRange("tagSize", 1e-3, 2.0);
  board.tag_spacing = map.inRange("tagSpacing", 0.0, 10.0);
  // Kalibr offsets the ids of a second grid with codeOffset; the L target names it firstTagId.
  if (map.defined("codeOffset") && map.defined("firstTagId")) {
    map.fail("firstTagId", "give codeOffset (Kalibr's name) or firstTagId, not both");
  }
  if (map.defined("codeOffset")) {
    board.first_tag_id = map.integer("codeOffset");
  } else {
    board.first_tag_id = map.integer("firstTagId", 0);
  }
  if (board.first_tag_id < 0) map.fail("firstTagId", "tag ids start at 0");
  if (with_pose) {
    board.target_T_board = rigidFromRpyDeg(map.vector3("translation", Vector3::Zero()),
                                           map.vector3("rpy_deg", Vector3::Zero()));
  }
  return board;
}

TargetBoard readCheckerboard(StrictMap& map) {
  TargetBoard board;
  board.pattern = TargetBoard::Pattern::kCheckerboard;
  board.cols = map.integer("targetCols");
  board.rows = map.integer("targetRows");
  // OpenCV's detector needs at least 3 x 3 inner corners; Kalibr counts inner corners too.
  if (board.cols < 3 || board.rows < 3) {
    map.fail("targetCols", "targetCols and targetRows count the inner corners (where four "
                           "squares meet) and must both be at least 3; got " +
                               std::to_string(board.cols) + " x " + std::to_string(board.rows));
  }
  board.row_spacing_m = map.inRange("rowSpacingMeters", 1e-3, 2.0);
  board.col_spacing_m = map.inRange("colSpacingMeters", 1e-3, 2.0);
  return board;
}

std::string tagFamily(StrictMap& map) {
  return map.choice("tagFamily", kTagFamilies, "tag36h11");
}

void appendBoardPoints(const TargetBoard& board, int board_index, std::vector<TargetPoint>* out) {
  if (board.pattern == TargetBoard::Pattern::kCheckerboard) {
    for (int r = 0; r < board.rows; ++r) {
      for (int c = 0; c < board.cols; ++c) {
        const Point3 local(c * board.col_spacing_m, r * board.row_spacing_m, 0.0);
        out->push_back({r * board.cols + c, board.target_T_board * local, board_index});
      }
    }
    return;
  }
  // Kalibr's aprilgrid: tag i at column i % cols, row i / cols; corners counter-clockwise from
  // the tag's bottom-left (x right, y up seen from the printed face).
  const double pitch = board.tag_size_m * (1.0 + board.tag_spacing);
  const double s = board.tag_size_m;
  for (int i = 0; i < board.cols * board.rows; ++i) {
    const double x0 = (i % board.cols) * pitch;
    const double y0 = (i / board.cols) * pitch;
    const Point3 corners[4] = {{x0, y0, 0}, {x0 + s, y0, 0}, {x0 + s, y0 + s, 0}, {x0, y0 + s, 0}};
    for (int k = 0; k < 4; ++k) {
      out->push_back({(board.first_tag_id + i) * 4 + k, board.target_T_board * corners[k],
                      board_index});
    }
  }
}

}  // namespace

std::string targetTypeName(CalibrationTarget::Type type) {
  switch (type) {
    case CalibrationTarget::Type::kCheckerboard: return "checkerboard";
    case CalibrationTarget::Type::kAprilGrid: return "aprilgrid";
    case CalibrationTarget::Type::kAprilTagFixture: return "apriltag_fixture";
    case CalibrationTarget::Type::kAprilTagLTarget: return "apriltag_l_target";
  }
  return "unknown";
}

std::vector<TargetPoint> targetPoints(const CalibrationTarget& target) {
  std::vector<TargetPoint> points;
  for (size_t b = 0; b < target.boards.size(); ++b) {
    appendBoardPoints(target.boards[b], static_cast<int>(b), &points);
  }
  for (const FixtureTag& tag : target.fixture_tags) {
    for (int k = 0; k < 4; ++k) points.push_back({tag.id * 4 + k, tag.corners[k], 0});
  }
  std::sort(points.begin(), points.end(),
            [](const TargetPoint& a, const TargetPoint& b) { return a.id < b.id; });
  return points;
}

CalibrationTarget parseTarget(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  CalibrationTarget target;
  target.source = source;
  const std::string type = root.choice(
      "target_type", {"checkerboard", "aprilgrid", "apriltag_fixture", "apriltag_l_target"});
  if (type == "checkerboard") {
    target.type = CalibrationTarget::Type::kCheckerboard;
    target.boards.push_back(readCheckerboard(root));
  } else if (type == "aprilgrid") {
    target.type = CalibrationTarget::Type::kAprilGrid;
    target.tag_family = tagFamily(root);
    target.boards.push_back(readAprilGrid(root, false));
  } else if (type == "apriltag_l_target") {
    target.type = CalibrationTarget::Type::kAprilTagLTarget;
    target.tag_family = tagFamily(root);
    std::vector<StrictMap> boards = root.listOfMaps("boards");
    if (boards.size() != 2) {
      root.fail("boards", "an apriltag_l_target has exactly two boards (one per laser plane "
                          "side); got " + std::to_string(boards.size()));
    }
    for (StrictMap& board : boards) {
      target.boards.push_back(readAprilGrid(board, true));
      board.finish();
    }
    const Vector3 n0 = target.boards[0].target_T_board.linear().col(2);
    const Vector3 n1 = target.boards[1].target_T_board.linear().col(2);
    const double angle_deg = std::acos(std::min(1.0, std::abs(n0.dot(n1)))) * 180.0 / M_PI;
    if (angle_deg < 30.0) {
      root.fail("boards", "the two boards of an L target must meet at an angle (about 90 "
                          "degrees); their normals are only " + std::to_string(angle_deg) +
                          " degrees apart: check rpy_deg");
    }
  } else {
    target.type = CalibrationTarget::Type::kAprilTagFixture;
    target.tag_family = tagFamily(root);
    for (StrictMap& entry : root.listOfMaps("tags")) {
      FixtureTag tag;
      tag.id = entry.integer("id");
      if (tag.id < 0) entry.fail("id", "tag ids are >= 0");
      YAML::Node corners = entry.node("corners");
      if (!corners.IsSequence() || corners.size() != 4) {
        entry.fail("corners", "give the tag's 4 corners as [[x, y, z], ...] in metres, "
                              "counter-clockwise from the tag's bottom-left seen from the front");
      }
      for (int k = 0; k < 4; ++k) {
        if (!corners[k].IsSequence() || corners[k].size() != 3) {
          entry.fail("corners", "corner " + std::to_string(k) + " is not [x, y, z]");
        }
        for (int j = 0; j < 3; ++j) {
          if (!corners[k][j].IsScalar() ||
              !YAML::convert<double>::decode(corners[k][j], tag.corners[k][j]) ||
              !std::isfinite(tag.corners[k][j])) {
            entry.fail("corners", "corner " + std::to_string(k) + " of tag " +
                                      std::to_string(tag.id) + " has a coordinate that is not a "
                                      "number: give [x, y, z] in metres");
          }
        }
      }
      // A surveyed tag is a square: equal sides, equal diagonals (else a rhombus), flat, not
      // degenerate.
      double side_min = 1e9, side_max = 0.0;
      for (int k = 0; k < 4; ++k) {
        const double side = (tag.corners[(k + 1) % 4] - tag.corners[k]).norm();
        side_min = std::min(side_min, side);
        side_max = std::max(side_max, side);
      }
      const double diagonal_a = (tag.corners[2] - tag.corners[0]).norm();
      const double diagonal_b = (tag.corners[3] - tag.corners[1]).norm();
      const Vector3 normal =
          (tag.corners[1] - tag.corners[0]).cross(tag.corners[3] - tag.corners[0]);
      const double off_plane = normal.norm() > 0
          ? std::abs((tag.corners[2] - tag.corners[0]).dot(normal.normalized())) : 1.0;
      if (side_min < 1e-3 || side_max > 1.2 * side_min || off_plane > 0.05 * side_min ||
          std::abs(diagonal_a - diagonal_b) > 0.1 * side_min) {
        entry.fail("corners", "the 4 corners of tag " + std::to_string(tag.id) +
                              " do not form a square (sides " + std::to_string(side_min) + " to " +
                              std::to_string(side_max) + " m, diagonals " +
                              std::to_string(diagonal_a) + " and " + std::to_string(diagonal_b) +
                              " m): check their order and units");
      }
      entry.finish();
      target.fixture_tags.push_back(tag);
    }
    if (target.fixture_tags.size() < 2) {
      root.fail("tags", "a fixture needs at least 2 tags, ideally on several faces");
    }
  }
  root.finish();

  std::set<int> ids;
  const bool fixture = type == "apriltag_fixture";
  for (const TargetPoint& p : targetPoints(target)) {
    if (!ids.insert(p.id).second) {
      root.fail(fixture ? "tags" : "boards",
                "tag id " + std::to_string(p.id / 4) + " is used twice: every tag of a target "
                "needs its own id" + (fixture ? std::string(" (fix the tags' id)")
                                              : " (set firstTagId of the second board past "
                                                "the first's last tag)"));
    }
  }
  if (type != "checkerboard" && !ids.empty()) {
    const int codes = kTagFamilyCodes.at(target.tag_family);
    const int largest = *ids.rbegin() / 4;
    if (largest >= codes) {
      root.fail(fixture ? "tags" : type == "aprilgrid" ? "tagCols" : "boards",
                "the target needs tag id " + std::to_string(largest) + ", but " +
                    target.tag_family + " has only ids 0.." + std::to_string(codes - 1) +
                    ": use fewer tags, a lower first id, or a larger family");
    }
  }
  return target;
}

CalibrationTarget loadTarget(const std::string& path) {
  return parseTarget(readTextFile(path, "calibration target"), path);
}

}  // namespace scanner
