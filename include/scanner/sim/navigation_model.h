// What a vehicle's navigation (a DVL-aided INS) reports of the simulated path: its pose dead-
// reckoned from the true motion with the errors such a system has, each set in a file
// (config/navigation/*.yaml): the velocity read a fraction too fast or slow, a heading bias and
// a random walk in heading and in position, and the latency with which each sample arrives. The
// estimate starts where the vehicle truly starts. ROS-free: the simulator publishes its samples.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scanner/core/types.h"
#include "scanner/sim/trajectory.h"

namespace scanner {
namespace sim {

struct NavigationErrors {
  double rate_hz = 50.0;                 // samples a second
  double velocity_scale_error = 0.0;     // 0.02: the velocity reads 2 % high
  double heading_bias_deg = 0.0;         // added to the true heading, and turning the velocity
  double heading_walk_deg_per_sqrt_s = 0.0;  // random walk of the heading error
  double position_walk_m_per_sqrt_s = 0.0;   // random walk of the position, each axis
  double latency_s = 0.0;                // a sample arrives this long after its time
  double time_offset_s = 0.0;            // and is stamped this much later than its time (the
                                         // navigation's clock ahead of the camera's)
  uint64_t seed = 1;                     // of the random walks
  // Faults of the stream, for the pipeline's handling of bad navigation (`faults:` in the file;
  // times from the trajectory's start; a negative time: none).
  struct Faults {
    double start_s = -1.0;              // nothing is published before (starts after the camera)
    double stop_s = -1.0;               // nothing is published after (stops)
    double dropout_from_s = -1.0, dropout_to_s = -1.0;  // nothing in between (a gap)
    double jump_at_s = -1.0;            // from here on the position is off by jump_m
    Vector3 jump_m = Vector3::Zero();
    double backwards_at_s = -1.0;       // the sample here is stamped backwards_by_s earlier
    double backwards_by_s = 0.3;
    // Whether the sample of time t is published, and the stamp and position it carries.
    bool published(double t_s) const;
  } faults;
};

// Strict: an unknown key, a negative spread or a rate out of (0, 1000] Hz throws ConfigError.
NavigationErrors parseNavigationErrors(const std::string& yaml_text, const std::string& source);
NavigationErrors loadNavigationErrors(const std::string& path);

struct NavigationSample {
  double t_s = 0.0;                      // the time it describes, from the trajectory's start
  Rigid3 odom_T_vehicle = Rigid3::Identity();
  Vector3 velocity_m_s = Vector3::Zero();  // in odom, as the navigation reads it
};

// Every sample over the trajectory's duration, at the errors' rate: dead reckoning of the true
// displacement between samples, scaled and turned by the heading error, plus the position walk.
std::vector<NavigationSample> navigationSamples(const Trajectory& truth,
                                                const NavigationErrors& errors);

}  // namespace sim
}  // namespace scanner
