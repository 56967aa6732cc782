// The simulated vehicle's path: where the vehicle (and through its mount the scanner) is at each
// time, read from a trajectory file (config/trajectories/*.yaml, docs/design.md, "Mobile
// mapping"). Two kinds: a straight line at a constant speed and attitude (`type: linear`), and
// waypoints with their times, interpolated smoothly (`type: waypoints`); either with the sway
// and the yaw wobble of a towed body. The mount (vehicle -> scanner_base) is the one the
// pipeline is told, and the file may set how far the true mount's angles differ from it (a
// boresight error). The simulator's truth; ROS-free.
#pragma once

#include <string>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {
namespace sim {

// A sinusoid of the given amplitude and period (seconds) that starts at zero; amplitude 0: none.
struct Wobble {
  double amplitude = 0.0;
  double period_s = 0.0;
  double at(double t_s) const;
};

struct Waypoint {
  double t_s = 0.0;                 // from the trajectory's start
  Point3 position = Point3::Zero();  // the vehicle's origin in the scene (odom) frame, metres
  Vector3 rpy_deg = Vector3::Zero();  // its roll, pitch, yaw (REP 103, Rz * Ry * Rx)
};

struct Trajectory {
  enum class Type { kLinear, kWaypoints };
  Type type = Type::kLinear;
  // linear: from start to end at speed_m_s, the vehicle's attitude fixed at rpy_deg.
  Point3 start = Point3::Zero(), end = Point3::Zero();
  double speed_m_s = 0.0;
  Vector3 rpy_deg = Vector3::Zero();
  // waypoints: at least two, their times increasing.
  std::vector<Waypoint> waypoints;
  // A towed body's motion about the path: sideways (metres, horizontal and across the path's
  // heading) and in yaw (degrees).
  Wobble sway_m, yaw_wobble_deg;
  // The mount the pipeline is told (vehicle_T_scanner_base) and how far the true one's angles
  // differ from it: true = nominal * R(boresight_error_rpy_deg).
  Rigid3 nominal_mount = Rigid3::Identity();
  Vector3 boresight_error_rpy_deg = Vector3::Zero();

  double durationS() const;
  // The vehicle's pose in the scene (odom_T_vehicle) at t seconds from the start, held at the
  // ends outside [0, durationS()].
  Rigid3 odomTVehicle(double t_s) const;
  Rigid3 trueMount() const;  // vehicle_T_scanner_base as the scanner really stands
  // The scanner's true pose: odomTVehicle(t) * trueMount().
  Rigid3 odomTScannerBase(double t_s) const;
};

// Parses a trajectory file strictly: an unknown key, a missing one, waypoints out of time order,
// a zero speed or a period of zero with an amplitude throw ConfigError naming the file and key.
Trajectory parseTrajectory(const std::string& yaml_text, const std::string& source);
Trajectory loadTrajectory(const std::string& path);

}  // namespace sim
}  // namespace scanner
