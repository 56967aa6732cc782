#include "scanner/core/triangulation.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace scanner {

TriangulationStats& TriangulationStats::operator+=(const TriangulationStats& o) {
  centres += o.centres;
  points += o.points;
  behind += o.behind;
  out_of_range += o.out_of_range;
  grazing += o.grazing;
  outside_image += o.outside_image;
  return *this;
}

Triangulator::Triangulator(const Calibration& calibration, const TriangulationOptions& options)
    : calibration_(calibration), camera_(calibration.cameraModel()), options_(options) {
  auto bad = [](const std::string& what) {
    return std::invalid_argument("triangulation option " + what);
  };
  if (!(options.min_range_m >= 0)) throw bad("min_range_m must be >= 0");
  if (!(options.max_range_m > options.min_range_m)) {
    throw bad("max_range_m must be greater than min_range_m");
  }
  if (!(options.min_ray_plane_angle_deg >= 0 && options.min_ray_plane_angle_deg < 90)) {
    throw bad("min_ray_plane_angle_deg must be in [0, 90)");
  }
  if (!(options.strength_scale > 0) || !(options.width_scale_px > 0) ||
      !(options.max_sharp_width_px >= 0)) {
    throw bad("strength_scale and width_scale_px must be > 0, max_sharp_width_px >= 0");
  }
  min_sin_angle_ = std::sin(degToRad(options.min_ray_plane_angle_deg));
}

float Triangulator::quality(float strength, float width) const {
  const double s = 1.0 - std::exp(-std::max(0.0f, strength) / options_.strength_scale);
  const double excess = std::max(0.0, width - options_.max_sharp_width_px) / options_.width_scale_px;
  return static_cast<float>(s / (1.0 + excess * excess));
}

TriangulationStats Triangulator::triangulate(int laser_id, const std::vector<LineCentre>& centres,
                                             double time_s, std::vector<ScanPoint>* out) const {
  const Laser* laser = calibration_.laser(laser_id);
  if (laser == nullptr) {
    throw std::invalid_argument("the calibration has no laser with id " +
                                std::to_string(laser_id));
  }
  const Plane& plane = laser->plane;
  TriangulationStats stats;
  stats.centres = centres.size();
  out->reserve(out->size() + centres.size());
  for (const LineCentre& c : centres) {
    const Pixel px(c.u, c.v);
    if (!camera_.inImage(px)) {
      ++stats.outside_image;
      continue;
    }
    const Ray ray = camera_.pixelToRay(px);
    // |n . d| is the sine of the angle between the ray and the plane.
    if (std::abs(plane.normal.dot(ray.direction)) < min_sin_angle_) {
      ++stats.grazing;
      continue;
    }
    const auto t = intersect(ray, plane);
    if (!t) {
      ++stats.behind;
      continue;
    }
    const Point3 p = ray.at(*t);
    const double range = p.norm();
    if (p.z() <= 0 || range < options_.min_range_m || range > options_.max_range_m) {
      ++(p.z() <= 0 ? stats.behind : stats.out_of_range);
      continue;
    }
    ScanPoint sp;
    sp.x = static_cast<float>(p.x());
    sp.y = static_cast<float>(p.y());
    sp.z = static_cast<float>(p.z());
    sp.intensity = c.strength;
    sp.quality = quality(c.strength, c.width);
    sp.laser_id = laser_id;
    sp.time = time_s;
    out->push_back(sp);
    ++stats.points;
  }
  return stats;
}

}  // namespace scanner
