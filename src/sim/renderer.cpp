#include "scanner/sim/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <stdexcept>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/core/utility.hpp>

#include "scanner/core/geometry.h"
#include "scanner/sim/mesh_intersector.h"
#include "scanner/sim/target_texture.h"

namespace scanner {
namespace sim {
namespace {

constexpr double kPlanck = 6.62607015e-34;  // J s
constexpr double kLightSpeed = 2.99792458e8;  // m/s
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSqrt2Pi = 2.5066282746310002;
constexpr int kTile = 16;
// A sheet is looked for within this many sigmas of a surface point; exp(-18) is below 1e-7.
constexpr double kSheetReachSigmas = 6.0;
// Ambient attenuation is tabulated: exp() per pixel and channel would cost more than the ray.
constexpr double kLutStepM = 0.001;
constexpr double kLutRangeM = 60.0;
// The longest stretch of a camera ray inside a sheet that backscatter integrates over.
constexpr double kMaxSheetPathM = 1.0;

// 65536 quantiles of the standard normal distribution, at (i + 0.5) / 65536: a 16-bit uniform
// indexes one, so a 64-bit draw gives four normal deviates with exact quantiles out to 4.3 sigma.
const std::array<float, 65536>& normalQuantiles() {
  static const std::array<float, 65536> table = [] {
    std::array<float, 65536> t{};
    for (int i = 0; i < 65536; ++i) {
      const double p = (i + 0.5) / 65536.0;
      // Bisection on Phi(z) = p: slow but safe in the tails, and done once per process.
      double lo = -9.0, hi = 9.0;
      for (int k = 0; k < 40; ++k) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      t[i] = static_cast<float>(0.5 * (lo + hi));
    }
    return t;
  }();
  return table;
}

// splitmix64: a small, fast generator with good statistics, seeded per image row so that a frame
// is the same whatever the threading. Normal deviates come four to a draw.
struct Rng {
  explicit Rng(uint64_t seed) : state(seed), quantiles(normalQuantiles().data()) {}
  uint64_t state;
  const float* quantiles;
  uint64_t pending = 0;
  int left = 0;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  float gaussian() {
    if (left == 0) {
      pending = next();
      left = 4;
    }
    --left;
    const float z = quantiles[pending & 0xFFFF];
    pending >>= 16;
    return z;
  }
  // n deviates into z: the same ones as n calls of gaussian(), whole draws without its branch.
  void gaussians(float* z, int n) {
    int i = 0;
    for (; left > 0 && i < n; ++i) z[i] = gaussian();
    for (; i + 4 <= n; i += 4) {
      const uint64_t w = next();
      z[i] = quantiles[w & 0xFFFF];
      z[i + 1] = quantiles[(w >> 16) & 0xFFFF];
      z[i + 2] = quantiles[(w >> 32) & 0xFFFF];
      z[i + 3] = quantiles[w >> 48];
    }
    for (; i < n; ++i) z[i] = gaussian();
  }
};

// Frame-sized images handed out again once their users have let them go, so that a frame does
// not fault in tens of megabytes of fresh pages (glibc returns blocks this large to the kernel
// when they are freed). A buffer is free when the pool holds its only reference; the pool keeps
// at most kBuffers of them.
class MatPool {
 public:
  cv::Mat get(int rows, int cols, int type) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (cv::Mat& m : buffers_) {
      if (m.u && m.u->refcount == 1 && m.rows == rows && m.cols == cols && m.type() == type) {
        return m;
      }
    }
    cv::Mat m(rows, cols, type);
    if (buffers_.size() < kBuffers) {
      buffers_.push_back(m);
    } else {  // the pool is full: a free buffer of another size, if any, gives way
      for (cv::Mat& old : buffers_) {
        if (old.u && old.u->refcount == 1) {
          old = m;
          break;
        }
      }
    }
    return m;
  }

 private:
  static constexpr size_t kBuffers = 4;
  std::mutex mutex_;
  std::vector<cv::Mat> buffers_;
};

// An object of the scene moved into camera_optical for one frame.
struct Prim {
  SceneObject::Type type;
  int object;
  Point3 center;       // plane: unused
  Vector3 axis;        // plane normal, cylinder axis
  double offset = 0;   // plane d
  Eigen::Matrix3d camera_R_box = Eigen::Matrix3d::Identity();  // box; a target quad's x, y, z
  Vector3 half = Vector3::Zero();  // box half sizes
  double radius = 0;
  double half_length = 0;
  bool bounded = true;  // planes are not
  Point3 bound_center;
  double bound_radius = 0;
  const TargetTexture* texture = nullptr;  // target quads: the texture and which quad of it
  int quad = -1;
};

struct Hit {
  double t = kInf;
  Vector3 normal = Vector3::UnitZ();  // unit, facing the ray's origin
  int object = -1;
  // Once the nearest hit is known: the target quad whose printed face it is (its prim; -1 for
  // anything else) and the print there (white < 0: an untextured surface or a quad's back).
  int prim = -1;
  float white = -1.0f;
  int32_t cell = 0;
};

// Texture coordinates of a point (camera_optical) on a target quad's plane.
inline Eigen::Vector2d quadTextureCoordinates(const Prim& p, const Point3& point) {
  const Vector3 q = point - p.center;
  Eigen::Vector2d xy(q.dot(p.camera_R_box.col(0)), q.dot(p.camera_R_box.col(1)));
  const TargetQuad& quad = p.texture->quads()[p.quad];
  if (quad.projective) {
    const Eigen::Vector3d h = quad.texture_H_plane * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
    xy = h.head<2>() / h.z();
  }
  return xy;
}

// A laser's sheet and its light for one frame, in camera_optical.
struct FrameLaser {
  const SimLaser* laser;
  size_t rig_index;          // into RigConfig::lasers
  Vector3 normal, along;     // sheet normal and in-sheet direction across the fan
  double d;
  double tan_half_fan;
  double sigma;
  double beta;               // Lambert-Beer at its wavelength, 1/m (the mean of beta_rgb if mixed)
  Rgb beta_rgb;              // as each channel sees it (laserChannelAttenuation)
  bool mixed;
  Rgb electrons_scale;       // C_kc of the derivation in renderElectrons
  std::vector<double> albedo;  // reflectance of each scene object at its wavelength
  std::vector<double> albedo_black;  // and of a target's black print (others: as albedo)
};

// Inlined: it is the innermost call of the renderer, once per ray and candidate.
__attribute__((always_inline)) inline bool intersectPrim(const Prim& p, const Point3& o,
                                                         const Vector3& d, double t_max, Hit* hit) {
  constexpr double kEps = 1e-9;
  switch (p.type) {
    case SceneObject::Type::kPlane: {
      const double denom = p.axis.dot(d);
      if (std::abs(denom) < 1e-15) return false;
      const double t = -(p.axis.dot(o) + p.offset) / denom;
      if (t <= kEps || t >= t_max) return false;
      hit->t = t;
      hit->normal = denom < 0 ? p.axis : Vector3(-p.axis);
      return true;
    }
    case SceneObject::Type::kSphere: {
      const Vector3 oc = o - p.center;
      const double b = oc.dot(d);
      const double disc = b * b - (oc.squaredNorm() - p.radius * p.radius);
      if (disc < 0) return false;
      const double root = std::sqrt(disc);
      double t = -b - root;
      if (t <= kEps) t = -b + root;
      if (t <= kEps || t >= t_max) return false;
      hit->t = t;
      hit->normal = (o + t * d - p.center) / p.radius;
      if (hit->normal.dot(d) > 0) hit->normal = -hit->normal;
      return true;
    }
    case SceneObject::Type::kBox: {
      const Vector3 ol = p.camera_R_box.transpose() * (o - p.center);
      const Vector3 dl = p.camera_R_box.transpose() * d;
      double t_near = -kInf, t_far = kInf;
      int axis_near = -1, axis_far = -1;
      for (int i = 0; i < 3; ++i) {
        if (std::abs(dl[i]) < 1e-15) {
          if (std::abs(ol[i]) > p.half[i]) return false;
          continue;
        }
        double t0 = (-p.half[i] - ol[i]) / dl[i];
        double t1 = (p.half[i] - ol[i]) / dl[i];
        if (t0 > t1) std::swap(t0, t1);
        if (t0 > t_near) { t_near = t0; axis_near = i; }
        if (t1 < t_far) { t_far = t1; axis_far = i; }
        if (t_near > t_far) return false;
      }
      double t = t_near;
      int axis = axis_near;
      if (t <= kEps) { t = t_far; axis = axis_far; }
      if (t <= kEps || t >= t_max || axis < 0) return false;
      Vector3 nl = Vector3::Zero();
      nl[axis] = 1.0;
      hit->t = t;
      hit->normal = p.camera_R_box * nl;
      if (hit->normal.dot(d) > 0) hit->normal = -hit->normal;
      return true;
    }
    case SceneObject::Type::kCylinder: {
      const Vector3 w = o - p.center;
      const double wa = w.dot(p.axis), da = d.dot(p.axis);
      const Vector3 wp = w - wa * p.axis, dp = d - da * p.axis;
      double best = t_max;
      Vector3 normal = Vector3::Zero();
      const double a = dp.squaredNorm();
      if (a > 1e-18) {
        const double b = wp.dot(dp), c = wp.squaredNorm() - p.radius * p.radius;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double root = std::sqrt(disc);
          for (double t : {(-b - root) / a, (-b + root) / a}) {
            if (t > kEps && t < best && std::abs(wa + t * da) <= p.half_length) {
              best = t;
              normal = (wp + t * dp) / p.radius;
              break;
            }
          }
        }
      }
      if (std::abs(da) > 1e-15) {
        for (double cap : {-p.half_length, p.half_length}) {
          const double t = (cap - wa) / da;
          if (t > kEps && t < best && (wp + t * dp).squaredNorm() <= p.radius * p.radius) {
            best = t;
            normal = cap > 0 ? p.axis : Vector3(-p.axis);
          }
        }
      }
      if (best >= t_max) return false;
      hit->t = best;
      hit->normal = normal.dot(d) > 0 ? Vector3(-normal) : normal;
      return true;
    }
    case SceneObject::Type::kTarget: {
      const double denom = p.axis.dot(d);
      if (std::abs(denom) < 1e-15) return false;
      const double t = -(p.axis.dot(o) + p.offset) / denom;
      if (t <= kEps || t >= t_max) return false;
      const Eigen::Vector2d xy = quadTextureCoordinates(p, o + t * d);
      const TargetQuad& quad = p.texture->quads()[p.quad];
      if (!(xy.x() >= quad.lo.x() && xy.x() < quad.hi.x() && xy.y() >= quad.lo.y() &&
            xy.y() < quad.hi.y())) {
        return false;
      }
      hit->t = t;
      hit->normal = denom < 0 ? p.axis : Vector3(-p.axis);
      return true;
    }
    case SceneObject::Type::kMesh:
      return false;  // meshes are cast with Embree, see Impl::intersect
  }
  return false;
}

// Backscatter of a camera ray from a sheet at unit power and unit electrons_scale, before the
// optics: b/4 (in place of albedo G cos i) over the obliquity of the crossing, times the light
// lost on both paths. 0 when the ray does not cross the sheet inside the fan before t_max;
// *crossing_t is where it crosses (infinity if nowhere, or t_max and beyond). along and
// tan_half_fan are the sheet's (sheetAlong, and tan of half its fan).
double backscatterAt(const SimLaser& sl, const Vector3& along, double tan_half_fan, double beta,
                     double backscatter, const Point3& o, const Vector3& d, double t_max,
                     double* crossing_t) {
  *crossing_t = kInf;
  const Vector3& n = sl.laser.plane.normal;
  const double cos_g = n.dot(d);
  if (std::abs(cos_g) < 1e-12) return 0.0;
  const double ts = -(n.dot(o) + sl.laser.plane.d) / cos_g;
  if (ts <= 0 || ts >= t_max) return 0.0;
  const Vector3 v = o + ts * d - sl.origin_camera;
  const double ahead = v.dot(sl.central_direction);
  if (ahead <= 0 || std::abs(v.dot(along)) > ahead * tan_half_fan) return 0.0;
  *crossing_t = ts;
  const double r_p = v.norm();
  // Integrated through the sheet's thickness; along a ray nearly inside the sheet the path is
  // bounded by the fan's extent rather than infinite.
  const double obliquity = std::max(std::abs(cos_g), sl.sheet_sigma_m * kSqrt2Pi / kMaxSheetPathM);
  return 0.25 * backscatter / (r_p * obliquity) * std::exp(-beta * (r_p + ts));
}

// The direction in a sheet across its fan.
Vector3 sheetAlong(const SimLaser& sl) {
  return sl.laser.plane.normal.cross(sl.central_direction).normalized();
}

// e^x for x <= 0 in four lanes, to a relative 2e-7 (Cephes' expf polynomial); 0 below -87.
cv::v_float32x4 expNonPositive(cv::v_float32x4 x) {
  x = cv::v_max(x, cv::v_setall_f32(-87.0f));
  // x = n ln 2 + r, n the nearest whole number (truncation is towards zero, and fx <= 0).
  const cv::v_int32x4 n = cv::v_trunc(x * cv::v_setall_f32(1.44269504088896341f) -
                                      cv::v_setall_f32(0.5f));
  const cv::v_float32x4 nf = cv::v_cvt_f32(n);
  const cv::v_float32x4 r = (x - nf * cv::v_setall_f32(0.693359375f)) +
                            nf * cv::v_setall_f32(2.12194440e-4f);
  cv::v_float32x4 p = cv::v_setall_f32(1.9875691500e-4f);
  for (float c : {1.3981999507e-3f, 8.3334519073e-3f, 4.1665795894e-2f, 1.6666665459e-1f,
                  5.0000001201e-1f}) {
    p = p * r + cv::v_setall_f32(c);
  }
  p = p * r * r + r + cv::v_setall_f32(1.0f);
  // 2^n from its exponent bits (n >= -126 here).
  return p * cv::v_reinterpret_as_f32(cv::v_shl<23>(n + cv::v_setall_s32(127)));
}

// A frame's sheets as float arrays, one entry per sheet and padded with dark ones to a multiple
// of kSheetBlock: backscatterAt for all of them along one ray, several sheets at a time. For
// projectors of many sheets, whose backscatter is not tabulated per pixel.
struct SheetArrays {
  static constexpr size_t kSheetBlock = 4;  // trace's lanes
  size_t count = 0;  // padded
  std::vector<float> nx, ny, nz, d, sx, sy, sz, cx, cy, cz, ax, ay, az, tan_half_fan, beta,
      min_obliquity, scale;

  void add(const SimLaser& sl, const Vector3& along, double tan_half, double beta_per_m,
           double backscatter) {
    const Vector3& n = sl.laser.plane.normal;
    push(n, sl.laser.plane.d, sl.origin_camera, sl.central_direction, along, tan_half, beta_per_m,
         sl.sheet_sigma_m * kSqrt2Pi / kMaxSheetPathM, 0.25 * backscatter);
  }
  void pad() {
    while (count % kSheetBlock != 0) {  // never crossed: a sheet behind every ray, dark
      push(Vector3::UnitZ(), 0.0, Point3::Zero(), Vector3::UnitZ(), Vector3::UnitX(), 0.0, 0.0,
           1.0, 0.0);
    }
  }
  // Where the ray o + t d crosses each sheet and what it gathers there (backscatterAt, in float,
  // four sheets at a time): ts and value per sheet (count of each), value 0 where it does not
  // cross inside the fan before t_max.
  void trace(const float* o, const float* dir, float t_max, float* ts, float* value) const {
    using cv::v_float32x4;
    const v_float32x4 ox = cv::v_setall_f32(o[0]), oy = cv::v_setall_f32(o[1]),
                      oz = cv::v_setall_f32(o[2]), dx = cv::v_setall_f32(dir[0]),
                      dy = cv::v_setall_f32(dir[1]), dz = cv::v_setall_f32(dir[2]);
    const v_float32x4 zero = cv::v_setzero_f32(), tiny = cv::v_setall_f32(1e-12f),
                      far = cv::v_setall_f32(t_max);
    for (size_t k = 0; k < count; k += 4) {
      const v_float32x4 n_x = cv::v_load(&nx[k]), n_y = cv::v_load(&ny[k]),
                        n_z = cv::v_load(&nz[k]);
      const v_float32x4 cos_g = n_x * dx + n_y * dy + n_z * dz;
      const v_float32x4 t = zero - (n_x * ox + n_y * oy + n_z * oz + cv::v_load(&d[k])) / cos_g;
      const v_float32x4 vx = ox + t * dx - cv::v_load(&sx[k]),
                        vy = oy + t * dy - cv::v_load(&sy[k]),
                        vz = oz + t * dz - cv::v_load(&sz[k]);
      const v_float32x4 ahead =
          vx * cv::v_load(&cx[k]) + vy * cv::v_load(&cy[k]) + vz * cv::v_load(&cz[k]);
      const v_float32x4 across =
          cv::v_abs(vx * cv::v_load(&ax[k]) + vy * cv::v_load(&ay[k]) + vz * cv::v_load(&az[k]));
      const v_float32x4 r_p = cv::v_sqrt(vx * vx + vy * vy + vz * vz);
      const v_float32x4 abs_cos = cv::v_abs(cos_g);
      const v_float32x4 in = (abs_cos >= tiny) & (t > zero) & (t < far) & (ahead > zero) &
                             (across <= ahead * cv::v_load(&tan_half_fan[k]));
      const v_float32x4 gathered =
          cv::v_load(&scale[k]) / (r_p * cv::v_max(abs_cos, cv::v_load(&min_obliquity[k])));
      const v_float32x4 attenuation =
          expNonPositive(cv::v_select(in, zero - cv::v_load(&beta[k]) * (r_p + t), zero));
      cv::v_store(&value[k], cv::v_select(in, gathered * attenuation, zero));
      cv::v_store(&ts[k], t);
    }
  }

 private:
  void push(const Vector3& n, double plane_d, const Point3& origin, const Vector3& central,
            const Vector3& along, double tan_half, double beta_per_m, double obliquity_floor,
            double k) {
    for (auto [v, x] : {std::pair{&nx, n.x()}, {&ny, n.y()}, {&nz, n.z()}, {&d, plane_d},
                        {&sx, origin.x()}, {&sy, origin.y()}, {&sz, origin.z()},
                        {&cx, central.x()}, {&cy, central.y()}, {&cz, central.z()},
                        {&ax, along.x()}, {&ay, along.y()}, {&az, along.z()},
                        {&tan_half_fan, tan_half}, {&beta, beta_per_m},
                        {&min_obliquity, obliquity_floor}, {&scale, k}}) {
      v->push_back(static_cast<float>(x));
    }
    ++count;
  }
};

// The lasers' planes as float arrays, padded to whole blocks of four: where a surface point lies
// from each sheet, within its reach (six sigmas) or beyond it ahead or behind, four sheets at a
// time.
struct SheetPlanes {
  size_t count = 0;  // padded
  std::vector<float> nx, ny, nz, d, reach;

  void add(const Vector3& n, double plane_d, double reach_m) {
    nx.push_back(static_cast<float>(n.x()));
    ny.push_back(static_cast<float>(n.y()));
    nz.push_back(static_cast<float>(n.z()));
    d.push_back(static_cast<float>(plane_d));
    reach.push_back(static_cast<float>(reach_m));
    ++count;
  }
  void pad() {  // a NaN reach compares false: the padding is in no class
    while (count % 4 != 0) add(Vector3::Zero(), 0.0, std::numeric_limits<double>::quiet_NaN());
  }
  // Bit k of out[w] (near), out[words + w] (ahead) and out[2 words + w] (behind), w = k / 64.
  void classify(const Point3& p, size_t words, uint64_t* out) const {
    using cv::v_float32x4;
    const v_float32x4 px = cv::v_setall_f32(static_cast<float>(p.x())),
                      py = cv::v_setall_f32(static_cast<float>(p.y())),
                      pz = cv::v_setall_f32(static_cast<float>(p.z())), zero = cv::v_setzero_f32();
    for (size_t w = 0; w < words; ++w) {  // a word's bits gathered in registers, then stored
      uint64_t near = 0, ahead = 0, behind = 0;
      for (size_t k = 64 * w; k < std::min(count, 64 * (w + 1)); k += 4) {
        const v_float32x4 dist = cv::v_load(&nx[k]) * px + cv::v_load(&ny[k]) * py +
                                 cv::v_load(&nz[k]) * pz + cv::v_load(&d[k]);
        const v_float32x4 r = cv::v_load(&reach[k]);
        const size_t shift = k % 64;
        near |= static_cast<uint64_t>(cv::v_signmask(cv::v_abs(dist) < r)) << shift;
        ahead |= static_cast<uint64_t>(cv::v_signmask(dist >= r)) << shift;
        behind |= static_cast<uint64_t>(cv::v_signmask(dist <= zero - r)) << shift;
      }
      out[w] = near;
      out[words + w] = ahead;
      out[2 * words + w] = behind;
    }
  }
};

// Whether a plane n . X + offset = 0 can be met by a ray of the cone (apex near origin_center):
// some direction within half_angle of axis must point towards it.
bool planeMeetsCone(const Vector3& n, double offset, const Point3& origin_center,
                    const Vector3& axis, double half_angle) {
  const double side = n.dot(origin_center) + offset;
  const Vector3 towards = side > 0 ? Vector3(-n) : n;
  const double angle = std::acos(std::clamp(axis.dot(towards), -1.0, 1.0));
  return angle < 0.5 * kPi + half_angle;
}

// Conservative test whether a bounding sphere can meet any ray of a cone of rays whose origins
// lie within origin_radius of origin_center.
bool sphereMeetsCone(const Point3& c, double r, const Point3& origin_center, double origin_radius,
                     const Vector3& axis, double half_angle) {
  const Vector3 v = c - origin_center;
  const double dist = v.norm();
  const double reach = r + origin_radius;
  if (dist <= reach) return true;
  const double angle = std::acos(std::clamp(v.dot(axis) / dist, -1.0, 1.0));
  return angle <= half_angle + std::asin(reach / dist);
}

// Unpolarised Fresnel transmittance of an interface for the incidence cosine cos_i.
double fresnelTransmittance(double cos_i, double n1, double n2) {
  const double sin_t = n1 / n2 * std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i));
  if (sin_t >= 1.0) return 0.0;
  const double cos_t = std::sqrt(1.0 - sin_t * sin_t);
  const double rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  const double rp = (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i);
  return 1.0 - 0.5 * (rs * rs + rp * rp);
}

}  // namespace

std::string encodingName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kBgr8: return "bgr8";
    case PixelFormat::kMono8: return "mono8";
    case PixelFormat::kBayerRggb8: return "bayer_rggb8";
    case PixelFormat::kBgr16: return "bgr16";
    case PixelFormat::kMono16: return "mono16";
    case PixelFormat::kBayerRggb16: return "bayer_rggb16";
  }
  return "";
}

PixelFormat pixelFormatFromName(const std::string& name) {
  for (PixelFormat f : {PixelFormat::kBgr8, PixelFormat::kMono8, PixelFormat::kBayerRggb8,
                        PixelFormat::kBgr16, PixelFormat::kMono16, PixelFormat::kBayerRggb16}) {
    if (encodingName(f) == name) return f;
  }
  throw std::invalid_argument("unsupported image encoding '" + name +
                              "'; use one of bgr8, mono8, bayer_rggb8, bgr16, mono16, "
                              "bayer_rggb16");
}

struct Renderer::Impl {
  Scene scene;
  RigConfig rig;
  CameraModel camera;
  int width, height;
  // Per pixel, in camera_optical: where its ray leaves the port and where it goes (water side),
  // and the radiometric factor of the optics on its way (Fresnel at both port surfaces, the
  // n^2 law of radiance across them, and cos^4 falloff). Stored by tile (cell()), as are the
  // other per-pixel tables, so that a tile reads them from contiguous memory.
  std::vector<float> ray_origin, ray_direction, optics;
  double optics_centre = 1.0;
  struct Tile {
    int u0, v0, u1, v1;
    Point3 origin_center;
    double origin_radius;
    Vector3 axis;
    double half_angle;
  };
  std::vector<Tile> tiles;
  int tiles_x;
  size_t cells;  // entries of a per-pixel table: whole tiles, the image's edge tiles padded

  // Where pixel (u, v) is in a per-pixel table: tile by tile, each tile row-major.
  size_t cell(int u, int v) const {
    const size_t uu = static_cast<unsigned>(u), vv = static_cast<unsigned>(v);  // shifts, not divisions
    return ((vv / kTile * tiles_x + uu / kTile) * kTile + vv % kTile) * kTile + uu % kTile;
  }
  std::unique_ptr<MeshIntersector> meshes;
  std::vector<int> mesh_objects;  // scene object index of each mesh
  std::vector<std::pair<Point3, double>> mesh_bounds;  // in scanner_base
  std::vector<float> ambient_lut;  // exp(-beta_c x) at x = i * kLutStepM, 3 channels a row
  // Backscatter is fixed in camera_optical (rays and sheets both are), so for a few lasers it is
  // tabulated per pixel: where each pixel's ray crosses each sheet and what it gathers there.
  // Many-sheet projectors compute it per ray instead, to keep memory in bounds.
  static constexpr size_t kMaxTabulatedLasers = 8;
  std::vector<std::vector<float>> backscatter_t, backscatter_value;
  std::vector<double> laser_beta;  // per rig laser
  mutable MatPool electrons_pool, image_pool;  // renderElectrons' and applySensor's outputs

  Impl(Scene s, RigConfig r)
      : scene(std::move(s)),
        rig(std::move(r)),
        camera(rig.camera, [&] {
          auto port = rig.port;
          if (port) port->n_water = scene.medium.refractive_index;
          return port;
        }()),
        width(rig.camera.width),
        height(rig.camera.height),
        tiles_x((width + kTile - 1) / kTile),
        cells(static_cast<size_t>(tiles_x) * ((height + kTile - 1) / kTile) * kTile * kTile) {
    precomputeRays();
    precomputeTiles();
    std::vector<const Mesh*> mesh_list;
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const SceneObject& o = scene.objects[i];
      if (o.type != SceneObject::Type::kMesh) continue;
      if (!o.mesh || o.mesh->triangles.empty()) continue;
      mesh_list.push_back(o.mesh.get());
      mesh_objects.push_back(static_cast<int>(i));
      Eigen::Vector3f lo = o.mesh->vertices.front(), hi = lo;
      for (const auto& v : o.mesh->vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      mesh_bounds.emplace_back(0.5 * (lo + hi).cast<double>(), 0.5 * (hi - lo).cast<double>().norm());
    }
    if (!mesh_list.empty()) meshes = std::make_unique<MeshIntersector>(mesh_list);
    for (const SimLaser& l : rig.lasers) {
      laser_beta.push_back(laserChannelAttenuation(l, scene.medium).dot(l.channel_response) /
                           l.channel_response.sum());
    }
    if (scene.medium.backscatter > 0 && rig.lasers.size() <= kMaxTabulatedLasers) {
      precomputeBackscatter();
    }
    const int lut_size = static_cast<int>(kLutRangeM / kLutStepM) + 2;
    ambient_lut.resize(3 * static_cast<size_t>(lut_size));
    for (int i = 0; i < lut_size; ++i) {
      for (int c = 0; c < 3; ++c) {
        ambient_lut[3 * i + c] =
            static_cast<float>(std::exp(-scene.medium.attenuation_per_m[c] * i * kLutStepM));
      }
    }
  }

  void precomputeRays() {
    ray_origin.resize(3 * cells);
    ray_direction.resize(3 * cells);
    optics.resize(cells);
    const auto& port = camera.port();
    cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
      for (int v = rows.start; v < rows.end; ++v) {
        for (int u = 0; u < width; ++u) {
          const size_t i = cell(u, v);
          const Ray ray = camera.pixelToRay(Pixel(u, v));
          const Eigen::Vector2d m = camera.undistortPixel(Pixel(u, v));
          const Vector3 air = Vector3(m.x(), m.y(), 1.0).normalized();
          double factor = std::pow(air.z(), 4);
          if (port) {
            const double cos_air = port->normal.dot(air);
            const double sin_port = port->n_air / port->n_port * std::sqrt(1 - cos_air * cos_air);
            const double cos_port = std::sqrt(1 - sin_port * sin_port);
            factor *= fresnelTransmittance(cos_air, port->n_air, port->n_port) *
                      fresnelTransmittance(cos_port, port->n_port, port->n_water) *
                      std::pow(port->n_air / port->n_water, 2);
          }
          for (int k = 0; k < 3; ++k) {
            ray_origin[3 * i + k] = static_cast<float>(ray.origin[k]);
            ray_direction[3 * i + k] = static_cast<float>(ray.direction[k]);
          }
          optics[i] = static_cast<float>(factor);
        }
      }
    });
    optics_centre = optics[cell(width / 2, height / 2)];
  }

  void precomputeBackscatter() {
    backscatter_t.assign(rig.lasers.size(), std::vector<float>(cells));
    backscatter_value.assign(rig.lasers.size(), std::vector<float>(cells));
    std::vector<Vector3> along;
    std::vector<double> tan_half_fan;
    for (const SimLaser& l : rig.lasers) {
      along.push_back(sheetAlong(l));
      tan_half_fan.push_back(std::tan(0.5 * l.fan_angle_rad));
    }
    cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
      for (int v = rows.start; v < rows.end; ++v) {
        for (int u = 0; u < width; ++u) {
          const size_t i = cell(u, v);
          for (size_t k = 0; k < rig.lasers.size(); ++k) {
            double ts;
            backscatter_value[k][i] = static_cast<float>(backscatterAt(
                rig.lasers[k], along[k], tan_half_fan[k], laser_beta[k],
                scene.medium.backscatter, origin(u, v), direction(u, v), kInf, &ts));
            backscatter_t[k][i] = static_cast<float>(ts);
          }
        }
      }
    });
  }

  void precomputeTiles() {
    const int tiles_y = (height + kTile - 1) / kTile;
    for (int ty = 0; ty < tiles_y; ++ty) {
      for (int tx = 0; tx < tiles_x; ++tx) {
        Tile t;
        t.u0 = tx * kTile;
        t.v0 = ty * kTile;
        t.u1 = std::min(width, t.u0 + kTile);
        t.v1 = std::min(height, t.v0 + kTile);
        Vector3 axis = Vector3::Zero();
        Point3 centre = Point3::Zero();
        int count = 0;
        for (int v = t.v0; v < t.v1; ++v) {
          for (int u = t.u0; u < t.u1; ++u) {
            axis += direction(u, v);
            centre += origin(u, v);
            ++count;
          }
        }
        t.axis = axis.normalized();
        t.origin_center = centre / count;
        t.half_angle = 0.0;
        t.origin_radius = 0.0;
        for (int v = t.v0; v < t.v1; ++v) {
          for (int u = t.u0; u < t.u1; ++u) {
            t.half_angle = std::max(
                t.half_angle, std::acos(std::clamp(t.axis.dot(direction(u, v)), -1.0, 1.0)));
            t.origin_radius = std::max(t.origin_radius, (origin(u, v) - t.origin_center).norm());
          }
        }
        // Float storage of the rays and the bilinear sub-pixel rays stay within this margin.
        t.half_angle += 1e-3;
        t.origin_radius += 1e-4;
        tiles.push_back(t);
      }
    }
  }

  Vector3 direction(int u, int v) const {
    const float* p = &ray_direction[3 * cell(u, v)];
    return Vector3(p[0], p[1], p[2]);
  }
  Point3 origin(int u, int v) const {
    const float* p = &ray_origin[3 * cell(u, v)];
    return Point3(p[0], p[1], p[2]);
  }

  // The ray at a sub-pixel position, bilinear between the cached rays of the four pixels around
  // it: the ray field is smooth at this scale, so this is exact to far below a micro-radian.
  void subpixelRay(double u, double v, Point3* o, Vector3* d) const {
    const double uc = std::clamp(u, 0.0, width - 1.0), vc = std::clamp(v, 0.0, height - 1.0);
    const int u0 = std::min(static_cast<int>(uc), width - 2), v0 = std::min(static_cast<int>(vc), height - 2);
    // Beyond the border the field is extrapolated linearly from the outermost pixels.
    const double fu = u - u0, fv = v - v0;
    *o = (1 - fv) * ((1 - fu) * origin(u0, v0) + fu * origin(u0 + 1, v0)) +
         fv * ((1 - fu) * origin(u0, v0 + 1) + fu * origin(u0 + 1, v0 + 1));
    *d = ((1 - fv) * ((1 - fu) * direction(u0, v0) + fu * direction(u0 + 1, v0)) +
          fv * ((1 - fu) * direction(u0, v0 + 1) + fu * direction(u0 + 1, v0 + 1)))
             .normalized();
  }

  struct Frame {
    std::vector<Prim> prims;
    std::vector<int> mesh_prims;
    Rigid3 base_T_camera;  // the camera in the scene's frame (scanner_base for a static scan)
    std::vector<FrameLaser> lasers;
    double ambient_scale;  // electrons of a white surface under ambient 1.0, before optics
    // The lasers' sheets as float arrays (entry k is lasers[k]'s), when their backscatter is
    // neither tabulated nor asked of the reference (FrameSpec::reference_backscatter); and their
    // planes, for which sheets each pixel's surface lies near.
    SheetArrays sheets;
    SheetPlanes planes;
    // What may block a shadow ray (occluded()): the unbounded planes, and the bounding spheres
    // of the other prims (meshes' too) as arrays, padded to whole vectors with spheres no
    // segment reaches.
    std::vector<int> unbounded, bounded;  // into prims; bounded: -1 in the padding
    std::vector<double> bound_x, bound_y, bound_z, bound_r2;
  };

  Frame prepare(const FrameSpec& spec) const {
    Frame f;
    for (const auto& moved : spec.target_poses) {
      if (moved.first < 0 || moved.first >= static_cast<int>(scene.objects.size()) ||
          scene.objects[moved.first].type != SceneObject::Type::kTarget) {
        throw std::invalid_argument("Renderer: FrameSpec::target_poses names object " +
                                    std::to_string(moved.first) +
                                    ", which is not a target of the scene");
      }
    }
    // The camera in the scene's frame (base_T_camera names it: for a static scan the scene is
    // in scanner_base); a presented target's pose is relative to the scanner's base.
    const Rigid3 scanner_base_T_camera = rotationAboutZ(spec.joint_angle_rad) * rig.rotor_T_camera;
    f.base_T_camera = spec.scene_T_base * scanner_base_T_camera;
    const Rigid3 camera_T_base = f.base_T_camera.inverse();
    const Rigid3 camera_T_scanner_base = scanner_base_T_camera.inverse();
    const Eigen::Matrix3d& r = camera_T_base.linear();
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const SceneObject& o = scene.objects[i];
      if (o.type == SceneObject::Type::kTarget) {
        // Where the frame puts the target, relative to where the scene file does.
        Rigid3 camera_T_file_base = camera_T_base;
        for (const auto& [index, base_T_target] : spec.target_poses) {
          if (index == static_cast<int>(i)) {
            camera_T_file_base =
                camera_T_scanner_base * base_T_target * o.texture->baseTTarget().inverse();
          }
        }
        // One finite plane per printed quad.
        const std::vector<TargetQuad>& quads = o.texture->quads();
        for (size_t q = 0; q < quads.size(); ++q) {
          Prim p;
          p.type = o.type;
          p.object = static_cast<int>(i);
          const Rigid3 camera_T_quad = camera_T_file_base * quads[q].base_T_quad;
          p.center = camera_T_quad.translation();
          p.camera_R_box = camera_T_quad.linear();
          p.axis = p.camera_R_box.col(2);
          p.offset = -p.axis.dot(p.center);
          p.bound_center = camera_T_file_base * quads[q].bound_center;
          p.bound_radius = quads[q].bound_radius;
          p.texture = o.texture.get();
          p.quad = static_cast<int>(q);
          f.prims.push_back(p);
        }
        continue;
      }
      Prim p;
      p.type = o.type;
      p.object = static_cast<int>(i);
      p.center = camera_T_base * o.center;
      p.axis = r * o.normal;
      p.bound_center = p.center;
      switch (o.type) {
        case SceneObject::Type::kPlane:
          p.offset = -p.axis.dot(p.center);
          p.bounded = false;
          break;
        case SceneObject::Type::kSphere:
          p.radius = o.radius;
          p.bound_radius = o.radius;
          break;
        case SceneObject::Type::kBox:
          p.camera_R_box = r * o.rotation;
          p.half = 0.5 * o.size;
          p.bound_radius = p.half.norm();
          break;
        case SceneObject::Type::kCylinder:
          p.radius = o.radius;
          p.half_length = 0.5 * o.length;
          p.bound_radius = std::hypot(p.radius, p.half_length);
          break;
        case SceneObject::Type::kMesh: {
          const auto it = std::find(mesh_objects.begin(), mesh_objects.end(), p.object);
          if (it == mesh_objects.end()) continue;
          const auto& bound = mesh_bounds[it - mesh_objects.begin()];
          p.bound_center = camera_T_base * bound.first;
          p.bound_radius = bound.second;
          f.mesh_prims.push_back(static_cast<int>(f.prims.size()));
          break;
        }
        case SceneObject::Type::kTarget:
          break;  // above
      }
      f.prims.push_back(p);
    }

    const SensorConfig& s = rig.sensor;
    const double exposure_s = (spec.exposure_us > 0 ? spec.exposure_us : s.exposure_us) * 1e-6;
    // Ambient 1.0 brings a white surface beside the camera to full well in 100 us.
    f.ambient_scale = s.full_well_e * exposure_s / 100e-6;
    const double pixel_area = s.pixel_pitch_m * s.pixel_pitch_m;
    for (size_t k = 0; k < spec.lasers_on.size(); ++k) {
      const auto it = std::find_if(rig.lasers.begin(), rig.lasers.end(), [&](const SimLaser& l) {
        return l.laser.id == spec.lasers_on[k];
      });
      if (it == rig.lasers.end()) {
        throw std::invalid_argument("Renderer: no laser with id " +
                                    std::to_string(spec.lasers_on[k]) + " in the rig");
      }
      const double fraction = spec.power_percent.empty() ? 1.0 : spec.power_percent[k] / 100.0;
      if (fraction <= 0.0) continue;
      FrameLaser fl;
      fl.laser = &*it;
      fl.rig_index = static_cast<size_t>(it - rig.lasers.begin());
      fl.normal = it->laser.plane.normal;
      fl.d = it->laser.plane.d;
      fl.along = sheetAlong(*it);
      fl.tan_half_fan = std::tan(0.5 * it->fan_angle_rad);
      fl.sigma = it->sheet_sigma_m;
      const Rgb& resp = it->channel_response;
      fl.beta = laser_beta[fl.rig_index];
      fl.beta_rgb = laserChannelAttenuation(*it, scene.medium);
      fl.mixed = it->mixed;
      // Photo-electrons in channel c from radiance L: L pi/(4 N^2) A t QE_c lambda/(h c); the
      // sheet's irradiance at range r is P / (r fan) G(s)/(sigma sqrt(2 pi)) and a Lambertian
      // surface returns L = albedo/pi E cos(i). C_kc gathers what does not vary per point.
      const double photon_energy = kPlanck * kLightSpeed / (it->laser.wavelength_nm * 1e-9);
      const double c = it->power_w * fraction * pixel_area * exposure_s /
                       (photon_energy * 4.0 * s.f_number * s.f_number * it->fan_angle_rad);
      fl.electrons_scale = c * resp;
      for (const SceneObject& o : scene.objects) {
        fl.albedo.push_back(o.albedo.dot(resp) / resp.sum());
        fl.albedo_black.push_back(o.texture ? o.texture->black().dot(resp) / resp.sum()
                                            : fl.albedo.back());
      }
      f.lasers.push_back(std::move(fl));
    }
    for (const FrameLaser& fl : f.lasers) {
      f.planes.add(fl.normal, fl.d, kSheetReachSigmas * fl.sigma);
    }
    f.planes.pad();
    if (scene.medium.backscatter > 0 && backscatter_value.empty() && !spec.reference_backscatter) {
      for (const FrameLaser& fl : f.lasers) {
        f.sheets.add(*fl.laser, fl.along, fl.tan_half_fan, fl.beta, scene.medium.backscatter);
      }
      f.sheets.pad();
    }
    for (size_t i = 0; i < f.prims.size(); ++i) {
      const Prim& p = f.prims[i];
      if (!p.bounded) {
        f.unbounded.push_back(static_cast<int>(i));
        continue;
      }
      f.bounded.push_back(static_cast<int>(i));
      f.bound_x.push_back(p.bound_center.x());
      f.bound_y.push_back(p.bound_center.y());
      f.bound_z.push_back(p.bound_center.z());
      f.bound_r2.push_back(p.bound_radius * p.bound_radius);
    }
    while (f.bounded.size() % cv::v_float64x2::nlanes != 0) {
      f.bounded.push_back(-1);
      f.bound_x.push_back(0.0);
      f.bound_y.push_back(0.0);
      f.bound_z.push_back(0.0);
      f.bound_r2.push_back(-1.0);  // no squared distance is below it
    }
    return f;
  }

  bool intersect(const Frame& f, const std::vector<int>& candidates, bool with_meshes,
                 const Point3& o, const Vector3& d, double t_max, Hit* hit) const {
    bool found = false;
    Hit h;
    for (int i : candidates) {
      const Prim& p = f.prims[i];
      if (p.type == SceneObject::Type::kMesh) continue;
      if (intersectPrim(p, o, d, hit->t < t_max ? hit->t : t_max, &h)) {
        hit->t = h.t;
        hit->normal = h.normal;
        hit->object = p.object;
        // The printed face looks out along the quad's +z (its axis).
        hit->prim = p.type == SceneObject::Type::kTarget && p.axis.dot(d) < 0 ? i : -1;
        found = true;
      }
    }
    if (with_meshes && meshes) {
      const Ray base_ray{f.base_T_camera * o, f.base_T_camera.linear() * d};
      int mesh_index = -1;
      const auto mh = meshes->intersect(base_ray, 1e-9, hit->t < t_max ? hit->t : t_max, &mesh_index);
      if (mh) {
        hit->t = mh->t;
        hit->normal = f.base_T_camera.linear().transpose() * mh->normal;
        hit->object = mesh_objects[mesh_index];
        hit->prim = -1;
        found = true;
      }
    }
    if (found && hit->prim >= 0) {
      const Prim& p = f.prims[hit->prim];
      const Eigen::Vector2d xy = quadTextureCoordinates(p, o + hit->t * d);
      const TexturePoint print = p.texture->at(p.quad, xy.x(), xy.y());
      hit->white = print.white;
      hit->cell = print.cell;
    } else if (found) {
      hit->white = -1.0f;
    }
    return found;
  }

  // The first surface along a camera_optical ray in the prepared frame.
  std::optional<SurfaceHit> surfaceHit(const Frame& f, const Ray& ray) const {
    std::vector<int> all(f.prims.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    Hit hit;
    if (!intersect(f, all, !f.mesh_prims.empty(), ray.origin, ray.direction, kInf, &hit)) {
      return std::nullopt;
    }
    return SurfaceHit{hit.t, hit.normal, hit.object};
  }

  // Distance along a camera_optical ray to the first surface of the prepared frame.
  std::optional<double> firstHit(const Frame& f, const Ray& ray) const {
    const std::optional<SurfaceHit> hit = surfaceHit(f, ray);
    return hit ? std::optional<double>(hit->t) : std::nullopt;
  }

  // True when something blocks the segment from p to q.
  bool occluded(const Frame& f, const Point3& p, const Point3& q) const {
    const Vector3 seg = q - p;
    const double len = seg.norm();
    const Vector3 d = seg / len;
    Hit h;
    for (const int i : f.unbounded) {
      if (intersectPrim(f.prims[i], p, d, len, &h)) return true;
    }
    // Objects whose bounding sphere the segment passes through, two spheres at a time.
    using cv::v_float64x2;
    constexpr int kLanes = v_float64x2::nlanes;
    const v_float64x2 px = cv::v_setall_f64(p.x()), py = cv::v_setall_f64(p.y()),
                      pz = cv::v_setall_f64(p.z()), dx = cv::v_setall_f64(d.x()),
                      dy = cv::v_setall_f64(d.y()), dz = cv::v_setall_f64(d.z()),
                      zero = cv::v_setzero_f64(), far = cv::v_setall_f64(len);
    bool near_mesh = false;
    for (size_t k = 0; k < f.bounded.size(); k += kLanes) {
      const v_float64x2 cx = cv::v_load(&f.bound_x[k]) - px, cy = cv::v_load(&f.bound_y[k]) - py,
                        cz = cv::v_load(&f.bound_z[k]) - pz;
      const v_float64x2 along = cv::v_min(cv::v_max(cx * dx + cy * dy + cz * dz, zero), far);
      const v_float64x2 ex = along * dx - cx, ey = along * dy - cy, ez = along * dz - cz;
      const v_float64x2 within = ex * ex + ey * ey + ez * ez <= cv::v_load(&f.bound_r2[k]);
      if (!cv::v_check_any(within)) continue;
      double mask[kLanes];
      cv::v_store(mask, cv::v_reinterpret_as_f64(within));
      for (int j = 0; j < kLanes; ++j) {
        if (mask[j] == 0.0) continue;  // all bits clear; a set lane is a NaN's bits
        const Prim& prim = f.prims[f.bounded[k + j]];
        if (prim.type == SceneObject::Type::kMesh) {
          near_mesh = true;
        } else if (intersectPrim(prim, p, d, len, &h)) {
          return true;
        }
      }
    }
    if (near_mesh && meshes) {
      const Ray base_ray{f.base_T_camera * p, f.base_T_camera.linear() * d};
      if (meshes->occluded(base_ray, 0.0, len)) return true;
    }
    return false;
  }

  // Ambient light of the surface a ray meets (zero when it meets none).
  Rgb ambientElectrons(const Frame& f, const Hit& hit, double optic) const {
    if (hit.object < 0) return Rgb::Zero();
    const double x = std::min(hit.t, kLutRangeM) * (1.0 / kLutStepM);
    const int i = static_cast<int>(x);
    const float frac = static_cast<float>(x - i);
    const float* lut = &ambient_lut[3 * static_cast<size_t>(i)];
    const SceneObject& object = scene.objects[hit.object];
    const Rgb albedo = hit.white < 0 ? object.albedo
                                     : Rgb(object.texture->black() +
                                           hit.white * (object.albedo - object.texture->black()));
    const double scale = f.ambient_scale * optic / optics_centre;
    Rgb e;
    for (int c = 0; c < 3; ++c) {
      e[c] = scene.ambient[c] * albedo[c] * (lut[c] + frac * (lut[3 + c] - lut[c])) * scale;
    }
    return e;
  }

  // Laser light scattered back to a pixel's ray by each sheet of the frame: where the pixel's
  // centre ray crosses it and what it gathers there, tabulated for a few lasers and computed
  // otherwise (crossings at or beyond t_max, which no ray of the pixel reaches, are left out).
  // Sub-pixel rays share their pixel's values: they vary far less than across a pixel.
  struct Scratch;  // renderTile's, below
  struct Crossing {
    double t;      // along the ray
    double value;  // backscatterAt's
    size_t laser;  // into Frame::lasers
  };
  void pixelBackscatter(const Frame& f, int u, int v, double t_max,
                        Scratch& scratch) const {
    std::vector<Crossing>* crossings = &scratch.crossings;
    crossings->clear();
    const double backscatter = scene.medium.backscatter;
    if (backscatter <= 0.0) return;
    const size_t pixel = cell(u, v);
    if (f.sheets.count > 0) {
      traceSheets(f, pixel, t_max, scratch);
      for (size_t k = 0; k < f.lasers.size(); ++k) {
        if (scratch.sheet_value[k] > 0) {
          crossings->push_back({scratch.sheet_ts[k], scratch.sheet_value[k], k});
        }
      }
      return;
    }
    for (size_t k = 0; k < f.lasers.size(); ++k) {
      const FrameLaser& fl = f.lasers[k];
      double ts, value;
      if (!backscatter_value.empty()) {
        ts = backscatter_t[fl.rig_index][pixel];
        value = backscatter_value[fl.rig_index][pixel];
      } else {
        value = backscatterAt(*fl.laser, fl.along, fl.tan_half_fan, fl.beta, backscatter,
                              origin(u, v), direction(u, v), t_max, &ts);
      }
      if (value > 0 && ts < t_max) crossings->push_back({ts, value, k});
    }
  }

  // The frame's sheets along the pixel's centre ray (SheetArrays::trace, into the scratch).
  void traceSheets(const Frame& f, size_t pixel, double t_max, Scratch& scratch) const {
    scratch.sheet_ts.resize(f.sheets.count);
    scratch.sheet_value.resize(f.sheets.count);
    f.sheets.trace(&ray_origin[3 * pixel], &ray_direction[3 * pixel],
                   static_cast<float>(std::min(t_max, 1e30)), scratch.sheet_ts.data(),
                   scratch.sheet_value.data());
  }

  // What the pixel's centre ray gathers from every sheet in front of its surface: the sum of
  // backscatterElectrons over pixelBackscatter's crossings, without listing them where the
  // sheets are traced as arrays.
  Rgb centreBackscatter(const Frame& f, int u, int v, const Hit& hit, double optic,
                        Scratch& scratch) const {
    if (scene.medium.backscatter <= 0.0) return Rgb::Zero();
    const size_t pixel = cell(u, v);
    if (!backscatter_value.empty()) return tabulatedBackscatter(f, pixel, hit.t, optic);
    if (f.sheets.count == 0) {
      pixelBackscatter(f, u, v, hit.t, scratch);
      return backscatterElectrons(f, scratch.crossings, hit, optic);
    }
    traceSheets(f, pixel, hit.t, scratch);
    Rgb e = Rgb::Zero();
    for (size_t k = 0; k < f.lasers.size(); ++k) {
      e += static_cast<double>(scratch.sheet_value[k]) * f.lasers[k].electrons_scale;
    }
    return e * optic;
  }

  // centreBackscatter from the tables, for the pixel at `cell` whose surface lies at t.
  Rgb tabulatedBackscatter(const Frame& f, size_t cell, double t, double optic) const {
    Rgb e = Rgb::Zero();
    for (const FrameLaser& fl : f.lasers) {
      const float value = backscatter_value[fl.rig_index][cell];
      if (value > 0 && backscatter_t[fl.rig_index][cell] < t) e += value * optic * fl.electrons_scale;
    }
    return e;
  }

  // The backscatter a ray gathers from the pixel's crossings in front of its surface.
  Rgb backscatterElectrons(const Frame& f, const std::vector<Crossing>& crossings,
                           const Hit& hit, double optic) const {
    Rgb e = Rgb::Zero();
    for (const Crossing& c : crossings) {
      if (c.t < hit.t) e += c.value * optic * f.lasers[c.laser].electrons_scale;
    }
    return e;
  }

  // Laser light reflected by the surface a ray meets: the sheet's Gaussian profile at the
  // surface point, inside the fan, facing the projector and not in shadow; of the frame's lasers
  // those listed (the ones that may light the pixel, renderTile's pass 1).
  Rgb surfaceLaserElectrons(const Frame& f, const std::vector<int>& lasers, const Point3& o,
                            const Vector3& d, const Hit& hit, double optic) const {
    Rgb e = Rgb::Zero();
    if (hit.object < 0) return e;
    const Point3 p = o + hit.t * d;
    for (const int index : lasers) {
      const FrameLaser& fl = f.lasers[static_cast<size_t>(index)];
      const SimLaser& sl = *fl.laser;
      const double s = fl.normal.dot(p) + fl.d;
      if (std::abs(s) >= kSheetReachSigmas * fl.sigma) continue;
      const Vector3 v = p - sl.origin_camera;
      const double ahead = v.dot(sl.central_direction);
      const double r_p = v.norm();
      const double cos_i = -hit.normal.dot(v) / r_p;
      if (ahead <= 0 || std::abs(v.dot(fl.along)) > ahead * fl.tan_half_fan || cos_i <= 0 ||
          occluded(f, p + 1e-6 * hit.normal, sl.origin_camera)) {
        continue;
      }
      const double g = std::exp(-0.5 * s * s / (fl.sigma * fl.sigma)) / (fl.sigma * kSqrt2Pi);
      const double albedo =
          hit.white < 0 ? fl.albedo[hit.object]
                        : fl.albedo_black[hit.object] +
                              hit.white * (fl.albedo[hit.object] - fl.albedo_black[hit.object]);
      const double path = r_p + hit.t;
      const double k = albedo * cos_i * g / r_p * optic;
      if (fl.mixed) {
        e += k * fl.electrons_scale.cwiseProduct((-path * fl.beta_rgb).array().exp().matrix());
      } else {
        e += k * std::exp(-fl.beta * path) * fl.electrons_scale;
      }
    }
    return e;
  }

  // Scratch space of renderTile, one per worker's range of tiles so that tiles do not allocate.
  // (Not thread_local: from a shared library GCC recomputes such an address inside loops.)
  struct Scratch {
    std::vector<int> candidates;
    std::array<Hit, kTile * kTile> hits;
    // The tile's centre rays as arrays and the nearest plane each meets (nearestPlanes), and
    // the surface points they see (sheetsMayLight); padded to whole vectors.
    std::array<double, kTile * kTile + 4> ox, oy, oz, dx, dy, dz, near_t, near_denom, nearest;
    std::array<float, kTile * kTile + 4> px, py, pz;
    // Where each pixel's surface point lies from each sheet: near it, ahead or behind (a bit per
    // sheet in each), and the sheets that may light the pixel being shaded.
    std::vector<uint64_t> sheet_bits;
    std::vector<int> lit, all_sheets;
    // What each pixel centre of the tile and a 1-pixel apron around it sees (textureKey), in
    // tiles with a target.
    std::vector<int64_t> keys;
    std::vector<Crossing> crossings;  // of the pixel being shaded (pixelBackscatter)
    std::vector<float> sheet_ts, sheet_value;  // and along its centre ray (traceSheets)
    std::vector<std::pair<Point3, Vector3>> rays;  // its sub-pixel rays
    std::vector<Hit> ray_hits;                      // and what they meet
  };

  // Whether two rays of a pixel or its neighbours meet one smooth surface: one object, facing
  // the same way within a degree (not two faces of a box).
  static bool sameSurface(const Hit& a, const Hit& b) {
    return a.object == b.object && a.normal.dot(b.normal) > 0.99985;
  }

  // Pixels whose centres see the same key see the same reflectance: one texture cell of one
  // quad, or one untextured object, or nothing.
  static int64_t textureKey(const Hit& h) {
    if (h.object < 0) return -1;
    if (h.white < 0) return -2 - h.object;
    return (static_cast<int64_t>(h.prim) << 32) | static_cast<uint32_t>(h.cell);
  }

  // The mean of a pixel's sub-pixel rays (scratch.rays): what each meets, lit by the sheets when
  // lit, with ambient light and the pixel's backscatter.
  void shadeSamples(const Frame& f, const std::vector<int>& candidates, bool with_meshes, int u,
                    int v, const std::vector<int>& lit, const Hit& centre, double optic,
                    Scratch& scratch, Rgb* total, Rgb* laser) const {
    const size_t m = scratch.rays.size();
    scratch.ray_hits.assign(m, Hit());
    double t_max = 0.0;
    for (size_t j = 0; j < m; ++j) {
      intersect(f, candidates, with_meshes, scratch.rays[j].first, scratch.rays[j].second, kInf,
                &scratch.ray_hits[j]);
      t_max = std::max(t_max, scratch.ray_hits[j].t);
    }
    pixelBackscatter(f, u, v, t_max, scratch);
    total->setZero();
    laser->setZero();
    for (size_t j = 0; j < m; ++j) {
      const Hit& h = scratch.ray_hits[j];
      Rgb l = backscatterElectrons(f, scratch.crossings, h, optic);
      if (!lit.empty()) {
        // A sample that meets another surface than the pixel's centre (the pixel straddles an
        // edge) may meet a sheet that no centre saw near: every sheet is looked for there.
        const std::vector<int>& sheets = sameSurface(h, centre) ? lit : scratch.all_sheets;
        l += surfaceLaserElectrons(f, sheets, scratch.rays[j].first, scratch.rays[j].second, h,
                                   optic);
      }
      *total += ambientElectrons(f, h, optic) + l;
      *laser += l;
    }
    *total /= static_cast<double>(m);
    *laser /= static_cast<double>(m);
  }

  // What each pixel centre of a tile sees where every candidate is an unbounded plane (most
  // tiles: the floor and walls): intersect()'s hits, by intersectPrim's arithmetic, two rays at
  // a time.
  void nearestPlanes(const Frame& f, const std::vector<int>& candidates, const Tile& tile,
                     Scratch& scratch) const {
    using cv::v_float64x2;
    constexpr double kEps = 1e-9;  // intersectPrim's
    constexpr int kLanes = v_float64x2::nlanes;
    const int tw = tile.u1 - tile.u0;
    const int np = tw * (tile.v1 - tile.v0), padded = (np + kLanes - 1) / kLanes * kLanes;
    double *ox = scratch.ox.data(), *oy = scratch.oy.data(), *oz = scratch.oz.data(),
           *dx = scratch.dx.data(), *dy = scratch.dy.data(), *dz = scratch.dz.data();
    double *near_t = scratch.near_t.data(), *near_denom = scratch.near_denom.data(),
           *nearest = scratch.nearest.data();  // a candidate's index, as a double: one lane width
    for (int v = tile.v0; v < tile.v1; ++v) {
      for (int u = tile.u0; u < tile.u1; ++u) {
        const int i = (v - tile.v0) * tw + (u - tile.u0);
        const size_t c = cell(u, v);
        const float* o = &ray_origin[3 * c];
        const float* d = &ray_direction[3 * c];
        ox[i] = o[0], oy[i] = o[1], oz[i] = o[2], dx[i] = d[0], dy[i] = d[1], dz[i] = d[2];
      }
    }
    for (int i = np; i < padded; ++i) ox[i] = oy[i] = oz[i] = dx[i] = dy[i] = dz[i] = 0.0;
    std::fill(near_t, near_t + padded, kInf);
    std::fill(nearest, nearest + padded, -1.0);
    std::fill(near_denom, near_denom + padded, 0.0);
    const v_float64x2 zero = cv::v_setzero_f64(), eps = cv::v_setall_f64(kEps),
                      parallel = cv::v_setall_f64(1e-15);
    for (const int c : candidates) {
      const Prim& p = f.prims[c];
      const v_float64x2 ax = cv::v_setall_f64(p.axis.x()), ay = cv::v_setall_f64(p.axis.y()),
                        az = cv::v_setall_f64(p.axis.z()), offset = cv::v_setall_f64(p.offset),
                        index = cv::v_setall_f64(c);
      for (int i = 0; i < padded; i += kLanes) {
        const v_float64x2 denom =
            ax * cv::v_load(dx + i) + ay * cv::v_load(dy + i) + az * cv::v_load(dz + i);
        const v_float64x2 t =
            (zero - ((ax * cv::v_load(ox + i) + ay * cv::v_load(oy + i) + az * cv::v_load(oz + i)) +
                     offset)) / denom;
        const v_float64x2 best = cv::v_load(near_t + i);
        const v_float64x2 take = (cv::v_abs(denom) >= parallel) & (t > eps) & (t < best);
        cv::v_store(near_t + i, cv::v_select(take, t, best));
        cv::v_store(near_denom + i, cv::v_select(take, denom, cv::v_load(near_denom + i)));
        cv::v_store(nearest + i, cv::v_select(take, index, cv::v_load(nearest + i)));
      }
    }
    // The hits, and the surface points for sheetsMayLight (o + t d, as it computes them).
    float *px = scratch.px.data(), *py = scratch.py.data(), *pz = scratch.pz.data();
    for (int i = 0; i < np; ++i) {
      Hit& h = scratch.hits[i];
      h = Hit();
      if (nearest[i] < 0) {
        px[i] = py[i] = pz[i] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const Prim& p = f.prims[static_cast<size_t>(nearest[i])];
      h.t = near_t[i];
      h.normal = near_denom[i] < 0 ? p.axis : Vector3(-p.axis);
      h.object = p.object;
      px[i] = static_cast<float>(ox[i] + h.t * dx[i]);
      py[i] = static_cast<float>(oy[i] + h.t * dy[i]);
      pz[i] = static_cast<float>(oz[i] + h.t * dz[i]);
    }
  }

  // Whether any sheet of the frame may light a pixel of the tile: some surface point seen
  // within a sheet's reach, or one ahead of it and another behind it. SheetPlanes::classify over
  // the whole tile, four pixels at a time, by its arithmetic; true where the sheets are too many
  // for one word of bits. points_ready: the points are in the scratch already (nearestPlanes).
  bool sheetsMayLight(const Frame& f, const Tile& tile, bool points_ready, Scratch& scratch) const {
    using cv::v_float32x4;
    const size_t nl = f.lasers.size();
    if (nl > 64) return true;
    const int tw = tile.u1 - tile.u0;
    const int np = tw * (tile.v1 - tile.v0), padded = (np + 3) / 4 * 4;
    float *px = scratch.px.data(), *py = scratch.py.data(), *pz = scratch.pz.data();
    if (!points_ready) {
      for (int v = tile.v0; v < tile.v1; ++v) {
        for (int u = tile.u0; u < tile.u1; ++u) {
          const int i = (v - tile.v0) * tw + (u - tile.u0);
          const Hit& h = scratch.hits[i];
          if (h.object < 0) {  // nothing seen: in no class, as a NaN compares
            px[i] = py[i] = pz[i] = std::numeric_limits<float>::quiet_NaN();
            continue;
          }
          const Point3 p = origin(u, v) + h.t * direction(u, v);
          px[i] = static_cast<float>(p.x()), py[i] = static_cast<float>(p.y()),
          pz[i] = static_cast<float>(p.z());
        }
      }
    }
    for (int i = np; i < padded; ++i) px[i] = py[i] = pz[i] = std::numeric_limits<float>::quiet_NaN();
    const SheetPlanes& sp = f.planes;
    uint64_t near = 0, ahead = 0, behind = 0;
    for (size_t k = 0; k < nl; ++k) {
      const v_float32x4 nx = cv::v_setall_f32(sp.nx[k]), ny = cv::v_setall_f32(sp.ny[k]),
                        nz = cv::v_setall_f32(sp.nz[k]), d = cv::v_setall_f32(sp.d[k]),
                        r = cv::v_setall_f32(sp.reach[k]), minus_r = cv::v_setzero_f32() - r;
      v_float32x4 any_near = cv::v_setzero_f32(), any_ahead = any_near, any_behind = any_near;
      for (int i = 0; i < padded; i += 4) {
        const v_float32x4 dist =
            nx * cv::v_load(px + i) + ny * cv::v_load(py + i) + nz * cv::v_load(pz + i) + d;
        any_near = any_near | (cv::v_abs(dist) < r);
        any_ahead = any_ahead | (dist >= r);
        any_behind = any_behind | (dist <= minus_r);
      }
      near |= static_cast<uint64_t>(cv::v_check_any(any_near)) << k;
      ahead |= static_cast<uint64_t>(cv::v_check_any(any_ahead)) << k;
      behind |= static_cast<uint64_t>(cv::v_check_any(any_behind)) << k;
    }
    return (near | (ahead & behind)) != 0;
  }

  void renderTile(const Frame& f, const Tile& tile, cv::Mat& out, cv::Mat* laser_out,
                  Scratch& scratch) const {
    std::vector<int>& candidates = scratch.candidates;
    candidates.clear();
    bool with_meshes = false, with_texture = false;
    for (size_t i = 0; i < f.prims.size(); ++i) {
      const Prim& p = f.prims[i];
      if (!p.bounded) {
        if (planeMeetsCone(p.axis, p.offset, tile.origin_center, tile.axis, tile.half_angle)) {
          candidates.push_back(static_cast<int>(i));
        }
        continue;
      }
      if (!sphereMeetsCone(p.bound_center, p.bound_radius, tile.origin_center, tile.origin_radius,
                           tile.axis, tile.half_angle)) {
        continue;
      }
      if (p.type == SceneObject::Type::kMesh) {
        with_meshes = true;
      } else {
        candidates.push_back(static_cast<int>(i));
        with_texture |= p.type == SceneObject::Type::kTarget;
      }
    }
    const int tw = tile.u1 - tile.u0, th = tile.v1 - tile.v0;
    const size_t nl = f.lasers.size();
    std::array<Hit, kTile * kTile>& hits = scratch.hits;
    // Pass 1 classifies each pixel's distance from each sheet: within its reach, or beyond it on
    // either side (no surface: none of them). Per pixel, `words` 64-bit words of near bits (one
    // per sheet), then as many of ahead, then of behind.
    const size_t words = (nl + 63) / 64;
    scratch.all_sheets.resize(nl);
    std::iota(scratch.all_sheets.begin(), scratch.all_sheets.end(), 0);
    scratch.sheet_bits.assign(static_cast<size_t>(tw * th) * 3 * words, 0);
    uint64_t* bits = scratch.sheet_bits.data();
    // Pass 1: what each pixel centre sees and its signed distance from every sheet.
    const bool planes_only =
        !with_meshes && std::all_of(candidates.begin(), candidates.end(), [&](int i) {
          return f.prims[i].type == SceneObject::Type::kPlane;
        });
    if (planes_only) {
      nearestPlanes(f, candidates, tile, scratch);
    } else {
      for (int v = tile.v0; v < tile.v1; ++v) {
        for (int u = tile.u0; u < tile.u1; ++u) {
          Hit& h = hits[(v - tile.v0) * tw + (u - tile.u0)];
          h = Hit();
          intersect(f, candidates, with_meshes, origin(u, v), direction(u, v), kInf, &h);
        }
      }
    }
    // Most tiles see no sheet near and none passing between their pixels (a pixel ahead of one
    // and another behind it): their pixels' classes are all empty for pass 2's purposes.
    const bool any_lit = sheetsMayLight(f, tile, planes_only, scratch);
    if (any_lit) {  // each pixel's classes, from the surface points sheetsMayLight had
      for (int i = 0; i < tw * th; ++i) {
        if (hits[i].object < 0) continue;
        const Point3 p(scratch.px[i], scratch.py[i], scratch.pz[i]);  // floats, as classify takes
        f.planes.classify(p, words, bits + static_cast<size_t>(i) * 3 * words);
      }
    }
    // Where a target is seen, the texture keys of the tile and of the pixels around it: the
    // pixel's square lies inside the convex hull of its 3 x 3 neighbourhood's centres, and a
    // texture cell is convex, so when all nine see one cell the pixel sees nothing else. Apron
    // rays stay inside the tile's cone (its margin is wider than a pixel), so the tile's
    // candidates serve them.
    const int kw = tw + 2;
    if (with_texture) {
      scratch.keys.assign(static_cast<size_t>(kw * (th + 2)), -1);
      for (int v = tile.v0 - 1; v <= tile.v1; ++v) {
        for (int u = tile.u0 - 1; u <= tile.u1; ++u) {
          int64_t& key = scratch.keys[(v - tile.v0 + 1) * kw + (u - tile.u0 + 1)];
          if (u >= tile.u0 && u < tile.u1 && v >= tile.v0 && v < tile.v1) {
            key = textureKey(hits[(v - tile.v0) * tw + (u - tile.u0)]);
          } else if (u >= 0 && u < width && v >= 0 && v < height) {
            Hit h;
            intersect(f, candidates, with_meshes, origin(u, v), direction(u, v), kInf, &h);
            key = textureKey(h);
          } else {
            key = std::numeric_limits<int64_t>::min();  // beyond the image: no constraint
          }
        }
      }
    }
    const int nt = rig.texture_supersampling;
    // Pass 2: shade. Where a sheet may pass through the pixel (its distance, over the pixel and
    // its neighbours, spans the sheet's reach) the pixel's area is sampled n x n times, so that
    // the stripe's profile is the pixel-integrated one a real sensor records. Elsewhere no sheet
    // lights the pixel's surface and only ambient light and backscatter remain.
    const int n = rig.supersampling;
    // A tile that no sheet lights and where no print changes: every pixel is shaded as the
    // unlit, untextured pixels below are, in one plain loop.
    if (!any_lit && !(with_texture && nt > 1)) {
      const bool tabulated = !backscatter_value.empty() && scene.medium.backscatter > 0.0;
      for (int v = tile.v0; v < tile.v1; ++v) {
        cv::Vec3f* out_row = out.ptr<cv::Vec3f>(v);
        cv::Vec3f* laser_row = laser_out ? laser_out->ptr<cv::Vec3f>(v) : nullptr;
        const Hit* row_hits = &hits[(v - tile.v0) * tw];
        const size_t row_cell = cell(tile.u0, v);
        for (int u = tile.u0; u < tile.u1; ++u) {
          const Hit& h = row_hits[u - tile.u0];
          const size_t c = row_cell + static_cast<size_t>(u - tile.u0);
          const double optic = optics[c];
          const Rgb laser = tabulated ? tabulatedBackscatter(f, c, h.t, optic)
                                      : centreBackscatter(f, u, v, h, optic, scratch);
          const Rgb total = ambientElectrons(f, h, optic) + laser;
          out_row[u] = cv::Vec3f(total[0], total[1], total[2]);
          if (laser_row) laser_row[u] = cv::Vec3f(laser[0], laser[1], laser[2]);
        }
      }
      return;
    }
    for (int v = tile.v0; v < tile.v1; ++v) {
      cv::Vec3f* out_row = out.ptr<cv::Vec3f>(v);
      cv::Vec3f* laser_row = laser_out ? laser_out->ptr<cv::Vec3f>(v) : nullptr;
      for (int u = tile.u0; u < tile.u1; ++u) {
        const int lu = u - tile.u0, lv = v - tile.v0;
        const int i = lv * tw + lu;
        // The pixel's neighbours in the tile: left, right, above, below (-1: beyond the tile).
        const int neighbours[4] = {lu > 0 ? i - 1 : -1, lu + 1 < tw ? i + 1 : -1,
                                   lv > 0 ? i - tw : -1, lv + 1 < th ? i + tw : -1};
        // Lit by each sheet within reach of the pixel or a neighbour, or passing between them.
        std::vector<int>& lit = scratch.lit;
        lit.clear();
        for (size_t w = 0; w < words; ++w) {
          uint64_t seen[3];
          for (size_t c = 0; c < 3; ++c) {
            const size_t word = c * words + w;
            seen[c] = bits[static_cast<size_t>(i) * 3 * words + word];
            for (const int other : neighbours) {
              if (other >= 0) seen[c] |= bits[static_cast<size_t>(other) * 3 * words + word];
            }
          }
          for (uint64_t by = seen[0] | (seen[1] & seen[2]); by != 0; by &= by - 1) {
            lit.push_back(static_cast<int>(64 * w + static_cast<size_t>(__builtin_ctzll(by))));
          }
        }
        // Where the pixel and its neighbours do not see one smooth surface, a sub-pixel ray may
        // meet a sheet that no centre saw near: a lit pixel there looks for every sheet.
        if (!lit.empty() && lit.size() < nl) {
          for (const int other : neighbours) {
            if (other >= 0 && !sameSurface(hits[other], hits[i])) {
              lit = scratch.all_sheets;
              break;
            }
          }
        }
        // Textured when a target's print may change inside the pixel.
        bool textured = false;
        if (with_texture && nt > 1) {
          const int64_t* k = &scratch.keys[(lv + 1) * kw + (lu + 1)];
          bool any_print = *k >= 0;
          for (int dv = -1; dv <= 1; ++dv) {
            for (int du = -1; du <= 1; ++du) {
              const int64_t other = k[dv * kw + du];
              if (other == std::numeric_limits<int64_t>::min()) continue;
              any_print |= other >= 0;
              textured |= other != *k;
            }
          }
          textured &= any_print;
        }
        const double optic = optics[cell(u, v)];
        Rgb total, laser;
        if (textured) {
          // n x n stratified samples, each at its own x and y offset (n-rooks within the
          // strata): an edge along a pixel axis is then resolved to 1/n^2 of a pixel, not 1/n.
          const int samples = std::max(nt, lit.empty() ? 1 : n);
          scratch.rays.clear();
          for (int sy = 0; sy < samples; ++sy) {
            for (int sx = 0; sx < samples; ++sx) {
              Point3 o;
              Vector3 d;
              subpixelRay(u + (sx + (sy + 0.5) / samples) / samples - 0.5,
                          v + (sy + (sx + 0.5) / samples) / samples - 0.5, &o, &d);
              scratch.rays.emplace_back(o, d);
            }
          }
          shadeSamples(f, candidates, with_meshes, u, v, lit, hits[i], optic, scratch, &total,
                       &laser);
        } else if (lit.empty()) {
          laser = centreBackscatter(f, u, v, hits[i], optic, scratch);
          total = ambientElectrons(f, hits[i], optic) + laser;
        } else if (n <= 1) {
          const Point3 o = origin(u, v);
          const Vector3 d = direction(u, v);
          laser = surfaceLaserElectrons(f, lit, o, d, hits[i], optic) +
                  centreBackscatter(f, u, v, hits[i], optic, scratch);
          total = ambientElectrons(f, hits[i], optic) + laser;
        } else {
          scratch.rays.clear();
          for (int sy = 0; sy < n; ++sy) {
            for (int sx = 0; sx < n; ++sx) {
              Point3 o;
              Vector3 d;
              subpixelRay(u + (sx + 0.5) / n - 0.5, v + (sy + 0.5) / n - 0.5, &o, &d);
              scratch.rays.emplace_back(o, d);
            }
          }
          shadeSamples(f, candidates, with_meshes, u, v, lit, hits[i], optic, scratch, &total,
                       &laser);
        }
        out_row[u] = cv::Vec3f(total[0], total[1], total[2]);
        if (laser_row) laser_row[u] = cv::Vec3f(laser[0], laser[1], laser[2]);
      }
    }
  }
};

Renderer::Renderer(Scene scene, RigConfig rig)
    : impl_(std::make_unique<Impl>(std::move(scene), std::move(rig))) {}
Renderer::~Renderer() = default;

const CameraModel& Renderer::camera() const { return impl_->camera; }
const RigConfig& Renderer::rig() const { return impl_->rig; }
const Scene& Renderer::scene() const { return impl_->scene; }

Rigid3 Renderer::baseTCamera(double joint_angle_rad) const {
  return rotationAboutZ(joint_angle_rad) * impl_->rig.rotor_T_camera;
}

std::optional<double> Renderer::firstHit(double joint_angle_rad, const Ray& ray) const {
  FrameSpec spec;
  spec.joint_angle_rad = joint_angle_rad;
  return impl_->firstHit(impl_->prepare(spec), ray);
}

std::vector<std::optional<double>> Renderer::firstHits(double joint_angle_rad,
                                                       const std::vector<Ray>& rays) const {
  std::vector<std::optional<double>> hits;
  hits.reserve(rays.size());
  for (const std::optional<SurfaceHit>& hit : surfaceHits(joint_angle_rad, rays)) {
    hits.push_back(hit ? std::optional<double>(hit->t) : std::nullopt);
  }
  return hits;
}

std::vector<std::optional<SurfaceHit>> Renderer::surfaceHits(double joint_angle_rad,
                                                             const std::vector<Ray>& rays) const {
  FrameSpec spec;
  spec.joint_angle_rad = joint_angle_rad;
  return surfaceHits(spec, rays);
}

std::vector<std::optional<SurfaceHit>> Renderer::surfaceHits(const FrameSpec& spec,
                                                             const std::vector<Ray>& rays) const {
  const Impl::Frame f = impl_->prepare(spec);
  std::vector<std::optional<SurfaceHit>> hits;
  hits.reserve(rays.size());
  for (const Ray& ray : rays) hits.push_back(impl_->surfaceHit(f, ray));
  return hits;
}

std::vector<Point3> Renderer::laserLineOnScene(double joint_angle_rad, int laser_id,
                                               int samples) const {
  FrameSpec spec;
  spec.joint_angle_rad = joint_angle_rad;
  return laserLineOnScene(spec, laser_id, samples);
}

std::vector<Point3> Renderer::laserLineOnScene(const FrameSpec& spec, int laser_id,
                                               int samples) const {
  const auto it = std::find_if(impl_->rig.lasers.begin(), impl_->rig.lasers.end(),
                               [&](const SimLaser& l) { return l.laser.id == laser_id; });
  if (it == impl_->rig.lasers.end()) {
    throw std::invalid_argument("Renderer: no laser with id " + std::to_string(laser_id));
  }
  const Impl::Frame f = impl_->prepare(spec);  // once for every ray of the fan
  const Vector3 along = it->laser.plane.normal.cross(it->central_direction).normalized();
  std::vector<Point3> points;
  for (int i = 0; i < samples; ++i) {
    const double angle = it->fan_angle_rad * ((i + 0.5) / samples - 0.5);
    const Ray ray{it->origin_camera,
                  std::cos(angle) * it->central_direction + std::sin(angle) * along};
    if (const auto t = impl_->firstHit(f, ray)) points.push_back(ray.at(*t));
  }
  return points;
}

cv::Mat Renderer::renderElectrons(const FrameSpec& frame) const {
  return renderElectrons(frame, nullptr);
}

cv::Mat Renderer::renderElectrons(const FrameSpec& spec, cv::Mat* laser) const {
  const Impl::Frame f = impl_->prepare(spec);
  cv::Mat out = impl_->electrons_pool.get(impl_->height, impl_->width, CV_32FC3);
  if (laser) laser->create(impl_->height, impl_->width, CV_32FC3);
  cv::parallel_for_(cv::Range(0, static_cast<int>(impl_->tiles.size())), [&](const cv::Range& r) {
    Impl::Scratch scratch;
    for (int i = r.start; i < r.end; ++i) {
      if (spec.cancel && spec.cancel->load()) return;
      impl_->renderTile(f, impl_->tiles[i], out, laser, scratch);
    }
  });
  if (spec.cancel && spec.cancel->load()) return cv::Mat();
  return out;
}

cv::Mat Renderer::applySensor(const cv::Mat& electrons, PixelFormat format, uint64_t seed,
                              bool noise) const {
  CV_Assert(electrons.type() == CV_32FC3);
  const SensorConfig& s = impl_->rig.sensor;
  const bool wide = format == PixelFormat::kBgr16 || format == PixelFormat::kMono16 ||
                    format == PixelFormat::kBayerRggb16;
  const int channels = (format == PixelFormat::kBgr8 || format == PixelFormat::kBgr16) ? 3 : 1;
  const float full_scale = static_cast<float>((1 << s.bit_depth) - 1);
  const float dn_per_e =
      static_cast<float>(std::pow(10.0, s.gain_db / 20.0) * full_scale / s.full_well_e);
  const float read2 = static_cast<float>(s.read_noise_e * s.read_noise_e);
  // 8-bit outputs of a 12-bit sensor keep the top 8 bits; 16-bit ones carry 12 bits in the MSBs.
  const float out_scale = wide ? 65535.0f / full_scale : 255.0f / full_scale;
  cv::Mat out = impl_->image_pool.get(electrons.rows, electrons.cols,
                                      CV_MAKETYPE(wide ? CV_16U : CV_8U, channels));
  const bool mono = format == PixelFormat::kMono8 || format == PixelFormat::kMono16;
  const int n = electrons.cols * channels;
  cv::parallel_for_(cv::Range(0, electrons.rows), [&](const cv::Range& rows) {
    // Per row: electrons in output order, then noise, gain and quantisation in one tight loop
    // the compiler vectorises, then the narrowing store.
    std::vector<float> e(n), z(noise ? n + 3 : 0);
    for (int v = rows.start; v < rows.end; ++v) {
      const cv::Vec3f* in = electrons.ptr<cv::Vec3f>(v);
      if (channels == 3) {
        for (int u = 0; u < electrons.cols; ++u) {
          e[3 * u] = in[u][2];
          e[3 * u + 1] = in[u][1];
          e[3 * u + 2] = in[u][0];
        }
      } else if (mono) {
        for (int u = 0; u < n; ++u) e[u] = 0.299f * in[u][0] + 0.587f * in[u][1] + 0.114f * in[u][2];
      } else {  // RGGB: R at even row and column, B at odd row and column
        for (int u = 0; u < n; ++u) e[u] = in[u][(v & 1) + (u & 1)];
      }
      if (noise) {
        // The row's start state is hashed: splitmix64 steps its state by 0x9E3779B97F4A7C15, so
        // rows started v times that constant apart would replay each other's draws.
        Rng rng(Rng(seed * 0x2545F4914F6CDD1Dull + static_cast<uint64_t>(v) * 0x9E3779B97F4A7C15ull)
                    .next());
        rng.gaussians(z.data(), n);
        for (int i = 0; i < n; ++i) e[i] += z[i] * std::sqrt(std::max(e[i], 0.0f) + read2);
      }
      for (int i = 0; i < n; ++i) {
        // Rounding of non-negative values as truncation of x + 0.5, which vectorises.
        const float dn = std::min(
            static_cast<float>(static_cast<int>(std::max(e[i] * dn_per_e, 0.0f) + 0.5f)),
            full_scale);
        e[i] = static_cast<float>(static_cast<int>(dn * out_scale + 0.5f));
      }
      if (wide) {
        uint16_t* o = out.ptr<uint16_t>(v);
        for (int i = 0; i < n; ++i) o[i] = static_cast<uint16_t>(e[i]);
      } else {
        uint8_t* o = out.ptr<uint8_t>(v);
        for (int i = 0; i < n; ++i) o[i] = static_cast<uint8_t>(e[i]);
      }
    }
  });
  return out;
}

cv::Mat Renderer::render(const FrameSpec& frame, PixelFormat format, uint64_t seed,
                         bool noise) const {
  const double contrast = impl_->rig.sensor.speckle_contrast;
  const bool speckle = noise && contrast > 0.0;
  cv::Mat laser;  // from the pool, which renderElectrons' create() then keeps
  if (speckle) laser = impl_->electrons_pool.get(impl_->height, impl_->width, CV_32FC3);
  cv::Mat electrons = renderElectrons(frame, speckle ? &laser : nullptr);
  if (electrons.empty()) return cv::Mat();  // cancelled
  if (!speckle) return applySensor(electrons, format, seed, noise);
  // Speckle: the laser light times a unit-mean random factor of the given contrast, per pixel.
  cv::parallel_for_(cv::Range(0, electrons.rows), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      Rng rng(~seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(v) * 0xD1B54A32D192ED03ull);
      cv::Vec3f* e = electrons.ptr<cv::Vec3f>(v);
      const cv::Vec3f* l = laser.ptr<cv::Vec3f>(v);
      for (int u = 0; u < electrons.cols; ++u) {
        if (l[u][0] + l[u][1] + l[u][2] <= 0.0f) continue;
        const float factor = std::max(0.0f, 1.0f + static_cast<float>(contrast) * rng.gaussian());
        e[u] += (factor - 1.0f) * l[u];
      }
    }
  });
  return applySensor(electrons, format, seed, noise);
}

}  // namespace sim
}  // namespace scanner
