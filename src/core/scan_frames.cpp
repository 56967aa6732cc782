#include "scanner/core/scan_frames.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>

namespace scanner {

namespace {
constexpr const char* kHeader = "time_s,joint_angle_rad,points,x,y,z,qx,qy,qz,qw";
}  // namespace

std::string framesPathFor(const std::string& cloud_path) {
  std::filesystem::path p(cloud_path);
  p.replace_extension(".frames.csv");
  return p.string();
}

void saveFrames(const std::string& path, const std::vector<PlacedFrame>& frames,
                const std::string& cloud_name) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write the frames file '" + path + "'");
  out << "# scanner frames of " << cloud_name
      << ": one row per frame in the cloud; time_s is its points' time field, the pose "
         "base_T_camera\n"
      << kHeader << "\n";
  char row[512];
  for (const PlacedFrame& f : frames) {
    const Eigen::Vector3d t = f.base_T_camera.translation();
    const Eigen::Quaterniond q(f.base_T_camera.linear());
    std::snprintf(row, sizeof(row), "%.17g,%.17g,%u,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  f.time_s, f.joint_angle_rad, f.points, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
                  q.w());
    out << row;
  }
  out.flush();
  if (!out) throw std::runtime_error("could not write the frames file '" + path + "' (disk full?)");
}

namespace {

// The numeric rows of a CSV file with comment lines and the given header, each checked to have
// `count` finite fields; `row` gets each with a function making an error that names the line.
using RowError = std::function<std::runtime_error(const std::string&)>;
void readRows(const std::string& path, const std::string& what, const std::string& missing_hint,
              const char* header_text, int count,
              const std::function<void(const double*, const RowError&)>& row) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read the " + what + " '" + path + "'" + missing_hint);
  std::string line;
  int number = 0;
  bool header = false;
  std::vector<double> v(static_cast<size_t>(count));
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    const RowError fail = [&](const std::string& problem) {
      return std::runtime_error(what + " '" + path + "' line " + std::to_string(number) + ": " +
                                problem);
    };
    if (!header) {
      if (line != header_text) throw fail(std::string("the header must be '") + header_text + "'");
      header = true;
      continue;
    }
    std::istringstream fields(line);
    std::string field;
    int n = 0;
    while (std::getline(fields, field, ',')) {
      if (n == count) throw fail("more than " + std::to_string(count) + " fields");
      char* end = nullptr;
      v[static_cast<size_t>(n)] = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0' || !std::isfinite(v[static_cast<size_t>(n)])) {
        throw fail("field " + std::to_string(n + 1) + " ('" + field + "') is not a finite number");
      }
      ++n;
    }
    if (n != count) {
      throw fail(std::to_string(count) + " fields expected, " + std::to_string(n) + " found");
    }
    row(v.data(), fail);
  }
  if (!header) throw std::runtime_error(what + " '" + path + "' has no header line");
}

// A pose from x y z qx qy qz qw.
Rigid3 poseFromFields(const double* v, const RowError& fail) {
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (std::abs(q.norm() - 1.0) > 1e-6) throw fail("the quaternion is not of unit length");
  Rigid3 pose = Rigid3::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return pose;
}

constexpr const char* kPoseHeader = "time_s,x,y,z,qx,qy,qz,qw";

}  // namespace

std::vector<PlacedFrame> loadFrames(const std::string& path) {
  std::vector<PlacedFrame> frames;
  readRows(path, "frames file",
           "; the accumulator saves it beside the cloud (NAME.frames.csv)", kHeader, 10,
           [&](const double* v, const RowError& fail) {
             if (v[2] < 0 || v[2] != std::floor(v[2])) {
               throw fail("points must be a whole number >= 0");
             }
             PlacedFrame f;
             f.time_s = v[0];
             f.joint_angle_rad = v[1];
             f.points = static_cast<uint32_t>(v[2]);
             f.base_T_camera = poseFromFields(v + 3, fail);
             frames.push_back(f);
           });
  return frames;
}

std::string trajectoryPathFor(const std::string& cloud_path) {
  std::filesystem::path p(cloud_path);
  p.replace_extension(".trajectory.csv");
  return p.string();
}

void savePoses(const std::string& path, const std::vector<PathPose>& poses,
               const std::string& comment) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write the trajectory file '" + path + "'");
  out << "# " << comment << "\n" << kPoseHeader << "\n";
  for (const PathPose& p : poses) out << poseFileRow(p);
  out.flush();
  if (!out) {
    throw std::runtime_error("could not write the trajectory file '" + path + "' (disk full?)");
  }
}

const char* poseFileHeader() { return kPoseHeader; }

const PathPose* poseAtTime(const std::vector<PathPose>& path, double t) {
  const auto it = std::lower_bound(path.begin(), path.end(), t - kPathTimeTolerance_s,
                                   [](const PathPose& p, double v) { return p.time_s < v; });
  if (it == path.end() || std::abs(it->time_s - t) > kPathTimeTolerance_s) return nullptr;
  return &*it;
}

std::string poseFileRow(const PathPose& pose) {
  const Eigen::Vector3d t = pose.world_T_base.translation();
  const Eigen::Quaterniond q(pose.world_T_base.linear());
  char row[400];
  std::snprintf(row, sizeof(row), "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                pose.time_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return row;
}

std::vector<PathPose> loadPoses(const std::string& path) {
  std::vector<PathPose> poses;
  readRows(path, "trajectory file", "", kPoseHeader, 8,
           [&](const double* v, const RowError& fail) {
             poses.push_back({v[0], poseFromFields(v + 1, fail)});
           });
  return poses;
}

}  // namespace scanner
