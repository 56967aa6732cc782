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

// A mobile scan's trajectory file beside its cloud: NAME.trajectory.csv, CSV with a comment line,
// the header `time_s,x,y,z,qx,qy,qz,qw` and one pose per row (world_T_base; the simulator's
// vehicle_truth.csv has the same layout, odom_T_vehicle).
std::string trajectoryPathFor(const std::string& cloud_path);
// Throw std::runtime_error naming the file (and for loadPoses the line and what is wrong).
void savePoses(const std::string& path, const std::vector<PathPose>& poses,
               const std::string& comment);
std::vector<PathPose> loadPoses(const std::string& path);
// The pose of a path (sorted by time) at time_s, within 0.1 ms (a trajectory file's times and a
// frame's agree to that); null when it has none.
constexpr double kPathTimeTolerance_s = 1e-4;
const PathPose* poseAtTime(const std::vector<PathPose>& sorted_path, double time_s);
// The file's header line and one row (with its newline), for a writer that streams.
const char* poseFileHeader();
std::string poseFileRow(const PathPose& pose);

}  // namespace scanner
