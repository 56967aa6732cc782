// A calibration target as the simulator prints it: every board and every fixture tag of a
// CalibrationTarget is a flat, finite rectangle (a "quad") whose front face carries its pattern,
// its reflectance a procedural function of the point on the quad, exact at any resolution.
//
// What is printed, in each quad's texture coordinates (metres):
// - checkerboard: the board frame of TargetBoard; the squares span [-sx, cols sx] x [-sy, rows sy]
//   around the inner corners, the square whose lower-left corner is corner 0 is black;
// - aprilgrid: the board frame of TargetBoard, Kalibr's layout: tag i at column i % cols, row
//   i / cols, pitch tagSize (1 + tagSpacing), the tag's black square [x0, x0 + s] x [y0, y0 + s]
//   with corner 0 at (x0, y0); the bits are libapriltag's own (apriltag_to_image), upright when
//   seen from the printed face with x right and y up. Kalibr's small black squares between the
//   tags are not printed: libapriltag does not use them;
// - apriltag_fixture tag: the tag's frame, corner 0 at the origin, x towards corner 1, y towards
//   corner 3, the tag's black square [0, s] x [0, s] (s its mean side); the quad is mapped onto
//   the plane of the file's 4 corners by the homography that puts the detection corners exactly
//   on them.
// Around the pattern a white margin: by default one square (checkerboard), one tag spacing but
// at least 2 bits (aprilgrid), 2 bits (fixture tag: twice libapriltag's own 1-bit white border,
// so that a tag stays detectable on any background).
// The printed face is the one the quad's +z looks out of (x right, y up seen from it); the back
// of a quad is plain white.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "scanner/core/calibration_target.h"
#include "scanner/core/types.h"

namespace scanner {
namespace sim {

// One printed rectangle of a target, in scanner_base.
struct TargetQuad {
  Rigid3 base_T_quad = Rigid3::Identity();  // the quad lies in its z = 0 plane
  // Texture coordinates of a point (x, y) of the quad's plane: texture_H_plane * (x, y, 1),
  // dehomogenised. Identity (projective = false) for boards.
  Eigen::Matrix3d texture_H_plane = Eigen::Matrix3d::Identity();
  bool projective = false;
  Eigen::Vector2d lo = Eigen::Vector2d::Zero();  // the printed area in texture coordinates,
  Eigen::Vector2d hi = Eigen::Vector2d::Zero();  // pattern and margin
  int board = -1;  // index into CalibrationTarget::boards, or -1
  int tag = -1;    // index into CalibrationTarget::fixture_tags, or -1
  double tag_size_m = 0.0;  // fixture tag: the side of its black square in texture coordinates
  Point3 bound_center = Point3::Zero();  // a sphere around the quad, scanner_base
  double bound_radius = 0.0;
};

// The reflectance of one point of a quad's front face.
struct TexturePoint {
  float white = 1.0f;  // 1: the white albedo, 0: the black one (the pattern is binary)
  // The rectangle of constant reflectance the point lies in, unique within its quad: points of
  // one cell look alike, so a pixel whose neighbourhood lies in one cell needs no supersampling.
  int32_t cell = 0;
};

class TargetTexture {
 public:
  // The target's quads placed by base_T_target (the target frame in scanner_base). margin_m < 0
  // gives the default margins above. Throws std::invalid_argument when a tag id is beyond its
  // family's codes.
  TargetTexture(std::shared_ptr<const CalibrationTarget> target, const Rigid3& base_T_target,
                const Rgb& white, const Rgb& black, double margin_m = -1.0);

  const CalibrationTarget& target() const { return *target_; }
  const Rigid3& baseTTarget() const { return base_T_target_; }
  const std::vector<TargetQuad>& quads() const { return quads_; }
  const Rgb& white() const { return white_; }  // albedo of white areas (and of the backs)
  const Rgb& black() const { return black_; }

  // Texture coordinates of a point of quad q's plane (quad frame x, y, metres).
  Eigen::Vector2d textureCoordinates(int q, double x, double y) const;
  // The reflectance at texture coordinates (x, y) of quad q (inside its lo..hi).
  TexturePoint at(int q, double x, double y) const;
  // Distance from a scanner_base point to the nearest quad, metres.
  double distance(const Point3& p) const;

 private:
  std::shared_ptr<const CalibrationTarget> target_;
  Rigid3 base_T_target_;
  Rgb white_, black_;
  std::vector<TargetQuad> quads_;
  // The family's tag images, total_width_ x total_width_ each (row 0 at the top, 1 = white):
  // quad q's tag k (an aprilgrid's tag index, 0 for a fixture tag) is image first_image_[q] + k.
  std::vector<uint8_t> images_;
  std::vector<int> first_image_;
  int total_width_ = 0;
  int width_at_border_ = 0;
};

}  // namespace sim
}  // namespace scanner
