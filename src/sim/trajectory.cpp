#include "scanner/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>

#include "scanner/core/geometry.h"
#include "scanner/core/vehicle_mount.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {
namespace sim {

double Wobble::at(double t_s) const {
  if (amplitude == 0.0) return 0.0;
  return amplitude * std::sin(2.0 * kPi * t_s / period_s);
}

namespace {

// A cubic Hermite segment: value and derivative at both ends, over a span of h seconds.
Vector3 hermite(const Vector3& p0, const Vector3& m0, const Vector3& p1, const Vector3& m1,
                double h, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * h * m1;
}
Vector3 hermiteDerivative(const Vector3& p0, const Vector3& m0, const Vector3& p1,
                          const Vector3& m1, double h, double s) {
  const double s2 = s * s;
  return ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * h * m0 + (-6 * s2 + 6 * s) * p1 +
          (3 * s2 - 2 * s) * h * m1) /
         h;
}

// The smooth interpolant through values at increasing times (Catmull-Rom tangents: central
// differences inside, one-sided at the ends): its value and derivative at t, held outside.
struct Spline {
  std::vector<double> t;
  std::vector<Vector3> p;
  Vector3 tangent(size_t i) const {
    const size_t a = i == 0 ? 0 : i - 1, b = i + 1 == t.size() ? i : i + 1;
    return (p[b] - p[a]) / (t[b] - t[a]);
  }
  std::pair<Vector3, Vector3> at(double when) const {
    if (when <= t.front()) return {p.front(), Vector3::Zero()};
    if (when >= t.back()) return {p.back(), Vector3::Zero()};
    size_t i = 0;
    while (t[i + 1] < when) ++i;
    const double h = t[i + 1] - t[i], s = (when - t[i]) / h;
    const Vector3 m0 = tangent(i), m1 = tangent(i + 1);
    return {hermite(p[i], m0, p[i + 1], m1, h, s),
            hermiteDerivative(p[i], m0, p[i + 1], m1, h, s)};
  }
};

// Each angle moved by whole turns to within half a turn of the one before it, so that a yaw
// from 179 to -179 degrees turns by 2, not 358.
std::vector<Vector3> unwrappedDeg(const std::vector<Waypoint>& w) {
  std::vector<Vector3> out;
  for (const Waypoint& p : w) {
    Vector3 a = p.rpy_deg;
    if (!out.empty()) {
      for (int k = 0; k < 3; ++k) a[k] -= 360.0 * std::round((a[k] - out.back()[k]) / 360.0);
    }
    out.push_back(a);
  }
  return out;
}

Wobble parseWobble(StrictMap& root, const std::string& key) {
  Wobble w;
  if (!root.defined(key)) return w;
  StrictMap m = root.map(key);
  w.amplitude = m.nonNegative("amplitude", 0.0);
  w.period_s = m.nonNegative("period_s", 0.0);
  m.finish();
  if (w.amplitude > 0 && !(w.period_s > 0)) {
    throw ConfigError(root.source() + ": " + key + ": a wobble of amplitude " +
                      std::to_string(w.amplitude) +
                      " needs a period_s greater than 0 (seconds); set it, or the amplitude to 0");
  }
  return w;
}

}  // namespace

double Trajectory::durationS() const {
  if (type == Type::kLinear) return (end - start).norm() / speed_m_s;
  return waypoints.back().t_s;
}

Rigid3 Trajectory::odomTVehicle(double t_s) const {
  const double t = std::min(std::max(t_s, 0.0), durationS());
  Point3 position;
  Vector3 rpy = rpy_deg, velocity;
  if (type == Type::kLinear) {
    const Vector3 along = (end - start).normalized();
    position = start + along * speed_m_s * t;
    velocity = along * speed_m_s;
  } else {
    Spline path, attitude;
    const std::vector<Vector3> angles = unwrappedDeg(waypoints);
    for (size_t i = 0; i < waypoints.size(); ++i) {
      path.t.push_back(waypoints[i].t_s);
      path.p.push_back(waypoints[i].position);
      attitude.t.push_back(waypoints[i].t_s);
      attitude.p.push_back(angles[i]);
    }
    std::tie(position, velocity) = path.at(t);
    rpy = attitude.at(t).first;
  }
  // Sway across the heading of the path (horizontal), or of the vehicle where it stands still.
  Vector3 across(-std::sin(degToRad(rpy.z())), std::cos(degToRad(rpy.z())), 0.0);
  const Vector3 horizontal(velocity.x(), velocity.y(), 0.0);
  if (horizontal.norm() > 1e-9) across = Vector3(-horizontal.y(), horizontal.x(), 0.0).normalized();
  position += across * sway_m.at(t);
  rpy.z() += yaw_wobble_deg.at(t);
  return rigidFromRpyDeg(position, rpy);
}

Rigid3 Trajectory::trueMount() const {
  return nominal_mount * rigidFromRpyDeg(Vector3::Zero(), boresight_error_rpy_deg);
}

Rigid3 Trajectory::odomTScannerBase(double t_s) const { return odomTVehicle(t_s) * trueMount(); }

Trajectory parseTrajectory(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  Trajectory tr;
  const std::string type = root.choice("type", {"linear", "waypoints"});
  if (type == "linear") {
    tr.type = Trajectory::Type::kLinear;
    tr.start = root.vector3("start");
    tr.end = root.vector3("end");
    tr.speed_m_s = root.positive("speed_m_s");
    tr.rpy_deg = Vector3(root.number("roll_deg", 0.0), root.number("pitch_deg", 0.0),
                         root.number("yaw_deg", 0.0));
    if ((tr.end - tr.start).norm() < 1e-6) {
      throw ConfigError(source + ": start and end are the same point: a linear trajectory needs "
                        "two points apart (metres, in the scene's frame)");
    }
  } else {
    tr.type = Trajectory::Type::kWaypoints;
    std::vector<StrictMap> points = root.listOfMaps("waypoints");
    for (size_t i = 0; i < points.size(); ++i) {
      Waypoint w;
      w.t_s = points[i].number("t");
      w.position = points[i].vector3("position");
      w.rpy_deg = points[i].vector3("rpy_deg", Vector3::Zero());
      points[i].finish();
      if (!tr.waypoints.empty() && !(w.t_s > tr.waypoints.back().t_s)) {
        throw ConfigError(source + ": waypoints[" + std::to_string(i) + "]: t " +
                          std::to_string(w.t_s) + " s does not come after the waypoint before "
                          "it (" + std::to_string(tr.waypoints.back().t_s) +
                          " s): list the waypoints in time order, each later than the last");
      }
      tr.waypoints.push_back(w);
    }
    if (tr.waypoints.size() < 2) {
      throw ConfigError(source + ": waypoints: a trajectory needs at least two waypoints");
    }
    if (tr.waypoints.front().t_s != 0.0) {
      throw ConfigError(source + ": waypoints[0]: t must be 0 (the trajectory's start)");
    }
  }
  tr.sway_m = parseWobble(root, "sway_m");
  tr.yaw_wobble_deg = parseWobble(root, "yaw_wobble_deg");
  if (root.defined("mount")) {
    StrictMap m = root.map("mount");
    tr.nominal_mount = readMount(m);
  }
  tr.boresight_error_rpy_deg = root.vector3("boresight_error_deg", Vector3::Zero());
  root.finish();
  return tr;
}

Trajectory loadTrajectory(const std::string& path) {
  return parseTrajectory(readTextFile(path, "trajectory file"), path);
}

}  // namespace sim
}  // namespace scanner
