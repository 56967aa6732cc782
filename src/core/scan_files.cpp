#include "scanner/core/scan_files.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

#include "scanner/core/geometry.h"
#include "scanner/core/las_file.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {

// core/pcd_reading.cpp: PCL's reader, kept to its own file.
std::vector<Point3> loadPcdPoints(const std::string& path, size_t* dropped);

namespace {

std::string lowerExtension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// 3DTK's clipping beside its scans (config.ini: `min=48`, `max=3276`, centimetres), if any.
void clipping3dtk(const std::filesystem::path& folder, double* min_cm, double* max_cm) {
  std::ifstream in(folder / "config.ini");
  std::string line;
  while (std::getline(in, line)) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq);
    key.erase(std::remove_if(key.begin(), key.end(), ::isspace), key.end());
    std::istringstream value(line.substr(eq + 1));
    double v = 0.0;
    if (!(value >> v)) continue;
    if (key == "min") *min_cm = v;
    if (key == "max") *max_cm = v;
  }
}

ScanFile load3dtk(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open scan '" + path + "': " + std::strerror(errno));
  ScanFile f;
  f.format = "3DTK";
  const std::filesystem::path file(path);
  double min_cm = 0.0, max_cm = 3276.0;  // 3276.7 cm is 3DTK's mark of a missing return
  clipping3dtk(file.parent_path(), &min_cm, &max_cm);
  std::string line;
  size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream s(line);
    double x, y, z;
    if (!(s >> x >> y >> z)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      throw std::runtime_error("scan '" + path + "' line " + std::to_string(number) +
                               " is not 'x y z' in centimetres (3DTK's .3d format): '" +
                               line.substr(0, 60) + "'");
    }
    const Vector3 p(x, y, z);
    const double range = p.norm();
    if (!p.allFinite() || range < min_cm || range > max_cm) {
      ++f.dropped;
      continue;
    }
    f.points.push_back(p / 100.0);
  }
  // Its pose beside it: scanNNN.pose.
  std::filesystem::path pose_path = file;
  pose_path.replace_extension(".pose");
  std::ifstream pose(pose_path);
  if (pose) {
    double v[6];
    for (double& x : v) {
      if (!(pose >> x)) {
        throw std::runtime_error("pose '" + pose_path.string() + "' is not two lines of three "
                                 "numbers (x y z in cm, then rotations about x y z in degrees)");
      }
    }
    f.own_pose = poseFrom3dtk(Vector3(v[0], v[1], v[2]), Vector3(v[3], v[4], v[5]));
  }
  return f;
}

}  // namespace

Rigid3 poseFrom3dtk(const Vector3& translation_cm, const Vector3& rotation_deg) {
  Rigid3 t = Rigid3::Identity();
  t.linear() = (Eigen::AngleAxisd(degToRad(rotation_deg.x()), Vector3::UnitX()) *
                Eigen::AngleAxisd(degToRad(rotation_deg.y()), Vector3::UnitY()) *
                Eigen::AngleAxisd(degToRad(rotation_deg.z()), Vector3::UnitZ()))
                   .toRotationMatrix();
  t.translation() = translation_cm / 100.0;
  return t;
}

ScanFile loadScanFile(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error("scan '" + path + "' does not exist or is not a file");
  }
  const std::string ext = lowerExtension(path);
  ScanFile f;
  // The finite points of a cloud; the others counted as dropped.
  auto keepFinite = [&f](const std::vector<ScanPoint>& cloud) {
    for (const ScanPoint& p : cloud) {
      const Point3 q(p.x, p.y, p.z);
      if (q.allFinite()) {
        f.points.push_back(q);
      } else {
        ++f.dropped;
      }
    }
  };
  if (ext == ".ply") {
    f.format = "PLY";
    keepFinite(loadPly(path));
  } else if (ext == ".pcd") {
    f.format = "PCD";
    f.points = loadPcdPoints(path, &f.dropped);
  } else if (ext == ".las") {
    f.format = "LAS";
    keepFinite(loadLas(path));
  } else if (ext == ".3d") {
    f = load3dtk(path);
  } else {
    throw std::runtime_error("scan '" + path + "': unknown extension '" + ext +
                             "'; give a .ply, .pcd, .las or 3DTK .3d scan");
  }
  return f;
}

std::string baseName(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

std::vector<NamedPose> loadScanPoses(const std::string& path) {
  StrictMap root(parseYaml(readTextFile(path, "poses file"), path), path, "");
  std::vector<NamedPose> out;
  for (StrictMap& m : root.listOfMaps("poses")) {
    NamedPose p;
    p.scan = m.text("scan");
    p.pose.translation() = m.vector3("translation");
    const std::vector<double> q = m.numbers("quaternion_xyzw", 4);
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    if (std::abs(quat.norm() - 1.0) > 1e-3) {
      m.fail("quaternion_xyzw", "must be a unit quaternion (its norm is " +
                                    std::to_string(quat.norm()) + ")");
    }
    p.pose.linear() = quat.normalized().toRotationMatrix();
    m.finish();
    for (const NamedPose& before : out) {
      if (before.scan == p.scan) m.fail("scan", "'" + p.scan + "' is given twice");
    }
    out.push_back(p);
  }
  root.finish();
  return out;
}

void saveScanPoses(const std::string& path, const std::vector<NamedPose>& poses) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write poses '" + path + "': " + std::strerror(errno));
  out << "# fixed_T_scan: p = R p_scan + t, metres, in the fixed scan's frame (register_scans)\n"
      << "poses:\n" << std::setprecision(10);
  for (const NamedPose& p : poses) {
    const Eigen::Quaterniond q(p.pose.linear());
    const Vector3 t = p.pose.translation();
    out << "  - scan: " << p.scan << "\n"
        << "    translation: [" << t.x() << ", " << t.y() << ", " << t.z() << "]\n"
        << "    quaternion_xyzw: [" << q.x() << ", " << q.y() << ", " << q.z() << ", " << q.w()
        << "]\n";
  }
  if (!out) throw std::runtime_error("cannot write poses '" + path + "'");
}

void saveMergedPly(const std::string& path, const std::vector<Point3>& points,
                   const std::vector<int32_t>& scan) {
  if (points.size() != scan.size()) throw std::invalid_argument("saveMergedPly: sizes differ");
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write cloud '" + path + "': " + std::strerror(errno));
  out << "ply\nformat binary_little_endian 1.0\ncomment register_scans: the scans in one frame\n"
      << "element vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty int scan\nend_header\n";
  for (size_t i = 0; i < points.size(); ++i) {
    const float xyz[3] = {static_cast<float>(points[i].x()), static_cast<float>(points[i].y()),
                          static_cast<float>(points[i].z())};
    out.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
    out.write(reinterpret_cast<const char*>(&scan[i]), sizeof(int32_t));
  }
  if (!out) throw std::runtime_error("cannot write cloud '" + path + "'");
}

}  // namespace scanner
