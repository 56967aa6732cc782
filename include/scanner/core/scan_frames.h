// The frames file saved beside a cloud: one line per frame that went into it (PlacedFrame), so
// that every point can be traced to the frame it came from by its time field, and with the
// frame's joint angle and pose to the camera ray it was measured on. scan_eval reads it to score
// each point against the surface its camera saw. ROS-free.
//
// CSV, a comment line, a header and one row per frame:
//   # scanner frames of scan.ply: ...
//   time_s,joint_angle_rad,points,x,y,z,qx,qy,qz,qw
// time_s is the points' time field (seconds, written to the last digit), the pose is
// base_T_camera (metres, unit quaternion).
#pragma once

#include <string>
#include <vector>

#include "scanner/core/scan_accumulator.h"

namespace scanner {

// The frames file of a cloud: the same name ending .frames.csv (scan.ply: scan.frames.csv).
std::string framesPathFor(const std::string& cloud_path);

// Writes the file (the folder must exist). Throws std::runtime_error naming the file.
void saveFrames(const std::string& path, const std::vector<PlacedFrame>& frames,
                const std::string& cloud_name);

// Reads a file saveFrames wrote. Throws std::runtime_error naming the file, the line and what is
// wrong with it.
std::vector<PlacedFrame> loadFrames(const std::string& path);

}  // namespace scanner
