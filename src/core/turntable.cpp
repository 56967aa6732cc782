#include "scanner/core/turntable.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {

namespace {

// The authors' files give their unit vectors to 9 digits but not at unit length (the axis
// direction's norm is 0.99981, the board rotation's columns 0.994): a 1 % slack accepts such
// rounding and still catches a vector in other units or a wrong one.
constexpr double kUnitTolerance = 0.01;

std::string formatNumber(double value) {
  std::ostringstream s;
  s.precision(9);
  s << value;
  return s.str();
}

}  // namespace

TurntableAxis parseTurntableAxis(const std::string& yaml_text, const std::string& source) {
  const YAML::Node root = parseYaml(yaml_text, source);
  if (!root.IsMap()) {
    throw ConfigError(source + ": a turntable axis file is a map with axis_point_mm and "
                      "axis_direction");
  }
  StrictMap map(root, source, "");
  if (!map.defined("axis_point_mm")) {
    map.fail("axis_point_mm", "is missing: give a point on the axis at the turntable's top, "
                              "camera frame, mm, e.g. axis_point_mm: [-22.4, 58.5, 387.5]");
  }
  if (!map.defined("axis_direction")) {
    map.fail("axis_direction", "is missing: give the axis direction, a unit vector in the camera "
                               "frame pointing out of the top, e.g. axis_direction: [0.147, "
                               "-0.838, -0.526]");
  }
  TurntableAxis axis;
  axis.point_m = map.vector3("axis_point_mm") * 1e-3;
  const Vector3 direction = map.vector3("axis_direction");
  if (std::abs(direction.norm() - 1.0) > kUnitTolerance) {
    map.fail("axis_direction", "must be a unit vector (the axis direction, camera_optical), but "
                               "its norm is " + formatNumber(direction.norm()) +
                               "; divide it by its norm");
  }
  axis.direction = direction.normalized();
  Vector3 x_hint = Vector3::UnitX();
  if (map.defined("board_rotation_image001_to_camera")) {
    const std::string key = "board_rotation_image001_to_camera";
    const YAML::Node rows = map.node(key);
    Eigen::Matrix3d r;
    bool shape = rows.IsSequence() && rows.size() == 3;
    for (size_t i = 0; shape && i < 3; ++i) {
      shape = rows[i].IsSequence() && rows[i].size() == 3;
      for (size_t j = 0; shape && j < 3; ++j) {
        shape = rows[i][j].IsScalar() && YAML::convert<double>::decode(rows[i][j], r(i, j)) &&
                std::isfinite(r(i, j));
      }
    }
    if (!shape) map.fail(key, "must be 3 rows of 3 finite numbers (a rotation matrix)");
    for (int j = 0; j < 3; ++j) {
      if (std::abs(r.col(j).norm() - 1.0) > kUnitTolerance) {
        map.fail(key, "column " + std::to_string(j) + " has norm " + formatNumber(r.col(j).norm()) +
                          ": give a rotation matrix (unit, orthogonal columns)");
      }
    }
    const double angle_deg =
        radToDeg(std::acos(std::clamp(r.col(2).normalized().dot(axis.direction), -1.0, 1.0)));
    if (angle_deg > 1.0) {
      map.fail(key, "its third column (the board normal) lies " + formatNumber(angle_deg) +
                        " degrees from axis_direction: they must be the same axis; fix either");
    }
    x_hint = r.col(0);
  }
  map.finish();
  // x: the hint made perpendicular to the axis (the camera's x when no board is given; the axis
  // would have to be the camera's x for that to fail, which a turntable seen by its camera is not).
  Vector3 x = x_hint - x_hint.dot(axis.direction) * axis.direction;
  if (x.norm() < 1e-3) {
    x = Vector3::UnitY() - Vector3::UnitY().dot(axis.direction) * axis.direction;
  }
  x.normalize();
  axis.camera_R_turntable.col(0) = x;
  axis.camera_R_turntable.col(1) = axis.direction.cross(x);
  axis.camera_R_turntable.col(2) = axis.direction;
  return axis;
}

TurntableAxis loadTurntableAxis(const std::string& path) {
  return parseTurntableAxis(readTextFile(path, "turntable axis file"), path);
}

TurntableAxis perturbedAxis(const TurntableAxis& axis, const Vector3& shift_m,
                            const Vector3& tilt_rad) {
  TurntableAxis out = axis;
  out.point_m = axis.point_m + shift_m;
  const double angle = tilt_rad.norm();
  if (angle > 0) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, tilt_rad / angle).toRotationMatrix();
    out.camera_R_turntable = r * axis.camera_R_turntable;
    out.direction = out.camera_R_turntable.col(2);
  }
  return out;
}

std::vector<TurntableAngle> parseTurntableAngles(const std::string& csv_text,
                                                 const std::string& source) {
  std::istringstream in(csv_text);
  std::string line;
  auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream s(text);
    while (std::getline(s, cell, ',')) {
      cell.erase(0, cell.find_first_not_of(" \t\r"));
      cell.erase(cell.find_last_not_of(" \t\r") + 1);
      cells.push_back(cell);
    }
    return cells;
  };
  if (!std::getline(in, line)) {
    throw ConfigError(source + ": empty; a turntable angles CSV starts with the header "
                      "`image,angle_rad`");
  }
  const std::vector<std::string> header = split(line);
  const auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) {
      throw ConfigError(source + ": line 1: no column '" + name + "' in the header '" + line +
                        "'; name the columns image and angle_rad");
    }
    return static_cast<size_t>(it - header.begin());
  };
  const size_t image_col = column("image"), angle_col = column("angle_rad");
  std::vector<TurntableAngle> rows;
  std::set<std::string> seen;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = split(line);
    const std::string where = source + ": line " + std::to_string(number) + ": ";
    if (cells.size() <= std::max(image_col, angle_col)) {
      throw ConfigError(where + "has " + std::to_string(cells.size()) + " cells, the header " +
                        std::to_string(header.size()));
    }
    TurntableAngle row;
    row.image = cells[image_col];
    const std::string& text = cells[angle_col];
    char* end = nullptr;
    row.angle_rad = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(row.angle_rad)) {
      throw ConfigError(where + "'angle_rad' is '" + text + "', not a number of radians");
    }
    if (!seen.insert(row.image).second) {
      throw ConfigError(where + "image '" + row.image + "' is listed twice; keep one row");
    }
    rows.push_back(row);
  }
  if (rows.empty()) throw ConfigError(source + ": no rows below the header");
  return rows;
}

std::vector<TurntableAngle> loadTurntableAngles(const std::string& path) {
  return parseTurntableAngles(readTextFile(path, "turntable angles CSV"), path);
}

double turntableAngleOf(const std::vector<TurntableAngle>& angles, const std::string& image) {
  const std::string name = image.substr(image.find_last_of('/') + 1);
  for (const TurntableAngle& a : angles) {
    if (a.image == name) return a.angle_rad;
  }
  throw ConfigError("the turntable angles have no row for image '" + name +
                    "': give the angles CSV of these photos");
}

Rigid3 turntableTCamera(const TurntableAxis& axis, double angle_rad) {
  // A point q fixed to the turntable is seen at c + R(angle) * camera_R_turntable * q.
  Rigid3 camera_T_turntable = Rigid3::Identity();
  camera_T_turntable.linear() =
      Eigen::AngleAxisd(angle_rad, axis.direction).toRotationMatrix() * axis.camera_R_turntable;
  camera_T_turntable.translation() = axis.point_m;
  return camera_T_turntable.inverse();
}

bool TurntableVolume::contains(const Point3& p) const {
  return p.z() >= min_height_m && p.z() <= max_height_m && p.head<2>().norm() <= max_radius_m;
}

TurntableView turntableViewFromImage(const cv::Mat& image, const std::string& encoding,
                                     const LineExtractor& extractor,
                                     const Triangulator& triangulator, int laser_id, double time) {
  TurntableView view;
  std::vector<LineCentre> centres;
  for (const LinePolyline& line : extractor.extract(image, encoding).lines) {
    for (const LinePoint& p : line.points) {
      centres.push_back({p.u, p.v, p.strength, p.width});
      view.centres.emplace_back(p.u, p.v);
    }
  }
  // The triangulator reserves room before each call: reserved here once, for them all.
  view.points.reserve(centres.size());
  for (const LineCentre& c : centres) {
    // One centre a call, so that each point keeps the pixel it came from.
    const size_t before = view.points.size();
    view.stats += triangulator.triangulate(laser_id, {c}, time, &view.points);
    if (view.points.size() > before) view.pixels.emplace_back(c.u, c.v);
  }
  return view;
}

std::vector<ScanPoint> placeTurntableViews(const TurntableAxis& axis,
                                           const std::vector<TurntableView>& views,
                                           double angle_sign, const TurntableVolume& volume,
                                           std::vector<int>* view_of_point) {
  std::vector<ScanPoint> out;
  if (view_of_point) view_of_point->clear();
  for (size_t v = 0; v < views.size(); ++v) {
    const Rigid3 t_T_c = turntableTCamera(axis, angle_sign * views[v].angle_rad);
    for (const ScanPoint& p : views[v].points) {
      const Point3 q = t_T_c * Point3(p.x, p.y, p.z);
      if (!volume.contains(q)) continue;
      ScanPoint placed = p;
      placed.x = static_cast<float>(q.x());
      placed.y = static_cast<float>(q.y());
      placed.z = static_cast<float>(q.z());
      out.push_back(placed);
      if (view_of_point) view_of_point->push_back(static_cast<int>(v));
    }
  }
  return out;
}

namespace {

// A hash grid of cells radius_m wide: the neighbours within radius_m lie in the 27 cells around.
class NeighbourGrid {
 public:
  NeighbourGrid(const std::vector<ScanPoint>& points, double cell_m)
      : points_(points), inv_cell_(1.0 / cell_m) {
    for (size_t i = 0; i < points.size(); ++i) cells_[key(cellOf(points[i]))].push_back(i);
  }

  template <typename F>
  void forEachNear(const ScanPoint& p, F f) const {
    const Eigen::Vector3i c = cellOf(p);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (size_t j : it->second) f(j);
        }
      }
    }
  }

 private:
  Eigen::Vector3i cellOf(const ScanPoint& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x * inv_cell_)),
                           static_cast<int>(std::floor(p.y * inv_cell_)),
                           static_cast<int>(std::floor(p.z * inv_cell_)));
  }
  static int64_t key(const Eigen::Vector3i& c) {
    // 21 bits a coordinate: +-1 million cells, 5 km at 5 mm cells.
    const auto bits = [](int v) { return static_cast<int64_t>(v + (1 << 20)) & 0x1fffff; };
    return (bits(c.x()) << 42) | (bits(c.y()) << 21) | bits(c.z());
  }

  const std::vector<ScanPoint>& points_;
  double inv_cell_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

}  // namespace

ViewAgreement viewAgreement(const std::vector<ScanPoint>& points, const std::vector<int>& views,
                            const ViewAgreementOptions& options, std::vector<float>* distances_m) {
  if (points.size() != views.size()) {
    throw std::invalid_argument("viewAgreement: " + std::to_string(points.size()) + " points but " +
                                std::to_string(views.size()) + " view indices");
  }
  if (!(options.radius_m > 0) || options.min_neighbours < 4 || options.min_other_views < 1 ||
      !(options.min_spread_fraction >= 0) ||
      (options.fit_profile_curvature && !options.unroll_about_axis)) {
    throw std::invalid_argument("viewAgreement options: radius_m must be > 0, min_neighbours >= 4, "
                                "min_other_views >= 1, min_spread_fraction >= 0, and "
                                "fit_profile_curvature needs unroll_about_axis");
  }
  ViewAgreement result;
  result.points = points.size();
  if (distances_m) distances_m->assign(points.size(), std::numeric_limits<float>::quiet_NaN());
  const NeighbourGrid grid(points, options.radius_m);
  const double r2 = options.radius_m * options.radius_m;
  const double min_spread2 = std::pow(options.min_spread_fraction * options.radius_m, 2);
  std::vector<double> distances;
  std::vector<Point3> near;
  std::set<int> other_views;
  for (size_t i = 0; i < points.size(); ++i) {
    Point3 p(points[i].x, points[i].y, points[i].z);
    const double r_p = p.head<2>().norm();
    const double phi_p = std::atan2(p.y(), p.x());
    if (options.unroll_about_axis && r_p < 2 * options.radius_m) continue;
    near.clear();
    other_views.clear();
    grid.forEachNear(points[i], [&](size_t j) {
      if (views[j] == views[i]) return;
      const Point3 q(points[j].x, points[j].y, points[j].z);
      if ((q - p).squaredNorm() > r2) return;
      if (options.unroll_about_axis) {
        double dphi = std::atan2(q.y(), q.x()) - phi_p;
        dphi -= 2 * kPi * std::round(dphi / (2 * kPi));
        near.emplace_back(r_p * dphi, q.z(), q.head<2>().norm());
      } else {
        near.push_back(q);
      }
      other_views.insert(views[j]);
    });
    if (static_cast<int>(near.size()) < options.min_neighbours ||
        static_cast<int>(other_views.size()) < options.min_other_views) {
      continue;
    }
    if (options.unroll_about_axis) p = Point3(0.0, p.z(), r_p);
    Point3 centroid = Point3::Zero();
    for (const Point3& q : near) centroid += q;
    centroid /= static_cast<double>(near.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Point3& q : near) cov += (q - centroid) * (q - centroid).transpose();
    cov /= static_cast<double>(near.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // ascending eigenvalues
    if (eig.eigenvalues()(1) < min_spread2) continue;
    const Vector3 normal = eig.eigenvectors().col(0);
    double distance = normal.dot(p - centroid);
    if (options.fit_profile_curvature) {
      // In-plane axes: a along the rotation (unrolled x) as far as the plane allows, b across it.
      Vector3 a = Vector3::UnitX() - Vector3::UnitX().dot(normal) * normal;
      if (a.norm() < 1e-6) a = eig.eigenvectors().col(2);
      a.normalize();
      const Vector3 b = normal.cross(a);
      // h = c0 + c1 a + c2 b + c3 b^2 by least squares; the distance is p's height above it.
      Eigen::MatrixXd design(near.size(), 4);
      Eigen::VectorXd h(near.size());
      for (size_t k = 0; k < near.size(); ++k) {
        const Vector3 d = near[k] - centroid;
        const double tb = b.dot(d);
        design.row(k) << 1.0, a.dot(d), tb, tb * tb;
        h(k) = normal.dot(d);
      }
      const Eigen::Vector4d c = design.colPivHouseholderQr().solve(h);
      const Vector3 d = p - centroid;
      const double tb = b.dot(d);
      distance = normal.dot(d) - (c(0) + c(1) * a.dot(d) + c(2) * tb + c(3) * tb * tb);
    }
    distance = std::abs(distance);
    distances.push_back(distance);
    if (distances_m) (*distances_m)[i] = static_cast<float>(distance);
  }
  result.evaluated = distances.size();
  if (distances.empty()) return result;
  double sum2 = 0.0;
  for (double d : distances) sum2 += d * d;
  result.rms_m = std::sqrt(sum2 / distances.size());
  result.median_m = quantile(distances, 0.5);
  result.p95_m = quantile(distances, 0.95);
  return result;
}

TurntableObjectSize turntableObjectSize(const std::vector<ScanPoint>& points) {
  TurntableObjectSize size;
  if (points.empty()) return size;
  std::vector<double> z;
  z.reserve(points.size());
  for (const ScanPoint& p : points) z.push_back(p.z);
  size.height_m = quantile(z, 0.999);
  constexpr double kSlice = 0.005;
  constexpr int kDirections = 90;
  std::unordered_map<int, std::vector<Eigen::Vector2d>> slices;
  for (const ScanPoint& p : points) {
    slices[static_cast<int>(std::floor(p.z / kSlice))].emplace_back(p.x, p.y);
  }
  for (const auto& [index, xy] : slices) {
    if (xy.size() < 50) continue;
    double widest = 0.0, narrowest = std::numeric_limits<double>::infinity();
    std::vector<double> s(xy.size());
    for (int k = 0; k < kDirections; ++k) {
      const double a = kPi * k / kDirections;
      const Eigen::Vector2d d(std::cos(a), std::sin(a));
      for (size_t i = 0; i < xy.size(); ++i) s[i] = d.dot(xy[i]);
      const double width = quantile(s, 0.995) - quantile(s, 0.005);
      widest = std::max(widest, width);
      narrowest = std::min(narrowest, width);
    }
    const double middle = (index + 0.5) * kSlice;
    if (widest > size.max_width_m) {
      size.max_width_m = widest;
      size.max_width_at_m = middle;
    }
    if (narrowest > size.body_width_m) {
      size.body_width_m = narrowest;
      size.body_width_at_m = middle;
    }
  }
  return size;
}

std::optional<double> laserTopHeight(const TurntableAxis& axis,
                                     const std::vector<TurntableView>& views, double max_radius_m,
                                     double search_m, size_t min_points) {
  // Heights and radii do not change as the table turns: angle 0 serves every view.
  const Rigid3 t_T_c = turntableTCamera(axis, 0.0);
  std::vector<double> heights;
  for (const TurntableView& view : views) {
    for (const ScanPoint& p : view.points) {
      const Point3 q = t_T_c * Point3(p.x, p.y, p.z);
      if (std::abs(q.z()) <= search_m && q.head<2>().norm() <= max_radius_m) {
        heights.push_back(q.z());
      }
    }
  }
  if (heights.empty()) return std::nullopt;
  constexpr double kBin = 0.001;
  std::unordered_map<int, size_t> bins;
  for (double h : heights) ++bins[static_cast<int>(std::floor(h / kBin))];
  int peak = 0;
  size_t most = 0;
  for (const auto& [bin, count] : bins) {
    if (count > most || (count == most && bin < peak)) {
      most = count;
      peak = bin;
    }
  }
  const double centre = (peak + 0.5) * kBin;
  std::vector<double> layer;
  for (double h : heights) {
    if (std::abs(h - centre) <= 0.002) layer.push_back(h);
  }
  if (layer.size() < min_points) return std::nullopt;
  return quantile(layer, 0.5);
}

TurntableAxis axisOntoTop(const TurntableAxis& axis, double top_height_m) {
  // The point c becomes s c with direction . (s c) = direction . c + top_height_m.
  const double along = axis.direction.dot(axis.point_m);
  if (std::abs(along) < 1e-3 * axis.point_m.norm()) {
    throw std::invalid_argument("axisOntoTop: the camera ray through the axis point runs across "
                                "the axis; its height cannot be corrected by a scale");
  }
  TurntableAxis out = axis;
  out.point_m = axis.point_m * (1.0 + top_height_m / along);
  return out;
}

namespace {

double bilinear(const cv::Mat& grey, double u, double v) {
  const int x = static_cast<int>(std::floor(u)), y = static_cast<int>(std::floor(v));
  const double fx = u - x, fy = v - y;
  const auto at = [&](int yy, int xx) { return static_cast<double>(grey.at<uchar>(yy, xx)); };
  return (1 - fy) * ((1 - fx) * at(y, x) + fx * at(y, x + 1)) +
         fy * ((1 - fx) * at(y + 1, x) + fx * at(y + 1, x + 1));
}

}  // namespace

TextureAgreement topTextureAgreement(const CameraModel& camera, const TurntableAxis& axis,
                                     double top_height_m, const cv::Mat& grey_a, double angle_a_rad,
                                     const cv::Mat& grey_b, double angle_b_rad, double angle_sign,
                                     double min_radius_m, double max_radius_m, int step_px) {
  const Intrinsics& k = camera.intrinsics();
  for (const cv::Mat* g : {&grey_a, &grey_b}) {
    if (g->type() != CV_8UC1 || g->cols != k.width || g->rows != k.height) {
      throw std::invalid_argument("topTextureAgreement: the photos must be 8-bit grey, " +
                                  std::to_string(k.width) + "x" + std::to_string(k.height));
    }
  }
  if (step_px < 1) throw std::invalid_argument("topTextureAgreement: step_px must be >= 1");
  const Plane top = Plane::throughPoint(axis.direction, axis.point_m + top_height_m * axis.direction);
  const Rigid3 t_T_a = turntableTCamera(axis, angle_sign * angle_a_rad);
  const Rigid3 b_T_t = turntableTCamera(axis, angle_sign * angle_b_rad).inverse();
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  size_t n = 0;
  for (int v = 0; v < k.height; v += step_px) {
    for (int u = 0; u < k.width; u += step_px) {
      const Ray ray = camera.pixelToRay(Pixel(u, v));
      const std::optional<double> t = intersect(ray, top);
      if (!t) continue;
      const Point3 q = t_T_a * ray.at(*t);
      const double radius = q.head<2>().norm();
      if (radius < min_radius_m || radius > max_radius_m) continue;
      const std::optional<Pixel> pb = camera.project(b_T_t * q);
      if (!pb || pb->x() < 0 || pb->y() < 0 || pb->x() >= k.width - 1 || pb->y() >= k.height - 1) {
        continue;
      }
      const double a = grey_a.at<uchar>(v, u), b = bilinear(grey_b, pb->x(), pb->y());
      sa += a;
      sb += b;
      saa += a * a;
      sbb += b * b;
      sab += a * b;
      ++n;
    }
  }
  TextureAgreement result;
  result.pixels = n;
  if (n < 2) return result;
  const double ma = sa / n, mb = sb / n;
  const double var = (saa / n - ma * ma) * (sbb / n - mb * mb);
  result.ncc = var > 0 ? (sab / n - ma * mb) / std::sqrt(var) : 0.0;
  return result;
}

}  // namespace scanner
