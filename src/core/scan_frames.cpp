#include "scanner/core/scan_frames.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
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

std::vector<PlacedFrame> loadFrames(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error("cannot read the frames file '" + path +
                             "'; the accumulator saves it beside the cloud (NAME.frames.csv)");
  }
  std::vector<PlacedFrame> frames;
  std::string line;
  int number = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    const auto fail = [&](const std::string& what) {
      return std::runtime_error("frames file '" + path + "' line " + std::to_string(number) +
                                ": " + what);
    };
    if (!header) {
      if (line != kHeader) throw fail(std::string("the header must be '") + kHeader + "'");
      header = true;
      continue;
    }
    double v[10];
    std::istringstream fields(line);
    std::string field;
    int n = 0;
    while (std::getline(fields, field, ',')) {
      if (n == 10) throw fail("more than 10 fields");
      char* end = nullptr;
      v[n] = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0' || !std::isfinite(v[n])) {
        throw fail("field " + std::to_string(n + 1) + " ('" + field + "') is not a finite number");
      }
      ++n;
    }
    if (n != 10) throw fail("10 fields expected, " + std::to_string(n) + " found");
    if (v[2] < 0 || v[2] != std::floor(v[2])) throw fail("points must be a whole number >= 0");
    const Eigen::Quaterniond q(v[9], v[6], v[7], v[8]);
    if (std::abs(q.norm() - 1.0) > 1e-6) throw fail("the quaternion is not of unit length");
    PlacedFrame f;
    f.time_s = v[0];
    f.joint_angle_rad = v[1];
    f.points = static_cast<uint32_t>(v[2]);
    f.base_T_camera = Rigid3::Identity();
    f.base_T_camera.linear() = q.toRotationMatrix();
    f.base_T_camera.translation() = Eigen::Vector3d(v[3], v[4], v[5]);
    frames.push_back(f);
  }
  if (!header) throw std::runtime_error("frames file '" + path + "' has no header line");
  return frames;
}

}  // namespace scanner
