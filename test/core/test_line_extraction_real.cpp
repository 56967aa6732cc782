// The line extractor on real photos from other people's laser scanners (../shared/data/real/,
// see its README.md), each set with its shipped config/line_extractor_*.yaml. Where the laser
// falls on a plane the centres must lie on a smooth curve; elsewhere the counts and the scatter
// are checked against floors measured on these images (the test prints every figure; the
// "measured" comments are for the extractor of ebf4775, with 6ad661f's where they differ).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scanner/core/line_extraction.h"
#include "scanner/core/line_extraction_config.h"
#include "../support/image_files.h"
#include "../support/real_data.h"

namespace scanner {
namespace {

namespace fs = std::filesystem;
using Points = std::vector<LinePoint>;

const std::string kReal = std::string(SCANNER_SHARED_DATA) + "/real";
constexpr double kPi = 3.14159265358979323846;

LineExtractor shippedExtractor(const std::string& name) {
  const std::string path = std::string(SCANNER_SOURCE_DIR) + "/config/" + name;
  return LineExtractor(loadLineExtractorOptions(path));
}

using test_support::imagesIn;

// The photos are 8-bit colour, some with an alpha channel that holds no light.
LineDetections extractFile(const LineExtractor& extractor, const std::string& path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (image.type() != CV_8UC3) {
    ADD_FAILURE() << path << ": not an 8-bit colour image";
    return {};
  }
  return extractor.extract(image, "bgr8");
}

// The detections without the centres within `length_px` (along the line) of each polyline's
// ends. Where a line ends (it leaves a surface, or falls on a black square) Steger's centres
// curl away from it: up to 2 px at the end, still 0.5 px 2.5 sigma before it, on these images.
LineDetections withoutEnds(const LineDetections& d, double length_px) {
  LineDetections out;
  for (const auto& line : d.lines) {
    const Points& p = line.points;
    std::vector<double> from_start(p.size(), 0.0);
    for (size_t i = 1; i < p.size(); ++i) {
      from_start[i] = from_start[i - 1] + std::hypot(p[i].u - p[i - 1].u, p[i].v - p[i - 1].v);
    }
    out.lines.emplace_back();
    for (size_t i = 0; i < p.size(); ++i) {
      if (from_start[i] > length_px && from_start.back() - from_start[i] > length_px) {
        out.lines.back().points.push_back(p[i]);
      }
    }
  }
  return out;
}

std::string nameOf(const std::string& path) { return fs::path(path).filename().string(); }

double rms(const std::vector<double>& r) {
  double s = 0;
  for (double x : r) s += x * x;
  return r.empty() ? 0.0 : std::sqrt(s / r.size());
}

template <typename T>
T median(std::vector<T> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// A polynomial s(t) across the principal direction of a point set: the laser's image on a plane
// is a nearly straight curve (a line bent a little by the lens), whatever its angle.
struct CurveFit {
  Eigen::Vector2d centre, along, across;
  double t_scale = 1, t_min = 0, t_max = 0;  // px along the principal direction
  Eigen::VectorXd coefficients;

  double alongOf(const LinePoint& p) const {
    return (Eigen::Vector2d(p.u, p.v) - centre).dot(along);
  }
  // Distance of the point from the curve, measured across the curve, px.
  double residual(const LinePoint& p) const {
    const Eigen::Vector2d q = Eigen::Vector2d(p.u, p.v) - centre;
    const double t = q.dot(along) / t_scale;
    double f = 0, power = 1;
    for (int i = 0; i < coefficients.size(); ++i, power *= t) f += coefficients[i] * power;
    return q.dot(across) - f;
  }
};

CurveFit fitCurve(const Points& points, int degree) {
  CurveFit f;
  f.centre.setZero();
  for (const auto& p : points) f.centre += Eigen::Vector2d(p.u, p.v);
  f.centre /= static_cast<double>(points.size());
  // The principal direction of the 2x2 scatter matrix, in closed form.
  double suu = 0, svv = 0, suv = 0;
  for (const auto& p : points) {
    const Eigen::Vector2d q = Eigen::Vector2d(p.u, p.v) - f.centre;
    suu += q.x() * q.x();
    svv += q.y() * q.y();
    suv += q.x() * q.y();
  }
  const double angle = 0.5 * std::atan2(2.0 * suv, suu - svv);
  f.along = Eigen::Vector2d(std::cos(angle), std::sin(angle));
  f.across = Eigen::Vector2d(-std::sin(angle), std::cos(angle));
  f.t_min = 1e30;
  f.t_max = -1e30;
  for (const auto& p : points) {
    f.t_min = std::min(f.t_min, f.alongOf(p));
    f.t_max = std::max(f.t_max, f.alongOf(p));
  }
  // t in about [-1, 1] keeps the normal equations well conditioned.
  f.t_scale = std::max(1.0, 0.5 * (f.t_max - f.t_min));
  Eigen::MatrixXd a(points.size(), degree + 1);
  Eigen::VectorXd b(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const double t = f.alongOf(points[i]) / f.t_scale;
    double power = 1;
    for (int k = 0; k <= degree; ++k, power *= t) a(i, k) = power;
    b[i] = (Eigen::Vector2d(points[i].u, points[i].v) - f.centre).dot(f.across);
  }
  f.coefficients = a.colPivHouseholderQr().solve(b);
  return f;
}

// A polyline cut where it turns by more than max_turn_deg over `window` centres: where the
// laser passes from one plane to another (from the board onto the turntable) its image kinks.
std::vector<Points> splitAtKinks(const LinePolyline& line, int window = 12,
                                 double max_turn_deg = 15.0) {
  const Points& p = line.points;
  const double min_cos = std::cos(max_turn_deg * kPi / 180.0);
  std::vector<Points> pieces(1);
  for (int i = 0; i < static_cast<int>(p.size()); ++i) {
    pieces.back().push_back(p[i]);
    if (i < window || i + window >= static_cast<int>(p.size())) continue;
    const Eigen::Vector2d before(p[i].u - p[i - window].u, p[i].v - p[i - window].v);
    const Eigen::Vector2d after(p[i + window].u - p[i].u, p[i + window].v - p[i].v);
    if (before.normalized().dot(after.normalized()) < min_cos) pieces.emplace_back();
  }
  return pieces;
}

// The longest smooth piece of any polyline.
Points longestPiece(const LineDetections& d) {
  Points best;
  for (const auto& line : d.lines) {
    for (auto& piece : splitAtKinks(line)) {
      if (piece.size() > best.size()) best = std::move(piece);
    }
  }
  return best;
}

// The residual of each centre from a quadratic through its 2k+1 neighbours along its polyline:
// the scatter of the centres wherever the line is locally smooth, whatever the surface.
std::vector<double> localScatter(const LineDetections& d, int k = 7) {
  std::vector<double> out;
  for (const auto& line : d.lines) {
    const Points& p = line.points;
    for (int i = k; i + k < static_cast<int>(p.size()); ++i) {
      const Points window(p.begin() + i - k, p.begin() + i + k + 1);
      out.push_back(fitCurve(window, 2).residual(p[i]));
    }
  }
  return out;
}

// The planar-board check: the longest smooth piece, without its ends, fitted with a cubic; and
// every centre that lies beside it, within its extent along the line (where checker edges would
// be).
struct BoardFigures {
  size_t points = 0, main_points = 0, beside_range = 0, beside = 0;
  double rms_px = 0, max_px = 0;
};

BoardFigures boardFigures(const LineDetections& d, double sigma_px) {
  BoardFigures b;
  b.points = d.points();
  const Points main = longestPiece(withoutEnds(d, 3.0 * sigma_px));
  b.main_points = main.size();
  if (main.size() < 20) return b;
  const CurveFit fit = fitCurve(main, 3);
  std::vector<double> r;
  for (const auto& p : main) {
    r.push_back(fit.residual(p));
    b.max_px = std::max(b.max_px, std::abs(r.back()));
  }
  b.rms_px = rms(r);
  for (const auto& line : d.lines) {
    for (const auto& p : line.points) {
      const double t = fit.alongOf(p);
      // 3 px short of the ends: another plane's line starts at the kink.
      if (t < fit.t_min + 3 || t > fit.t_max - 3) continue;
      ++b.beside_range;
      if (std::abs(fit.residual(p)) > 2.0) ++b.beside;
    }
  }
  return b;
}

#define REQUIRE_IMAGES(images, dir)                                                         \
  if ((images).empty()) {                                                                    \
    GTEST_SKIP() << "no images in " << (dir)                                                \
                 << "; the real data sets belong in ../shared/data/real/ beside the repository"; \
  }

// A red line across a black-and-white checkerboard on a plane, then across the turntable's
// patterned top: the centres must follow the line and ignore the squares' edges.
TEST(RealImages, StripeOnCheckerboardIsSmoothWithNothingOnTheSquaresEdges) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/stripe_on_checkerboard/images");
  const std::string dir = kReal + "/stripe_on_checkerboard/images";
  const auto images = imagesIn(dir);
  REQUIRE_IMAGES(images, dir);
  const LineExtractor extractor = shippedExtractor("line_extractor_red_turntable.yaml");
  size_t total = 0, beside = 0, beside_range = 0;
  double worst_rms = 0, worst_max = 0;
  std::vector<size_t> counts;
  for (const auto& path : images) {
    SCOPED_TRACE(path);
    const BoardFigures b =
        boardFigures(extractFile(extractor, path), extractor.options().steger.sigma_px);
    std::printf("[ figures  ] %s: %zu points, main line %zu, cubic fit rms %.3f max %.2f px, "
                "%zu of %zu beside it\n",
                nameOf(path).c_str(), b.points, b.main_points, b.rms_px, b.max_px, b.beside,
                b.beside_range);
    // The line crosses the whole board (600..770 rows, or 300+ px on the turntable's top);
    // measured: 669..975 points an image, main lines of 274..593.
    EXPECT_GE(b.points, 600u);
    EXPECT_GE(b.main_points, 200u);
    // Measured worst: 0.26 px rms, 1.3 px at most (the line on the turntable's patterned top).
    EXPECT_LT(b.rms_px, 0.3);
    EXPECT_LT(b.max_px, 2.0);
    total += b.points;
    beside += b.beside;
    beside_range += b.beside_range;
    worst_rms = std::max(worst_rms, b.rms_px);
    worst_max = std::max(worst_max, b.max_px);
    counts.push_back(b.points);
  }
  const double beside_fraction = static_cast<double>(beside) / std::max<size_t>(1, beside_range);
  std::printf("[ figures  ] stripe_on_checkerboard: %zu images, %zu points (min %zu, median %zu), "
              "worst rms %.3f px, worst |r| %.2f px, %.2f %% beside the main lines\n",
              images.size(), total, *std::min_element(counts.begin(), counts.end()),
              median(counts), worst_rms, worst_max, 100.0 * beside_fraction);
  // Measured 0 %; with the default options (sigma 1.5, no high-pass) the squares' colour fringes
  // make it 8 %.
  EXPECT_LT(beside_fraction, 0.01);
}

// A green line on a hand-held chessboard, 640x480 JPEG: on the board it must be a smooth curve.
// On the white board the line is nearly white (faint in a few photos: see the config).
TEST(RealImages, GreenLaserOnTheHandHeldBoardIsSmooth) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/green_laser_desktop/laser_calib");
  const std::string dir = kReal + "/green_laser_desktop/laser_calib";
  const auto images = imagesIn(dir);
  REQUIRE_IMAGES(images, dir);
  const LineExtractor extractor = shippedExtractor("line_extractor_green_desktop.yaml");
  size_t total = 0, beside = 0, beside_range = 0, with_main = 0, with_100 = 0;
  double worst_rms = 0;
  std::vector<size_t> counts;
  for (const auto& path : images) {
    SCOPED_TRACE(path);
    const BoardFigures b =
        boardFigures(extractFile(extractor, path), extractor.options().steger.sigma_px);
    std::printf("[ figures  ] %s: %zu points, main line %zu, cubic fit rms %.3f max %.2f px, "
                "%zu of %zu beside it\n",
                nameOf(path).c_str(), b.points, b.main_points, b.rms_px, b.max_px, b.beside,
                b.beside_range);
    total += b.points;
    counts.push_back(b.points);
    with_100 += b.points >= 100;
    if (b.main_points < 50) continue;  // the faint photos: counted below
    ++with_main;
    // Measured worst: 0.27 px rms, 0.8 px at most.
    EXPECT_LT(b.rms_px, 0.3);
    EXPECT_LT(b.max_px, 2.0);
    worst_rms = std::max(worst_rms, b.rms_px);
    beside += b.beside;
    beside_range += b.beside_range;
  }
  const double beside_fraction = static_cast<double>(beside) / std::max<size_t>(1, beside_range);
  std::printf("[ figures  ] green_laser_desktop: %zu images, %zu points (min %zu, median %zu), "
              "%zu with a main line, worst rms %.3f px, %.2f %% beside the main lines\n",
              images.size(), total, *std::min_element(counts.begin(), counts.end()),
              median(counts), with_main, worst_rms, 100.0 * beside_fraction);
  // Measured: 29 of 31 photos hold a main line of 50+ centres; 28 have 100+ points, 27 since
  // the 2 sigma at each polyline's ends are trimmed (Image123 keeps 71). In Image71 and Image127
  // the line on the board is barely visible by eye. Median 334 points (the line spans the 480
  // rows, partly off the board).
  EXPECT_GE(with_main, 28u);
  EXPECT_GE(with_100, 27u);
  EXPECT_GE(median(counts), 300u);
  // Measured 0.2 %: short pieces along the board's dark frame.
  EXPECT_LT(beside_fraction, 0.01);
}

// A red line on a clay vase on a turntable, and beyond it on the wall behind, which does not
// move: the wall's line must come out the same in all 72 photos.
TEST(RealImages, TurntableVaseCountsAndTheStillWallLineRepeats) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/turntable_vase/images");
  const std::string dir = kReal + "/turntable_vase/images";
  const auto images = imagesIn(dir);
  REQUIRE_IMAGES(images, dir);
  const LineExtractor extractor = shippedExtractor("line_extractor_red_turntable.yaml");
  // The wall's line in every photo (measured: u 785..850 for v 0..240).
  const cv::Rect2f wall(700, 0, 300, 240);
  const std::vector<double> rows = {20, 60, 100, 140, 180, 220};
  std::vector<std::vector<double>> u_at_row(rows.size());
  std::vector<size_t> counts;
  std::vector<double> scatter;
  double worst_wall_rms = 0;
  for (const auto& path : images) {
    SCOPED_TRACE(path);
    const LineDetections d = extractFile(extractor, path);
    counts.push_back(d.points());
    const auto s = localScatter(d);
    scatter.insert(scatter.end(), s.begin(), s.end());
    Points on_wall;
    for (const auto& line : d.lines) {
      for (const auto& p : line.points) {
        if (wall.contains(cv::Point2f(p.u, p.v))) on_wall.push_back(p);
      }
    }
    ASSERT_GE(on_wall.size(), 150u);  // measured: the whole 240 rows in every photo
    const CurveFit fit = fitCurve(on_wall, 3);
    std::vector<double> r;
    for (const auto& p : on_wall) r.push_back(fit.residual(p));
    worst_wall_rms = std::max(worst_wall_rms, rms(r));
    // Where the fitted curve crosses each row: the line runs 15 degrees from the vertical, so
    // a few Newton steps on v(t) converge.
    for (size_t k = 0; k < rows.size(); ++k) {
      double t = 0;
      Eigen::Vector2d q;
      for (int it = 0; it < 20; ++it) {
        const double tt = t / fit.t_scale;
        double s = 0, ds = 0, power = 1;
        for (int i = 0; i < fit.coefficients.size(); ++i, power *= tt) {
          s += fit.coefficients[i] * power;
          if (i + 1 < fit.coefficients.size()) ds += (i + 1) * fit.coefficients[i + 1] * power;
        }
        q = fit.centre + t * fit.along + s * fit.across;
        const double dv = fit.along.y() + ds / fit.t_scale * fit.across.y();
        t -= (q.y() - rows[k]) / dv;
      }
      u_at_row[k].push_back(q.x());
    }
  }
  double worst_sd = 0;
  for (const auto& u : u_at_row) {
    double mean = 0, s2 = 0;
    for (double x : u) mean += x;
    mean /= u.size();
    for (double x : u) s2 += (x - mean) * (x - mean);
    worst_sd = std::max(worst_sd, std::sqrt(s2 / (u.size() - 1)));
  }
  std::printf("[ figures  ] turntable_vase: %zu images, points min %zu median %zu, local scatter "
              "rms %.3f px; wall line: worst cubic rms %.3f px, worst spread across the photos "
              "%.3f px\n",
              images.size(), *std::min_element(counts.begin(), counts.end()), median(counts),
              rms(scatter), worst_wall_rms, worst_sd);
  // Measured: 733..1066 points an image (median 919): the vase's profile, its rim, the
  // turntable's top and the wall.
  EXPECT_GE(*std::min_element(counts.begin(), counts.end()), 650u);
  EXPECT_GE(median(counts), 800u);
  // Measured 0.054 px (0.031 at 6ad661f, before the curvature correction of the centres).
  EXPECT_LT(rms(scatter), 0.07);
  // Measured: 0.16 px rms about one photo's fit, and the fits of the 72 photos agree within
  // 0.04 px (standard deviation at a row).
  EXPECT_LT(worst_wall_rms, 0.2);
  EXPECT_LT(worst_sd, 0.1);
}

// Distance from an ellipse, px, for points near it (radial approximation, good for a ring).
double ellipseDistance(const cv::RotatedRect& e, const LinePoint& p) {
  const double a = e.size.width / 2, b = e.size.height / 2, angle = e.angle * kPi / 180.0;
  const double dx = p.u - e.center.x, dy = p.v - e.center.y;
  const double x = dx * std::cos(angle) + dy * std::sin(angle);
  const double y = -dx * std::sin(angle) + dy * std::cos(angle);
  const double rho = std::sqrt(x * x / (a * a) + y * y / (b * b));
  return (rho - 1) * std::hypot(x, y) / rho;
}

// A ring laser inside pipes, dark frames from compressed video: the ring is close to an ellipse
// (the camera's wide lens bends it a little). The two lit frames (image.png, image1.png), where
// the ring is almost invisible against the yellow pipe wall, are reported and not checked.
TEST(RealImages, PipeRingLaserLiesOnAnEllipse) {
  SCANNER_NEEDS_REAL_DATA(kReal + "/pipe_ring_laser");
  const std::string dir = kReal + "/pipe_ring_laser";
  const auto images = imagesIn(dir);
  REQUIRE_IMAGES(images, dir);
  const LineExtractor extractor = shippedExtractor("line_extractor_pipe_ring.yaml");
  std::vector<size_t> counts;
  std::vector<double> scatter;
  double worst_on = 1, worst_rms = 0;
  for (const auto& path : images) {
    SCOPED_TRACE(path);
    const LineDetections d = extractFile(extractor, path);
    const bool lit = nameOf(path).rfind("image", 0) == 0;
    Points all;
    std::vector<cv::Point2f> seed;
    for (const auto& line : d.lines) {
      all.insert(all.end(), line.points.begin(), line.points.end());
      if (line.points.size() < 50) continue;
      for (const auto& p : line.points) seed.emplace_back(p.u, p.v);
    }
    if (seed.size() < 5) {
      std::printf("[ figures  ] %s: %zu points, no ring\n", nameOf(path).c_str(), all.size());
      EXPECT_TRUE(lit);
      continue;
    }
    // Fitted to the long polylines, then refitted to what lies near it, tighter each time.
    cv::RotatedRect e = cv::fitEllipse(seed);
    for (double tolerance : {8.0, 8.0, 3.0, 3.0}) {
      std::vector<cv::Point2f> near;
      for (const auto& p : all) {
        if (std::abs(ellipseDistance(e, p)) < tolerance) near.emplace_back(p.u, p.v);
      }
      if (near.size() < 5) break;
      e = cv::fitEllipse(near);
    }
    std::vector<double> r;
    for (const auto& p : all) {
      const double dist = ellipseDistance(e, p);
      if (std::abs(dist) < 3.0) r.push_back(dist);
    }
    const double on = all.empty() ? 0.0 : static_cast<double>(r.size()) / all.size();
    std::printf("[ figures  ] %s: %zu points in %zu lines, %.1f %% within 3 px of an ellipse "
                "(rms %.2f px)%s\n",
                nameOf(path).c_str(), all.size(), d.lines.size(), 100.0 * on, rms(r),
                lit ? ", lit: not checked" : "");
    if (lit) continue;
    counts.push_back(all.size());
    const auto s = localScatter(d);
    scatter.insert(scatter.end(), s.begin(), s.end());
    worst_on = std::min(worst_on, on);
    worst_rms = std::max(worst_rms, rms(r));
    // Measured: 877..1659 points a frame; the ring's faint far side is missed in the dimmest
    // frames (2, 3, laser1).
    EXPECT_GE(all.size(), 800u);
    // Measured: at least 99.3 % on the ellipse, which they fit to 0.3..0.9 px rms (lens).
    EXPECT_GE(on, 0.99);
    EXPECT_LT(rms(r), 1.0);
  }
  ASSERT_FALSE(counts.empty());
  std::printf("[ figures  ] pipe_ring_laser (dark frames): %zu images, points min %zu median %zu, "
              "worst on-ellipse %.1f %%, worst ellipse rms %.2f px, local scatter rms %.3f px\n",
              counts.size(), *std::min_element(counts.begin(), counts.end()), median(counts),
              100.0 * worst_on, worst_rms, rms(scatter));
  EXPECT_EQ(counts.size(), 22u);
  // Measured 0.10 px (0.057 at 6ad661f, before the curvature correction of the centres).
  EXPECT_LT(rms(scatter), 0.12);
}

}  // namespace
}  // namespace scanner
