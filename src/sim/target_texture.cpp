#include "scanner/sim/target_texture.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
}

namespace scanner {
namespace sim {
namespace {

// A tag family of libapriltag, created and destroyed with its own functions.
class Family {
 public:
  explicit Family(const std::string& name) : name_(name) {
    if (name == "tag36h11") {
      family_ = tag36h11_create();
    } else if (name == "tag25h9") {
      family_ = tag25h9_create();
    } else if (name == "tag16h5") {
      family_ = tag16h5_create();
    } else if (name == "tagStandard41h12") {
      family_ = tagStandard41h12_create();
    } else {
      throw std::invalid_argument("target texture: tag family '" + name +
                                  "' is not one the simulator prints; use tag36h11, tag25h9, "
                                  "tag16h5 or tagStandard41h12");
    }
  }
  ~Family() {
    if (name_ == "tag36h11") tag36h11_destroy(family_);
    else if (name_ == "tag25h9") tag25h9_destroy(family_);
    else if (name_ == "tag16h5") tag16h5_destroy(family_);
    else tagStandard41h12_destroy(family_);
  }
  Family(const Family&) = delete;
  Family& operator=(const Family&) = delete;
  apriltag_family_t* get() const { return family_; }

 private:
  std::string name_;
  apriltag_family_t* family_ = nullptr;
};

// Appends the tag's image as libapriltag draws it, 1 for white.
void appendTagImage(const Family& family, int id, std::vector<uint8_t>* images) {
  if (id < 0 || static_cast<uint32_t>(id) >= family.get()->ncodes) {
    throw std::invalid_argument("target texture: tag id " + std::to_string(id) +
                                " does not exist: the family has ids 0 to " +
                                std::to_string(family.get()->ncodes - 1));
  }
  image_u8_t* image = apriltag_to_image(family.get(), id);
  for (int r = 0; r < image->height; ++r) {
    for (int c = 0; c < image->width; ++c) {
      images->push_back(image->buf[r * image->stride + c] > 127 ? 1 : 0);
    }
  }
  // image_u8_destroy is not exported by libapriltag; it frees the buffer and the struct.
  std::free(image->buf);
  std::free(image);
}

// The homography that maps the 4 points `from` onto `to` (h33 = 1).
Eigen::Matrix3d homography(const std::array<Eigen::Vector2d, 4>& from,
                           const std::array<Eigen::Vector2d, 4>& to) {
  Eigen::Matrix<double, 8, 8> a;
  Eigen::Matrix<double, 8, 1> b;
  for (int k = 0; k < 4; ++k) {
    const double x = from[k].x(), y = from[k].y(), u = to[k].x(), v = to[k].y();
    a.row(2 * k) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    a.row(2 * k + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    b(2 * k) = u;
    b(2 * k + 1) = v;
  }
  const Eigen::Matrix<double, 8, 1> h = a.fullPivLu().solve(b);
  Eigen::Matrix3d m;
  m << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
  return m;
}

Eigen::Vector2d applyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * Eigen::Vector3d(p.x(), p.y(), 1.0);
  return q.head<2>() / q.z();
}

int floorToInt(double x) { return static_cast<int>(std::floor(x)); }

// Distance from p to the segment a-b.
double segmentDistance(const Point3& p, const Point3& a, const Point3& b) {
  const Vector3 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

TargetTexture::TargetTexture(std::shared_ptr<const CalibrationTarget> target,
                             const Rigid3& base_T_target, const Rgb& white, const Rgb& black,
                             double margin_m)
    : target_(std::move(target)), base_T_target_(base_T_target), white_(white), black_(black) {
  const CalibrationTarget& t = *target_;
  const bool tags = t.type != CalibrationTarget::Type::kCheckerboard;
  std::unique_ptr<Family> family;
  if (tags) {
    family = std::make_unique<Family>(t.tag_family);
    total_width_ = family->get()->total_width;
    width_at_border_ = family->get()->width_at_border;
  }
  // The quad's printed area, mapped back to its plane, bounds it.
  auto finishQuad = [&](TargetQuad* q) {
    const Eigen::Matrix3d plane_H_texture = q->texture_H_plane.inverse();
    Point3 corners[4];
    Point3 sum = Point3::Zero();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d tex((k == 1 || k == 2) ? q->hi.x() : q->lo.x(),
                                k >= 2 ? q->hi.y() : q->lo.y());
      const Eigen::Vector2d plane = applyHomography(plane_H_texture, tex);
      corners[k] = q->base_T_quad * Point3(plane.x(), plane.y(), 0.0);
      sum += corners[k];
    }
    q->bound_center = 0.25 * sum;
    for (const Point3& c : corners) {
      q->bound_radius = std::max(q->bound_radius, (c - q->bound_center).norm());
    }
  };

  for (size_t b = 0; b < t.boards.size(); ++b) {
    const TargetBoard& board = t.boards[b];
    TargetQuad q;
    q.board = static_cast<int>(b);
    q.base_T_quad = base_T_target * board.target_T_board;
    first_image_.push_back(static_cast<int>(images_.size()) /
                           std::max(1, total_width_ * total_width_));
    if (board.pattern == TargetBoard::Pattern::kCheckerboard) {
      const double mx = margin_m >= 0 ? margin_m : board.col_spacing_m;
      const double my = margin_m >= 0 ? margin_m : board.row_spacing_m;
      q.lo = Eigen::Vector2d(-board.col_spacing_m - mx, -board.row_spacing_m - my);
      q.hi = Eigen::Vector2d(board.cols * board.col_spacing_m + mx,
                             board.rows * board.row_spacing_m + my);
    } else {
      const double pitch = board.tag_size_m * (1.0 + board.tag_spacing);
      const double gap = pitch - board.tag_size_m;
      const double bit = board.tag_size_m / width_at_border_;
      const double m = margin_m >= 0 ? margin_m : std::max(gap, 2.0 * bit);
      q.lo = Eigen::Vector2d(-m, -m);
      q.hi = Eigen::Vector2d(board.cols * pitch - gap + m, board.rows * pitch - gap + m);
      for (int i = 0; i < board.cols * board.rows; ++i) {
        appendTagImage(*family, board.first_tag_id + i, &images_);
      }
    }
    finishQuad(&q);
    quads_.push_back(q);
  }

  for (size_t k = 0; k < t.fixture_tags.size(); ++k) {
    const FixtureTag& tag = t.fixture_tags[k];
    Point3 c[4];
    Point3 centroid = Point3::Zero();
    double side = 0.0;
    for (int i = 0; i < 4; ++i) {
      c[i] = tag.corners[i];
      centroid += 0.25 * c[i];
    }
    for (int i = 0; i < 4; ++i) side += 0.25 * (c[(i + 1) % 4] - c[i]).norm();
    // The best plane through the corners: its normal from the diagonals, out of the front
    // (corners counter-clockwise seen from the front).
    const Vector3 n = (c[2] - c[0]).cross(c[3] - c[1]).normalized();
    Vector3 x = (c[1] - c[0]) + (c[2] - c[3]);
    x = (x - x.dot(n) * n).normalized();
    const Vector3 y = n.cross(x);
    Eigen::Matrix3d r;
    r << x, y, n;
    const Point3 origin = c[0] - (c[0] - centroid).dot(n) * n;
    TargetQuad q;
    q.tag = static_cast<int>(k);
    Rigid3 target_T_quad = Rigid3::Identity();
    target_T_quad.linear() = r;
    target_T_quad.translation() = origin;
    q.base_T_quad = base_T_target * target_T_quad;
    std::array<Eigen::Vector2d, 4> plane, texture;
    for (int i = 0; i < 4; ++i) {
      plane[i] = (r.transpose() * (c[i] - origin)).head<2>();
      texture[i] = Eigen::Vector2d((i == 1 || i == 2) ? side : 0.0, i >= 2 ? side : 0.0);
    }
    q.texture_H_plane = homography(plane, texture);
    q.projective = true;
    q.tag_size_m = side;
    const double m = margin_m >= 0 ? margin_m : 2.0 * side / width_at_border_;
    q.lo = Eigen::Vector2d(-m, -m);
    q.hi = Eigen::Vector2d(side + m, side + m);
    first_image_.push_back(static_cast<int>(images_.size()) / (total_width_ * total_width_));
    appendTagImage(*family, tag.id, &images_);
    finishQuad(&q);
    quads_.push_back(q);
  }
}

Eigen::Vector2d TargetTexture::textureCoordinates(int q, double x, double y) const {
  const TargetQuad& quad = quads_[q];
  if (!quad.projective) return Eigen::Vector2d(x, y);
  return applyHomography(quad.texture_H_plane, Eigen::Vector2d(x, y));
}

TexturePoint TargetTexture::at(int q, double x, double y) const {
  const TargetQuad& quad = quads_[q];
  TexturePoint p;
  // A tag's image cell of (lx, ly), the tag's black square at [0, s]^2: column c and row r
  // (from the top) of its image, -1 and total_width_ standing for the white beyond either side.
  auto tagCell = [&](double lx, double ly, double s, int image, int* c, int* r) {
    const int border = (total_width_ - width_at_border_) / 2;
    const double bits_per_m = width_at_border_ / s;
    *c = std::clamp(floorToInt(lx * bits_per_m) + border, -1, total_width_);
    *r = std::clamp(floorToInt((s - ly) * bits_per_m) + border, -1, total_width_);
    if (*c >= 0 && *c < total_width_ && *r >= 0 && *r < total_width_) {
      p.white = images_[(static_cast<size_t>(image) * total_width_ + *r) * total_width_ + *c];
    }
  };
  const int span = total_width_ + 2;  // cells of one tag along each axis
  if (quad.tag >= 0) {
    int c, r;
    tagCell(x, y, quad.tag_size_m, first_image_[q], &c, &r);
    p.cell = (c + 1) * span + (r + 1);
    return p;
  }
  const TargetBoard& board = target_->boards[quad.board];
  if (board.pattern == TargetBoard::Pattern::kCheckerboard) {
    const int i = std::clamp(floorToInt(x / board.col_spacing_m), -2, board.cols);
    const int j = std::clamp(floorToInt(y / board.row_spacing_m), -2, board.rows);
    const bool square = i >= -1 && i < board.cols && j >= -1 && j < board.rows;
    if (square && (i + j + 4) % 2 == 0) p.white = 0.0f;
    p.cell = (i + 2) * (board.rows + 3) + (j + 2);
    return p;
  }
  const double s = board.tag_size_m;
  const double pitch = s * (1.0 + board.tag_spacing);
  const double half_gap = 0.5 * (pitch - s);
  // The tag whose cell (its square and half the gap around it) holds the point.
  const int i = std::clamp(floorToInt((x + half_gap) / pitch), 0, board.cols - 1);
  const int j = std::clamp(floorToInt((y + half_gap) / pitch), 0, board.rows - 1);
  int c, r;
  tagCell(x - i * pitch, y - j * pitch, s, first_image_[q] + j * board.cols + i, &c, &r);
  p.cell = (i * span + c + 1) * (board.rows * span) + (j * span + r + 1);
  return p;
}

double TargetTexture::distance(const Point3& p) const {
  double best = std::numeric_limits<double>::infinity();
  for (size_t q = 0; q < quads_.size(); ++q) {
    const TargetQuad& quad = quads_[q];
    const Point3 local = quad.base_T_quad.inverse() * p;
    // The printed area's outline on the quad's plane (a rectangle, or a quadrilateral for a
    // fixture tag's homography).
    const Eigen::Matrix3d plane_H_texture = quad.texture_H_plane.inverse();
    Point3 corners[4];
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d tex((k == 1 || k == 2) ? quad.hi.x() : quad.lo.x(),
                                k >= 2 ? quad.hi.y() : quad.lo.y());
      const Eigen::Vector2d plane = applyHomography(plane_H_texture, tex);
      corners[k] = Point3(plane.x(), plane.y(), 0.0);
    }
    const Eigen::Vector2d tex = textureCoordinates(static_cast<int>(q), local.x(), local.y());
    double d;
    if (tex.x() >= quad.lo.x() && tex.x() <= quad.hi.x() && tex.y() >= quad.lo.y() &&
        tex.y() <= quad.hi.y()) {
      d = std::abs(local.z());
    } else {
      d = std::numeric_limits<double>::infinity();
      for (int k = 0; k < 4; ++k) d = std::min(d, segmentDistance(local, corners[k], corners[(k + 1) % 4]));
    }
    best = std::min(best, d);
  }
  return best;
}

}  // namespace sim
}  // namespace scanner
