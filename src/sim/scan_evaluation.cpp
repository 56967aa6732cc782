#include "scanner/sim/scan_evaluation.h"

#include "scanner/core/scan_frames.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include <opencv2/core/utility.hpp>

#include "scanner/core/geometry.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/target_texture.h"

namespace scanner {
namespace sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double planeDistance(const SceneObject& o, const Point3& p) {
  return std::abs(o.normal.dot(p - o.center));
}

double sphereDistance(const SceneObject& o, const Point3& p) {
  return std::abs((p - o.center).norm() - o.radius);
}

// The signed distance of a box: outside, the distance to the box; inside, minus the distance to
// the nearest face.
double boxDistance(const SceneObject& o, const Point3& p) {
  const Vector3 q = (o.rotation.transpose() * (p - o.center)).cwiseAbs() - 0.5 * o.size;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return std::abs(outside + inside);
}

// A capped cylinder is the box of (radial, axial) in two dimensions.
double cylinderDistance(const SceneObject& o, const Point3& p) {
  const Vector3 w = p - o.center;
  const double axial = w.dot(o.normal);
  const double radial = (w - axial * o.normal).norm();
  const Eigen::Vector2d q(radial - o.radius, std::abs(axial) - 0.5 * o.length);
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return std::abs(outside + inside);
}

// Ericson, Real-Time Collision Detection, 5.1.5: the closest point by Voronoi region.
Point3 closestOnTriangle(const Point3& p, const Point3& a, const Point3& b, const Point3& c) {
  const Vector3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vector3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vector3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) {  // degenerate triangle: its edges are all there is
    const Vector3 bc = c - b;
    auto segment = [&](const Point3& s, const Vector3& e) -> Point3 {
      const double len2 = e.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - s).dot(e) / len2, 0.0, 1.0) : 0.0;
      return s + t * e;
    };
    const Point3 candidates[3] = {segment(a, ab), segment(a, ac), segment(b, bc)};
    const Point3* best = &candidates[0];
    for (const Point3& q : candidates) {
      if ((p - q).squaredNorm() < (p - *best).squaredNorm()) best = &q;
    }
    return *best;
  }
  return a + vb / denom * ab + vc / denom * ac;
}

double squaredPointTriangle(const Point3& p, const Point3& a, const Point3& b, const Point3& c) {
  return (p - closestOnTriangle(p, a, b, c)).squaredNorm();
}

double meshBruteForce(const Mesh& mesh, const Point3& p) {
  double best = kInf;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    best = std::min(best, squaredPointTriangle(p, mesh.vertices[t[0]].cast<double>(),
                                               mesh.vertices[t[1]].cast<double>(),
                                               mesh.vertices[t[2]].cast<double>()));
  }
  return std::sqrt(best);
}

// The triangles of one mesh in a uniform grid of cubic cells (compressed rows of triangle
// indices per cell): a query visits rings of cells around the point until no nearer triangle can
// remain.
class TriangleGrid {
 public:
  explicit TriangleGrid(const Mesh& mesh) {
    const size_t n = mesh.triangles.size();
    corners_.reserve(3 * n);
    lo_ = Point3::Constant(kInf);
    hi_ = Point3::Constant(-kInf);
    double area = 0.0;
    for (const Eigen::Vector3i& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) {
        const Point3 v = mesh.vertices[t[k]].cast<double>();
        corners_.push_back(v);
        lo_ = lo_.cwiseMin(v);
        hi_ = hi_.cwiseMax(v);
      }
      const Point3* c = &corners_[corners_.size() - 3];
      area += 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
    }
    if (n == 0) return;
    // Cells about the size of a triangle: each triangle touches a few, each cell holds a few.
    const double extent = (hi_ - lo_).maxCoeff();
    cell_ = std::max({std::sqrt(area / static_cast<double>(n)), extent / 256.0, 1e-6});
    for (int i = 0; i < 3; ++i) {
      dims_[i] = std::max(1, static_cast<int>(std::ceil((hi_[i] - lo_[i]) / cell_ + 1e-9)));
    }
    const size_t cells = static_cast<size_t>(dims_[0]) * dims_[1] * dims_[2];
    std::vector<uint32_t> counts(cells + 1, 0);
    auto forEachCell = [&](size_t tri, auto f) {
      const Point3* c = &corners_[3 * tri];
      const Eigen::Vector3i a = cellOf(c[0].cwiseMin(c[1]).cwiseMin(c[2]));
      const Eigen::Vector3i b = cellOf(c[0].cwiseMax(c[1]).cwiseMax(c[2]));
      for (int x = a[0]; x <= b[0]; ++x)
        for (int y = a[1]; y <= b[1]; ++y)
          for (int z = a[2]; z <= b[2]; ++z) f(index(x, y, z));
    };
    for (size_t t = 0; t < n; ++t) forEachCell(t, [&](size_t c) { ++counts[c + 1]; });
    for (size_t c = 0; c < cells; ++c) counts[c + 1] += counts[c];
    start_ = counts;
    items_.resize(start_.back());
    for (size_t t = 0; t < n; ++t) {
      forEachCell(t, [&](size_t c) { items_[counts[c]++] = static_cast<uint32_t>(t); });
    }
  }

  // The exact distance when it is below `bound`, else infinity; the nearest triangle's index in
  // `triangle` when asked.
  double distance(const Point3& p, double bound, int* triangle = nullptr) const {
    if (items_.empty()) return kInf;
    const double to_box = (lo_ - p).cwiseMax(p - hi_).cwiseMax(0.0).norm();
    if (to_box >= bound) return kInf;
    const Eigen::Vector3i c = cellOf(p);
    double best2 = bound * bound;  // squared; inf stays inf
    bool found = false;
    const int rings = dims_.maxCoeff();
    for (int k = 0; k <= rings; ++k) {
      // Every cell of ring k is at least k - 1 cells from p along some axis.
      const double reach = std::max(to_box, (k - 1) * cell_);
      if (k > 0 && reach * reach >= best2) break;
      auto visit = [&](int x, int y, int z) {
        const size_t cell = index(x, y, z);
        for (uint32_t i = start_[cell]; i < start_[cell + 1]; ++i) {
          const Point3* t = &corners_[3 * static_cast<size_t>(items_[i])];
          const double d2 = squaredPointTriangle(p, t[0], t[1], t[2]);
          if (d2 < best2) {
            best2 = d2;
            found = true;
            if (triangle) *triangle = static_cast<int>(items_[i]);
          }
        }
      };
      const int x0 = std::max(0, c[0] - k), x1 = std::min(dims_[0] - 1, c[0] + k);
      const int y0 = std::max(0, c[1] - k), y1 = std::min(dims_[1] - 1, c[1] + k);
      for (int x = x0; x <= x1; ++x) {
        for (int y = y0; y <= y1; ++y) {
          if (std::abs(x - c[0]) == k || std::abs(y - c[1]) == k) {
            const int z0 = std::max(0, c[2] - k), z1 = std::min(dims_[2] - 1, c[2] + k);
            for (int z = z0; z <= z1; ++z) visit(x, y, z);
          } else {
            if (c[2] - k >= 0) visit(x, y, c[2] - k);
            if (k > 0 && c[2] + k < dims_[2]) visit(x, y, c[2] + k);
          }
        }
      }
    }
    return found ? std::sqrt(best2) : kInf;
  }

  // The centre of the mesh's bounding box.
  Point3 center() const { return 0.5 * (lo_ + hi_); }
  // Triangle t's corners.
  const Point3* corners(int t) const { return &corners_[3 * static_cast<size_t>(t)]; }

 private:
  Eigen::Vector3i cellOf(const Point3& p) const {
    Eigen::Vector3i c;
    for (int i = 0; i < 3; ++i) {
      c[i] = std::clamp(static_cast<int>(std::floor((p[i] - lo_[i]) / cell_)), 0, dims_[i] - 1);
    }
    return c;
  }
  size_t index(int x, int y, int z) const {
    return (static_cast<size_t>(x) * dims_[1] + y) * dims_[2] + z;
  }

  std::vector<Point3> corners_;  // three per triangle
  Point3 lo_, hi_;
  double cell_ = 1.0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  std::vector<uint32_t> start_;  // cell c holds items_[start_[c] .. start_[c + 1])
  std::vector<uint32_t> items_;
};

// A cell of a cubic grid, with the object, packed in 64 bits: 10 bits of object and 18 bits per
// axis reach 2.6 km at 10 mm cells, far beyond any tank.
constexpr int kCellBits = 18;
constexpr int64_t kCellOffset = int64_t(1) << (kCellBits - 1);

bool cellKey(int object, const Point3& p, double cell_m, uint64_t* key) {
  uint64_t k = static_cast<uint64_t>(object);
  for (int i = 0; i < 3; ++i) {
    const double c = std::floor(p[i] / cell_m) + kCellOffset;
    if (!(c >= 0 && c < double(int64_t(1) << kCellBits))) return false;
    k = (k << kCellBits) | static_cast<uint64_t>(c);
  }
  *key = k;
  return true;
}

uint64_t shiftedKey(uint64_t key, int dx, int dy, int dz) {
  // The coordinates never reach the ends of their range for points near a scene's surfaces, so
  // neighbours are plain additions per field.
  const uint64_t mask = (uint64_t(1) << kCellBits) - 1;
  uint64_t z = (key & mask) + dz;
  uint64_t y = ((key >> kCellBits) & mask) + dy;
  uint64_t x = ((key >> 2 * kCellBits) & mask) + dx;
  const uint64_t object = key >> 3 * kCellBits;
  return (((((object << kCellBits) | (x & mask)) << kCellBits) | (y & mask)) << kCellBits) |
         (z & mask);
}

// The assigned cloud points of every object in cells of the coverage radius: "is there a point of
// object i within r of q" visits the 27 cells around q.
class PointHash {
 public:
  PointHash(const std::vector<ScanPoint>& cloud, const std::vector<int>& assignment,
            double cell_m)
      : cell_(cell_m) {
    entries_.reserve(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      if (assignment[i] < 0) continue;
      uint64_t key;
      if (cellKey(assignment[i], point(cloud[i]), cell_, &key)) {
        entries_.push_back({key, static_cast<uint32_t>(i)});
      }
    }
    std::sort(entries_.begin(), entries_.end());
    cells_.reserve(entries_.size() / 4 + 1);
    for (size_t i = 0; i < entries_.size();) {
      size_t j = i;
      while (j < entries_.size() && entries_[j].first == entries_[i].first) ++j;
      cells_.emplace(entries_[i].first, std::make_pair(static_cast<uint32_t>(i),
                                                       static_cast<uint32_t>(j)));
      i = j;
    }
  }

  bool anyWithin(const std::vector<ScanPoint>& cloud, int object, const Point3& q,
                 double radius_m) const {
    uint64_t key;
    if (!cellKey(object, q, cell_, &key)) return false;
    const double r2 = radius_m * radius_m;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(shiftedKey(key, dx, dy, dz));
          if (it == cells_.end()) continue;
          for (uint32_t i = it->second.first; i < it->second.second; ++i) {
            if ((point(cloud[entries_[i].second]) - q).squaredNorm() <= r2) return true;
          }
        }
      }
    }
    return false;
  }

  static Point3 point(const ScanPoint& p) { return Point3(p.x, p.y, p.z); }

 private:
  double cell_;
  std::vector<std::pair<uint64_t, uint32_t>> entries_;  // (cell key, cloud index), sorted
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> cells_;
};

double median(const std::vector<float>& values) { return medianOf(values, kNaN); }

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (const unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);  // UTF-8 passes through unchanged
        }
    }
  }
  return out + "\"";
}

std::string jsonNumber(double v, int precision = 6) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream out;
  out << std::setprecision(precision) << v;
  return out.str();
}

std::string statsJson(const DistanceStats& s) {
  return "\"points\": " + std::to_string(s.points) + ", \"rms_mm\": " + jsonNumber(s.rms_mm) +
         ", \"mean_mm\": " + jsonNumber(s.mean_mm) + ", \"p95_mm\": " + jsonNumber(s.p95_mm) +
         ", \"max_mm\": " + jsonNumber(s.max_mm);
}

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream out;
  out << std::fixed << std::setprecision(decimals) << v;
  return out.str();
}

// Columns padded to their widest cell; the first column left-aligned, the others right-aligned.
std::string alignedTable(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width;
  for (const auto& row : rows) {
    if (width.size() < row.size()) width.resize(row.size(), 0);
    for (size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], row[i].size());
  }
  std::ostringstream out;
  for (const auto& row : rows) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i) {
      const std::string pad(width[i] - row[i].size(), ' ');
      line += i == 0 ? row[i] + pad : "  " + pad + row[i];
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out << line << "\n";
  }
  return out.str();
}

std::vector<std::string> statsCells(const DistanceStats& s) {
  return {std::to_string(s.points), fixed(s.rms_mm, 2), fixed(s.mean_mm, 2), fixed(s.p95_mm, 2),
          fixed(s.max_mm, 2)};
}

}  // namespace

std::string typeName(SceneObject::Type type) {
  switch (type) {
    case SceneObject::Type::kPlane: return "plane";
    case SceneObject::Type::kBox: return "box";
    case SceneObject::Type::kSphere: return "sphere";
    case SceneObject::Type::kCylinder: return "cylinder";
    case SceneObject::Type::kMesh: return "mesh";
    case SceneObject::Type::kTarget: return "target";
  }
  return "unknown";
}

double pointTriangleDistance(const Point3& p, const Point3& a, const Point3& b, const Point3& c) {
  return std::sqrt(squaredPointTriangle(p, a, b, c));
}

double surfaceDistance(const SceneObject& object, const Point3& p) {
  switch (object.type) {
    case SceneObject::Type::kPlane: return planeDistance(object, p);
    case SceneObject::Type::kSphere: return sphereDistance(object, p);
    case SceneObject::Type::kBox: return boxDistance(object, p);
    case SceneObject::Type::kCylinder: return cylinderDistance(object, p);
    case SceneObject::Type::kMesh: return object.mesh ? meshBruteForce(*object.mesh, p) : kInf;
    case SceneObject::Type::kTarget: return object.texture ? object.texture->distance(p) : kInf;
  }
  return kInf;
}

struct SceneDistance::Impl {
  std::vector<SceneObject> objects;
  std::vector<int> analytic;                            // indices of the primitives
  std::vector<std::pair<int, TriangleGrid>> meshes;     // (object index, grid)
};

SceneDistance::SceneDistance(const Scene& scene) : impl_(std::make_unique<Impl>()) {
  impl_->objects = scene.objects;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    if (o.type != SceneObject::Type::kMesh) {
      impl_->analytic.push_back(static_cast<int>(i));
    } else if (o.mesh) {
      impl_->meshes.emplace_back(static_cast<int>(i), TriangleGrid(*o.mesh));
    }
  }
}

SceneDistance::~SceneDistance() = default;

size_t SceneDistance::size() const { return impl_->objects.size(); }

NearestSurface SceneDistance::nearest(const Point3& p) const {
  NearestSurface best;
  for (int i : impl_->analytic) {
    const double d = surfaceDistance(impl_->objects[i], p);
    if (d < best.distance_m) best = {i, d};
  }
  // Meshes last, so that their search stops at the nearest primitive found so far.
  for (const auto& [index, grid] : impl_->meshes) {
    const double d = grid.distance(p, best.distance_m);
    if (d < best.distance_m || (d == best.distance_m && index < best.object)) best = {index, d};
  }
  return best;
}

struct MeshDistance::Impl {
  explicit Impl(const Mesh& mesh) : grid(mesh) {}
  TriangleGrid grid;
};

MeshDistance::MeshDistance(const Mesh& mesh) {
  if (mesh.triangles.empty()) throw std::invalid_argument("the mesh has no triangles");
  impl_ = std::make_unique<Impl>(mesh);
}

MeshDistance::~MeshDistance() = default;

double MeshDistance::signedDistance(const Point3& p, double max_distance_m) const {
  int t = -1;
  const double d = impl_->grid.distance(p, max_distance_m, &t);
  if (!std::isfinite(d) || t < 0) return std::numeric_limits<double>::quiet_NaN();
  const Point3* c = impl_->grid.corners(t);
  const Vector3 normal = (c[1] - c[0]).cross(c[2] - c[0]);
  const Point3 foot = closestOnTriangle(p, c[0], c[1], c[2]);
  return normal.dot(p - foot) < 0.0 ? -d : d;
}

double SceneDistance::distance(int index, const Point3& p) const {
  if (index < 0 || static_cast<size_t>(index) >= impl_->objects.size()) {
    throw std::out_of_range("SceneDistance: no object " + std::to_string(index));
  }
  for (const auto& [i, grid] : impl_->meshes) {
    if (i == index) return grid.distance(p, kInf);
  }
  return surfaceDistance(impl_->objects[index], p);
}

void validate(const EvaluationOptions& o) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("scan evaluation: " + what);
  };
  require(o.outlier_mm > 0, "outlier_mm must be positive (mm), e.g. 10");
  require(o.wrong_surface_mm > 0 && o.wrong_surface_mm <= o.outlier_mm,
          "wrong_surface_mm must be positive and at most outlier_mm (mm), e.g. 3");
  require(o.footprint_px >= 0 && o.footprint_px <= 2,
          "footprint_px must lie in [0, 2] (pixels), e.g. 0.5");
  require(o.coverage_step_deg > 0 && o.coverage_step_deg <= 360,
          "coverage_step_deg must lie in (0, 360], e.g. 2");
  require(o.coverage_pixel_step >= 1, "coverage_pixel_step must be at least 1 pixel, e.g. 16");
  require(o.coverage_radius_mm > 0, "coverage_radius_mm must be positive (mm), e.g. 20");
  require(o.coverage_voxel_mm > 0, "coverage_voxel_mm must be positive (mm), e.g. 10");
  require(o.visible_assign_mm > 0, "visible_assign_mm must be positive (mm), e.g. 1");
  require(o.lit_tolerance_mm >= 0, "lit_tolerance_mm must not be negative (mm), e.g. 2");
  require(std::is_sorted(o.bin_edges_m.begin(), o.bin_edges_m.end()) &&
              (o.bin_edges_m.empty() || o.bin_edges_m.front() > 0),
          "bin_edges_m must be positive and increasing, e.g. [1.5, 2.75]");
  require(o.bin_labels.size() == o.bin_edges_m.size() + 1,
          "bin_labels needs one label more than bin_edges_m has edges");
}

DistanceStats distanceStats(std::vector<float>* distances_m) {
  DistanceStats s;
  std::vector<float>& d = *distances_m;
  s.points = d.size();
  if (d.empty()) return s;
  double sum = 0.0, sum2 = 0.0, max = 0.0;
  for (const float v : d) {
    sum += v;
    sum2 += double(v) * v;
    max = std::max(max, double(v));
  }
  const size_t n = d.size();
  // Nearest rank: the smallest value with at least 95 % of the values at or below it.
  const size_t rank = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(n)));
  const size_t k = std::clamp<size_t>(rank, 1, n) - 1;
  std::nth_element(d.begin(), d.begin() + k, d.end());
  s.rms_mm = 1e3 * std::sqrt(sum2 / n);
  s.mean_mm = 1e3 * sum / n;
  s.p95_mm = 1e3 * d[k];
  s.max_mm = 1e3 * max;
  return s;
}

std::vector<std::vector<Point3>> visibleSurface(const Scene& scene, const RigConfig& rig,
                                                const SceneDistance& distance,
                                                const EvaluationOptions& options) {
  validate(options);
  if (scene.objects.size() >= (size_t(1) << (64 - 3 * kCellBits))) {
    throw std::invalid_argument("visibleSurface: the scene has more than 1023 objects");
  }
  if (rig.lasers.empty()) {
    throw std::invalid_argument(
        "visibleSurface: the rig has no laser, so no projector apex to test what is lit; give a "
        "rig file with projector.lasers");
  }
  const Renderer renderer(scene, rig);
  const CameraModel& camera = renderer.camera();
  const Point3 apex = rig.lasers[0].origin_camera;
  const int step = options.coverage_pixel_step;
  const int width = rig.camera.width, height = rig.camera.height;
  const double voxel = 1e-3 * options.coverage_voxel_mm;
  const double assign = 1e-3 * options.visible_assign_mm;
  const double lit_tolerance = 1e-3 * options.lit_tolerance_mm;

  std::vector<Ray> rays;
  for (int v = step / 2; v < height; v += step) {
    for (int u = step / 2; u < width; u += step) rays.push_back(camera.pixelToRay(Pixel(u, v)));
  }
  const int angles = std::max(1, static_cast<int>(std::ceil(360.0 / options.coverage_step_deg -
                                                            1e-9)));
  // Per angle, the samples deduplicated within it; merged in angle order, so the result does not
  // depend on the threading.
  std::vector<std::vector<std::pair<uint64_t, Point3>>> per_angle(angles);
  cv::parallel_for_(cv::Range(0, angles), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      const double angle = degToRad(k * options.coverage_step_deg);
      const Rigid3 base_T_camera = renderer.baseTCamera(angle);
      // Two batches: the camera rays, then from the apex toward what they hit.
      const std::vector<std::optional<double>> hits = renderer.firstHits(angle, rays);
      std::vector<Point3> points;
      std::vector<double> reach;
      std::vector<Ray> from_apex;
      for (size_t i = 0; i < rays.size(); ++i) {
        if (!hits[i]) continue;
        const Point3 hit = rays[i].at(*hits[i]);
        const Vector3 to_hit = hit - apex;
        const double r = to_hit.norm();
        if (!(r > 0)) continue;
        points.push_back(hit);
        reach.push_back(r);
        from_apex.push_back(Ray{apex, to_hit / r});
      }
      const std::vector<std::optional<double>> lit = renderer.firstHits(angle, from_apex);
      std::unordered_map<uint64_t, Point3> seen;
      for (size_t i = 0; i < points.size(); ++i) {
        if (lit[i] && *lit[i] < reach[i] - lit_tolerance) continue;  // the projector's shadow
        const Point3 p = base_T_camera * points[i];
        const NearestSurface n = distance.nearest(p);
        if (n.object < 0 || n.distance_m > assign) continue;
        uint64_t key;
        if (cellKey(n.object, p, voxel, &key)) seen.emplace(key, p);
      }
      per_angle[k].assign(seen.begin(), seen.end());
      std::sort(per_angle[k].begin(), per_angle[k].end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
    }
  });

  std::vector<std::vector<Point3>> samples(scene.objects.size());
  std::unordered_map<uint64_t, char> kept;
  for (const auto& list : per_angle) {
    for (const auto& [key, p] : list) {
      if (kept.emplace(key, 0).second) samples[key >> 3 * kCellBits].push_back(p);
    }
  }
  return samples;
}

namespace {

// Each point against the nearest true surface: its object, or kOutlier beyond outlier_mm.
void scoreByNearest(const std::vector<ScanPoint>& cloud, const SceneDistance& distance,
                    const EvaluationOptions& options, std::vector<int>* verdicts,
                    std::vector<float>* point_distance) {
  const double outlier_m = 1e-3 * options.outlier_mm;
  cv::parallel_for_(cv::Range(0, static_cast<int>((cloud.size() + 4095) / 4096)),
                    [&](const cv::Range& range) {
    const size_t end = std::min(cloud.size(), size_t(range.end) * 4096);
    for (size_t i = size_t(range.start) * 4096; i < end; ++i) {
      const Point3 p(cloud[i].x, cloud[i].y, cloud[i].z);
      if (!p.allFinite()) {
        (*verdicts)[i] = kNonFinite;
        continue;
      }
      const NearestSurface n = distance.nearest(p);
      (*point_distance)[i] = static_cast<float>(n.distance_m);
      (*verdicts)[i] = n.distance_m <= outlier_m ? n.object : kOutlier;
    }
  });
}

// Each point against what its camera saw: traced by its time field to its frame, through the
// camera at that frame's joint angle to its pixel, and along that pixel's ray to the first surface
// (object k, hit H, normal n). Its distance is |n.(p - H)|. Farther than wrong_surface_mm from
// there, it is on what its pixel saw when it lies within wrong_surface_mm of where a ray
// footprint_px to either side of its pixel met a surface (an occluding edge within the pixel).
// Still farther than wrong_surface_mm, and within it of any true surface: kWrongSurface
// (*seen_on: k, what the centre's ray met); beyond outlier_mm: kOutlier; no surface on the
// centre's ray or no pixel: kUnseen.
void scoreBySight(const Scene& scene, const RigConfig& rig, const std::vector<ScanPoint>& cloud,
                  const std::vector<PlacedFrame>& frames, const SceneDistance& distance,
                  const EvaluationOptions& options, std::vector<int>* verdicts,
                  std::vector<float>* point_distance, std::vector<int>* seen_on,
                  const MovingBase* moving, std::vector<float>* point_range) {
  // Each frame's base: where it was placed, and where it truly was (static: the scene's origin).
  std::vector<Rigid3> placed_base(frames.size(), Rigid3::Identity());
  std::vector<Rigid3> true_base(frames.size(), Rigid3::Identity());
  if (moving) {
    const auto poseAt = [](const std::vector<PathPose>& path, double t, const char* which) {
      const PathPose* pose = poseAtTime(path, t);
      if (!pose) {
        std::ostringstream m;
        m << std::setprecision(17) << "evaluateScan: the " << which << " path has no pose at "
          << t << " s, a frame of the cloud; give the files of this scan";
        throw std::invalid_argument(m.str());
      }
      return pose->world_T_base;
    };
    for (const std::vector<PathPose>* path : {&moving->placed, &moving->truth}) {
      if (!std::is_sorted(path->begin(), path->end(), [](const PathPose& a, const PathPose& b) {
            return a.time_s < b.time_s;
          })) {
        throw std::invalid_argument("evaluateScan: a path's poses are not in time order");
      }
    }
    for (size_t k = 0; k < frames.size(); ++k) {
      placed_base[k] = poseAt(moving->placed, frames[k].time_s, "placed (the cloud's trajectory)");
      true_base[k] = poseAt(moving->truth, frames[k].time_s, "true (base_truth.csv)");
    }
  }
  std::vector<size_t> by_time(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) by_time[k] = k;
  std::sort(by_time.begin(), by_time.end(),
            [&](size_t a, size_t b) { return frames[a].time_s < frames[b].time_s; });
  // A point's time is its frame's, to the digit (the frames file keeps every digit).
  constexpr double kSameTime_s = 1e-6;
  std::vector<std::vector<size_t>> members(frames.size());
  size_t unmatched = 0;
  double first_unmatched_s = 0.0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!Point3(cloud[i].x, cloud[i].y, cloud[i].z).allFinite()) {
      (*verdicts)[i] = kNonFinite;
      continue;
    }
    const double t = cloud[i].time;
    auto it = std::lower_bound(by_time.begin(), by_time.end(), t - kSameTime_s,
                               [&](size_t k, double v) { return frames[k].time_s < v; });
    if (it == by_time.end() || std::abs(frames[*it].time_s - t) > kSameTime_s) {
      if (unmatched++ == 0) first_unmatched_s = t;
      continue;
    }
    members[*it].push_back(i);
  }
  if (unmatched > 0) {
    std::ostringstream m;
    m << std::setprecision(17) << "evaluateScan: " << unmatched << " of " << cloud.size()
      << " points have a time that no frame of the frames file has (the first " << first_unmatched_s
      << " s): the frames file is not this cloud's; give the one saved beside it";
    throw std::invalid_argument(m.str());
  }

  const Renderer renderer(scene, rig);
  const CameraModel& camera = renderer.camera();
  const double outlier_m = 1e-3 * options.outlier_mm;
  const double wrong_m = 1e-3 * options.wrong_surface_mm;
  cv::parallel_for_(cv::Range(0, static_cast<int>(frames.size())), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      if (members[k].empty()) continue;
      const double angle = frames[k].joint_angle_rad;
      // The pixel from where the point was placed; its ray, and the point, where the camera was.
      const Rigid3 camera_T_base = (placed_base[k] * renderer.baseTCamera(angle)).inverse();
      const Rigid3 true_camera_T_placed =
          (true_base[k] * renderer.baseTCamera(angle)).inverse() * placed_base[k] *
          renderer.baseTCamera(angle);
      FrameSpec spec;
      spec.joint_angle_rad = angle;
      spec.scene_T_base = true_base[k];
      std::vector<Ray> rays;
      std::vector<size_t> traced;
      std::vector<Point3> at;  // the points in camera_optical
      std::vector<Pixel> pixels;
      for (const size_t i : members[k]) {
        const Point3 p = camera_T_base * Point3(cloud[i].x, cloud[i].y, cloud[i].z);
        const std::optional<Pixel> pixel = camera.project(p);
        if (!pixel) {
          (*verdicts)[i] = kUnseen;
          continue;
        }
        rays.push_back(camera.pixelToRay(*pixel));
        traced.push_back(i);
        at.push_back(true_camera_T_placed * p);
        if (moving) {
          // Its horizontal range from where the base truly stood.
          const Point3 in_base = renderer.baseTCamera(angle) * at.back();
          (*point_range)[i] = static_cast<float>(std::hypot(in_base.x(), in_base.y()));
        }
        pixels.push_back(*pixel);
      }
      const std::vector<std::optional<SurfaceHit>> hits = renderer.surfaceHits(spec, rays);
      // Each point's distance from its ray's surface, along the surface's normal at the hit.
      std::vector<double> off(traced.size(), std::numeric_limits<double>::infinity());
      std::vector<int> on(traced.size(), -1);  // the object it is scored on
      for (size_t j = 0; j < traced.size(); ++j) {
        if (!hits[j]) continue;
        off[j] = std::abs(hits[j]->normal.dot(at[j] - rays[j].at(hits[j]->t)));
        on[j] = hits[j]->object;
      }
      // A point off its ray's surface is on what its pixel saw when it lies within
      // wrong_surface_mm of where a ray at the edge of its pixel met a surface (the straight
      // distance: along a face seen edge-on every point is near the face's plane).
      if (options.footprint_px > 0) {
        const double h = options.footprint_px;
        const Eigen::Vector2d sides[4] = {{h, 0}, {-h, 0}, {0, h}, {0, -h}};
        std::vector<size_t> off_surface;
        std::vector<Ray> side_rays;
        for (size_t j = 0; j < traced.size(); ++j) {
          if (!hits[j] || off[j] <= wrong_m) continue;
          off_surface.push_back(j);
          for (const Eigen::Vector2d& d : sides) {
            side_rays.push_back(camera.pixelToRay(Pixel(pixels[j].x() + d.x(), pixels[j].y() + d.y())));
          }
        }
        const std::vector<std::optional<SurfaceHit>> side_hits =
            renderer.surfaceHits(spec, side_rays);
        for (size_t q = 0; q < off_surface.size(); ++q) {
          const size_t j = off_surface[q];
          for (size_t s = 4 * q; s < 4 * q + 4; ++s) {
            if (!side_hits[s]) continue;
            const double near = (at[j] - side_rays[s].at(side_hits[s]->t)).norm();
            if (near <= wrong_m && near < off[j]) {
              off[j] = near;
              on[j] = side_hits[s]->object;
            }
          }
        }
      }
      for (size_t j = 0; j < traced.size(); ++j) {
        const size_t i = traced[j];
        if (!hits[j]) {
          (*verdicts)[i] = kUnseen;
          continue;
        }
        (*point_distance)[i] = static_cast<float>(off[j]);
        if (off[j] > wrong_m &&
            distance.nearest(Point3(cloud[i].x, cloud[i].y, cloud[i].z)).distance_m <= wrong_m) {
          (*verdicts)[i] = kWrongSurface;
          (*seen_on)[i] = hits[j]->object;
        } else {
          (*verdicts)[i] = off[j] <= outlier_m ? on[j] : kOutlier;
        }
      }
    }
  });
}

}  // namespace

ScanEvaluation evaluateScan(const Scene& scene, const RigConfig* rig,
                            const std::vector<ScanPoint>& cloud,
                            const EvaluationOptions& options,
                            const std::vector<PlacedFrame>* frames, const MovingBase* moving) {
  validate(options);
  if (scene.objects.size() >= (size_t(1) << (64 - 3 * kCellBits))) {
    throw std::invalid_argument("evaluateScan: the scene has more than 1023 objects");
  }
  if (frames && !rig) {
    throw std::invalid_argument(
        "evaluateScan: scoring by what the camera saw needs the rig (its camera and joint)");
  }
  ScanEvaluation e;
  e.options = options;
  e.has_coverage = rig != nullptr && options.coverage;
  e.scored_by_sight = frames != nullptr;
  const SceneDistance distance(scene);

  std::vector<int>& assignment = e.verdicts;
  assignment.assign(cloud.size(), kOutlier);
  std::vector<float> point_distance(cloud.size(), 0.0f);
  std::vector<int> seen_on(cloud.size(), -1);
  // Each point's horizontal range from the joint's axis (moving: from where it stood then).
  std::vector<float> point_range(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    point_range[i] = static_cast<float>(std::hypot(cloud[i].x, cloud[i].y));
  }
  if (moving && !frames) {
    throw std::invalid_argument("evaluateScan: a moving base's scan is scored by sight: give its "
                                "frames file too");
  }
  if (moving) e.has_coverage = false;  // the coverage is a static scan's full turn
  if (frames) {
    scoreBySight(scene, *rig, cloud, *frames, distance, options, &assignment, &point_distance,
                 &seen_on, moving, &point_range);
  } else {
    scoreByNearest(cloud, distance, options, &assignment, &point_distance);
  }

  const size_t objects = scene.objects.size();
  std::vector<size_t> counts(objects, 0), wrong(objects, 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int a = assignment[i];
    if (a >= 0) {
      ++counts[a];
    } else if (a == kNonFinite) {
      ++e.non_finite_points;
    } else {
      ++e.outliers;
      if (a == kWrongSurface) {
        ++e.wrong_surface;
        ++wrong[seen_on[i]];
      } else if (a == kUnseen) {
        ++e.unseen;
      }
    }
  }
  e.total_points = cloud.size() - e.non_finite_points;
  e.outlier_percent = e.total_points ? 100.0 * e.outliers / e.total_points : 0.0;

  std::vector<std::vector<float>> distances(objects), ranges(objects);
  for (size_t i = 0; i < objects; ++i) {
    distances[i].reserve(counts[i]);
    ranges[i].reserve(counts[i]);
  }
  std::vector<float> all;
  all.reserve(cloud.size() - e.outliers - e.non_finite_points);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int a = assignment[i];
    if (a < 0) continue;
    distances[a].push_back(point_distance[i]);
    ranges[a].push_back(point_range[i]);
    all.push_back(point_distance[i]);
  }
  e.inliers = distanceStats(&all);
  all = {};

  for (size_t i = 0; i < objects; ++i) {
    const SceneObject& o = scene.objects[i];
    ObjectStats s;
    s.index = static_cast<int>(i);
    s.name = o.name.empty() ? o.label : o.name;
    s.type = typeName(o.type);
    s.is_plane = o.type == SceneObject::Type::kPlane;
    s.range_m = median(ranges[i]);
    ranges[i] = {};
    s.wrong_surface = wrong[i];
    if (counts[i] + wrong[i] > 0) {
      s.wrong_surface_percent = 100.0 * wrong[i] / (counts[i] + wrong[i]);
    }
    e.objects.push_back(s);
  }

  // Bins before the per-object statistics reorder the distances.
  const size_t bins = options.bin_edges_m.size() + 1;
  for (size_t b = 0; b < bins; ++b) {
    RangeBinStats bin;
    bin.label = options.bin_labels[b];
    bin.min_range_m = b == 0 ? 0.0 : options.bin_edges_m[b - 1];
    bin.max_range_m = b + 1 == bins ? kInf : options.bin_edges_m[b];
    e.bins.push_back(bin);
  }
  std::vector<std::vector<float>> pooled(bins);
  for (size_t i = 0; i < objects; ++i) {
    const SceneObject& o = scene.objects[i];
    if (o.type == SceneObject::Type::kPlane) continue;
    double range = e.objects[i].range_m;
    if (!std::isfinite(range)) {
      Point3 c = o.center;
      if (o.type == SceneObject::Type::kMesh && o.mesh && !o.mesh->vertices.empty()) {
        Eigen::Vector3f lo = o.mesh->vertices[0], hi = lo;
        for (const auto& v : o.mesh->vertices) {
          lo = lo.cwiseMin(v);
          hi = hi.cwiseMax(v);
        }
        c = (0.5f * (lo + hi)).cast<double>();
      }
      range = std::hypot(c.x(), c.y());
    }
    size_t b = 0;
    while (b + 1 < bins && range >= e.bins[b].max_range_m) ++b;
    e.bins[b].objects.push_back(static_cast<int>(i));
    pooled[b].insert(pooled[b].end(), distances[i].begin(), distances[i].end());
  }
  for (size_t b = 0; b < bins; ++b) e.bins[b].distance = distanceStats(&pooled[b]);
  pooled = {};
  for (size_t i = 0; i < objects; ++i) {
    e.objects[i].distance = distanceStats(&distances[i]);
    distances[i] = {};
  }

  if (e.has_coverage) {
    const std::vector<std::vector<Point3>> visible =
        visibleSurface(scene, *rig, distance, options);
    const double radius = 1e-3 * options.coverage_radius_mm;
    const PointHash hash(cloud, assignment, radius);
    for (size_t i = 0; i < objects; ++i) {
      ObjectStats& s = e.objects[i];
      s.visible_samples = visible[i].size();
      for (const Point3& q : visible[i]) {
        if (hash.anyWithin(cloud, static_cast<int>(i), q, radius)) ++s.covered_samples;
      }
      if (s.visible_samples > 0) {
        s.coverage = static_cast<double>(s.covered_samples) / s.visible_samples;
      }
    }
  }
  return e;
}

std::string toJson(const ScanEvaluation& e) {
  const EvaluationOptions& o = e.options;
  std::ostringstream out;
  out << "{\n  \"parameters\": {\"scored_by\": "
      << (e.scored_by_sight ? "\"sight\"" : "\"nearest surface\"")
      << ", \"outlier_mm\": " << jsonNumber(o.outlier_mm)
      << ", \"wrong_surface_mm\": " << jsonNumber(o.wrong_surface_mm)
      << ", \"footprint_px\": " << jsonNumber(o.footprint_px)
      << ", \"coverage\": " << (e.has_coverage ? "true" : "false")
      << ", \"coverage_step_deg\": " << jsonNumber(o.coverage_step_deg)
      << ", \"coverage_pixel_step\": " << o.coverage_pixel_step
      << ", \"coverage_radius_mm\": " << jsonNumber(o.coverage_radius_mm)
      << ", \"coverage_voxel_mm\": " << jsonNumber(o.coverage_voxel_mm)
      << ", \"visible_assign_mm\": " << jsonNumber(o.visible_assign_mm)
      << ", \"lit_tolerance_mm\": " << jsonNumber(o.lit_tolerance_mm) << ", \"bin_edges_m\": [";
  for (size_t i = 0; i < o.bin_edges_m.size(); ++i) {
    out << (i ? ", " : "") << jsonNumber(o.bin_edges_m[i]);
  }
  out << "]},\n";
  out << "  \"totals\": {\"points\": " << e.total_points
      << ", \"non_finite_points\": " << e.non_finite_points
      << ", \"inliers\": {" << statsJson(e.inliers) << "}},\n";
  out << "  \"outliers\": {\"points\": " << e.outliers
      << ", \"percent\": " << jsonNumber(e.outlier_percent)
      << ", \"wrong_surface\": " << e.wrong_surface << ", \"unseen\": " << e.unseen << "},\n";
  out << "  \"objects\": [";
  for (size_t i = 0; i < e.objects.size(); ++i) {
    const ObjectStats& s = e.objects[i];
    out << (i ? "," : "") << "\n    {\"index\": " << s.index << ", \"name\": " << jsonString(s.name)
        << ", \"type\": " << jsonString(s.type) << ", " << statsJson(s.distance)
        << ", \"range_m\": " << jsonNumber(s.range_m)
        << ", \"visible_samples\": " << s.visible_samples
        << ", \"covered_samples\": " << s.covered_samples
        << ", \"coverage\": " << jsonNumber(s.coverage)
        << ", \"wrong_surface\": " << s.wrong_surface
        << ", \"wrong_surface_percent\": " << jsonNumber(s.wrong_surface_percent) << "}";
  }
  out << "\n  ],\n  \"bins\": [";
  for (size_t b = 0; b < e.bins.size(); ++b) {
    const RangeBinStats& bin = e.bins[b];
    out << (b ? "," : "") << "\n    {\"label\": " << jsonString(bin.label)
        << ", \"min_range_m\": " << jsonNumber(bin.min_range_m)
        << ", \"max_range_m\": " << jsonNumber(bin.max_range_m) << ", \"objects\": [";
    for (size_t k = 0; k < bin.objects.size(); ++k) {
      out << (k ? ", " : "") << jsonString(e.objects[bin.objects[k]].name);
    }
    out << "], " << statsJson(bin.distance) << "}";
  }
  out << "\n  ]\n}\n";
  return out.str();
}

std::string toTable(const ScanEvaluation& e) {
  std::ostringstream out;
  std::vector<std::vector<std::string>> rows;
  rows.push_back({"object", "type", "points", "rms_mm", "mean_mm", "p95_mm", "max_mm", "range_m",
                  "coverage"});
  if (e.scored_by_sight) rows.back().push_back("wrong surface");
  auto objectRow = [&](const ObjectStats& s) {
    std::vector<std::string> row = {s.name, s.type};
    for (std::string& c : statsCells(s.distance)) row.push_back(c);
    row.push_back(fixed(s.range_m, 2));
    row.push_back(e.has_coverage && std::isfinite(s.coverage)
                      ? fixed(100.0 * s.coverage, 1) + " %"
                      : "-");
    if (e.scored_by_sight) {
      row.push_back(std::to_string(s.wrong_surface) +
                    (std::isfinite(s.wrong_surface_percent)
                         ? " (" + fixed(s.wrong_surface_percent, 2) + " %)"
                         : std::string()));
    }
    rows.push_back(row);
  };
  for (const ObjectStats& s : e.objects) {
    if (!s.is_plane) objectRow(s);
  }
  out << (e.scored_by_sight
              ? "Objects (distance to the surface each point's camera ray met first)\n"
              : "Objects (distance to the nearest true surface)\n")
      << alignedTable(rows) << "\n";

  rows.resize(1);
  rows[0][0] = "plane";
  for (const ObjectStats& s : e.objects) {
    if (s.is_plane) objectRow(s);
  }
  if (rows.size() > 1) {
    out << "Planes (floor and walls span all ranges)\n" << alignedTable(rows) << "\n";
  }

  rows.clear();
  rows.push_back({"range bin", "range_m", "objects", "points", "rms_mm", "mean_mm", "p95_mm",
                  "max_mm"});
  for (const RangeBinStats& b : e.bins) {
    std::vector<std::string> row = {
        b.label, fixed(b.min_range_m, 2) + " - " +
                     (std::isfinite(b.max_range_m) ? fixed(b.max_range_m, 2) : std::string("inf")),
        std::to_string(b.objects.size())};
    for (std::string& c : statsCells(b.distance)) row.push_back(c);
    rows.push_back(row);
  }
  out << "By range (non-plane objects pooled)\n" << alignedTable(rows) << "\n";

  out << "Points: " << e.total_points;
  if (e.non_finite_points) out << " (and " << e.non_finite_points << " non-finite, skipped)";
  out << "; inliers rms " << fixed(e.inliers.rms_mm, 2) << " mm, p95 " << fixed(e.inliers.p95_mm, 2)
      << " mm\n";
  if (e.scored_by_sight) {
    out << "Outliers (farther than " << fixed(e.options.outlier_mm, 1)
        << " mm from the surface their camera saw, on a wrong surface, or unseen): " << e.outliers
        << " (" << fixed(e.outlier_percent, 3) << " %); on a wrong surface (over "
        << fixed(e.options.wrong_surface_mm, 1) << " mm from what their camera saw, within it of "
        << "another surface) " << e.wrong_surface << ", unseen " << e.unseen
        << "; a pixel saw what lies within " << fixed(e.options.footprint_px, 2)
        << " px of its centre\n";
  } else {
    out << "Outliers (farther than " << fixed(e.options.outlier_mm, 1)
        << " mm from every surface): " << e.outliers << " (" << fixed(e.outlier_percent, 3)
        << " %); scored against the nearest surface: give the cloud's frames to score what the "
           "camera saw\n";
  }
  if (e.has_coverage) {
    out << "Coverage: visible surface on a " << fixed(e.options.coverage_voxel_mm, 1)
        << " mm grid, camera rays every " << e.options.coverage_pixel_step << " px, joint every "
        << fixed(e.options.coverage_step_deg, 2) << " deg; covered within "
        << fixed(e.options.coverage_radius_mm, 1) << " mm of a point of the object\n";
  } else {
    out << "Coverage: not computed (no rig, --no-coverage, or a mobile scan)\n";
  }
  return out.str();
}

BlockMeasurement measureBlock(const SceneObject& block, const SceneObject& board,
                              const std::vector<Point3>& points, double tolerance_m) {
  if (block.type != SceneObject::Type::kBox) {
    throw std::invalid_argument("measureBlock: " + block.label + " is not a box");
  }
  // The block's axes: its depth along the one nearest the normal of the board it stands on
  // (a box board's thinnest axis, a plane's normal), its width and length along the shorter and
  // the longer of the other two. (A block may stand off the board by more than it is wide.)
  Vector3 board_normal = board.normal;
  if (board.type == SceneObject::Type::kBox) {
    int board_thin = 0;
    for (int a = 1; a < 3; ++a) {
      if (board.size[a] < board.size[board_thin]) board_thin = a;
    }
    board_normal = board.rotation.col(board_thin);
  }
  const Vector3 normal_in_block = block.rotation.transpose() * board_normal;
  const Vector3 to_board = block.rotation.transpose() * (board.center - block.center);
  int thin = 0;
  for (int a = 1; a < 3; ++a) {
    if (std::abs(normal_in_block[a]) > std::abs(normal_in_block[thin])) thin = a;
  }
  int mid = (thin + 1) % 3, longest = (thin + 2) % 3;
  if (block.size[mid] > block.size[longest]) std::swap(mid, longest);
  std::vector<Vector3> on_block, on_board;
  for (const Point3& p : points) {
    const Vector3 q = block.rotation.transpose() * (p - block.center);
    const bool near_outline = std::abs(q[mid]) < 0.5 * block.size[mid] + 0.03 &&
                              std::abs(q[longest]) < 0.5 * block.size[longest] + 0.03;
    if (!near_outline) continue;
    // Each point to the nearer surface: the board beside the block's base lies within the
    // tolerance of the block too, and would lengthen it.
    const double to_block = surfaceDistance(block, p), to_board = surfaceDistance(board, p);
    if (to_block < tolerance_m && to_block <= to_board) {
      on_block.push_back(q);
    } else if (to_board < tolerance_m) {
      on_board.push_back(q);
    }
  }
  BlockMeasurement m;
  m.points = on_block.size();
  if (on_block.empty()) return m;
  // The face towards the camera: the one away from the board the block stands on. (Counting
  // points would not do: the board beside the block lies within the tolerance of its base.)
  const double side = to_board[thin] > 0 ? -1.0 : 1.0;
  std::vector<double> face, along_long, along_mid;
  for (const Vector3& q : on_block) {
    along_long.push_back(q[longest]);
    if (std::abs(q[thin] - side * 0.5 * block.size[thin]) < tolerance_m) {
      face.push_back(q[thin]);
      along_mid.push_back(q[mid]);
    }
  }
  const auto extent = [](const std::vector<double>& v) {
    if (v.empty()) return 0.0;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return *hi - *lo;
  };
  m.length_m = extent(along_long);
  m.width_m = extent(along_mid);
  if (!face.empty() && !on_board.empty()) {
    std::vector<double> board_thin;
    for (const Vector3& q : on_board) board_thin.push_back(q[thin]);
    std::nth_element(face.begin(), face.begin() + face.size() / 2, face.end());
    std::nth_element(board_thin.begin(), board_thin.begin() + board_thin.size() / 2,
                     board_thin.end());
    m.depth_m = std::abs(board_thin[board_thin.size() / 2] - face[face.size() / 2]);
    m.has_depth = true;
  }
  return m;
}

}  // namespace sim
}  // namespace scanner
