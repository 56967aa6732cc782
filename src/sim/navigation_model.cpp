#include "scanner/sim/navigation_model.h"

#include <cmath>
#include <random>

#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace sim {

NavigationErrors parseNavigationErrors(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  NavigationErrors e;
  e.rate_hz = root.inRange("rate_hz", 1e-3, 1000.0, e.rate_hz);
  e.velocity_scale_error = root.inRange("velocity_scale_error", -0.5, 0.5, e.velocity_scale_error);
  e.heading_bias_deg = root.inRange("heading_bias_deg", -180.0, 180.0, e.heading_bias_deg);
  e.heading_walk_deg_per_sqrt_s =
      root.nonNegative("heading_walk_deg_per_sqrt_s", e.heading_walk_deg_per_sqrt_s);
  e.position_walk_m_per_sqrt_s =
      root.nonNegative("position_walk_m_per_sqrt_s", e.position_walk_m_per_sqrt_s);
  e.latency_s = root.inRange("latency_s", 0.0, 10.0, e.latency_s);
  e.time_offset_s = root.inRange("time_offset_s", -1.0, 1.0, e.time_offset_s);
  e.seed = static_cast<uint64_t>(root.integerInRange("seed", 0, 1 << 30, static_cast<int>(e.seed)));
  if (root.defined("faults")) {
    StrictMap f = root.map("faults");
    NavigationErrors::Faults& x = e.faults;
    x.start_s = f.nonNegative("start_s", x.start_s);
    x.stop_s = f.nonNegative("stop_s", x.stop_s);
    if (f.has("dropout_s")) {
      const std::vector<double> d = f.numbers("dropout_s", 2);
      if (!(d[0] >= 0 && d[1] > d[0])) {
        throw ConfigError(source + ": faults.dropout_s: give [from, to] with 0 <= from < to");
      }
      x.dropout_from_s = d[0];
      x.dropout_to_s = d[1];
    }
    if (f.has("jump")) {
      StrictMap j = f.map("jump");
      x.jump_at_s = j.nonNegative("at_s", 0.0);
      x.jump_m = j.vector3("offset_m");
      j.finish();
    }
    if (f.has("backwards")) {
      StrictMap b = f.map("backwards");
      x.backwards_at_s = b.nonNegative("at_s", 0.0);
      x.backwards_by_s = b.positive("by_s", x.backwards_by_s);
      b.finish();
    }
    f.finish();
  }
  root.finish();
  return e;
}

bool NavigationErrors::Faults::published(double t_s) const {
  if (start_s >= 0 && t_s < start_s) return false;
  if (stop_s >= 0 && t_s > stop_s) return false;
  if (dropout_from_s >= 0 && t_s > dropout_from_s && t_s < dropout_to_s) return false;
  return true;
}

NavigationErrors loadNavigationErrors(const std::string& path) {
  return parseNavigationErrors(readTextFile(path, "navigation error file"), path);
}

std::vector<NavigationSample> navigationSamples(const Trajectory& truth,
                                                const NavigationErrors& e) {
  const double dt = 1.0 / e.rate_hz;
  const int n = static_cast<int>(std::floor(truth.durationS() * e.rate_hz + 1e-9)) + 1;
  std::mt19937_64 random(e.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<NavigationSample> out;
  out.reserve(static_cast<size_t>(n));
  Rigid3 last_true = truth.odomTVehicle(0.0);
  Point3 position = last_true.translation();
  double heading_error_deg = e.heading_bias_deg;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const Rigid3 now_true = truth.odomTVehicle(t);
    if (k > 0) {
      heading_error_deg += e.heading_walk_deg_per_sqrt_s * std::sqrt(dt) * unit(random);
      const Vector3 moved = now_true.translation() - last_true.translation();
      position += (1.0 + e.velocity_scale_error) *
                  (Eigen::AngleAxisd(degToRad(heading_error_deg), Vector3::UnitZ()) * moved);
      for (int a = 0; a < 3; ++a) {
        position[a] += e.position_walk_m_per_sqrt_s * std::sqrt(dt) * unit(random);
      }
    }
    NavigationSample s;
    s.t_s = t;
    s.odom_T_vehicle.linear() =
        Eigen::AngleAxisd(degToRad(heading_error_deg), Vector3::UnitZ()) * now_true.linear();
    s.odom_T_vehicle.translation() = position;
    if (!out.empty()) s.velocity_m_s = (position - out.back().odom_T_vehicle.translation()) / dt;
    out.push_back(s);
    last_true = now_true;
  }
  if (out.size() > 1) out.front().velocity_m_s = out[1].velocity_m_s;
  return out;
}

}  // namespace sim
}  // namespace scanner
