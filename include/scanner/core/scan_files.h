// The scans a surveyor brings, whatever wrote them: PLY (ascii or binary, other elements such as
// range grids passed over), PCD, and 3DTK's `.3d` scans (one `x y z` a line in centimetres, 3DTK's
// frame) with their `.pose` beside; the poses file register_scans reads and writes; the merged
// cloud with each point's scan index.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {

struct ScanFile {
  std::vector<Point3> points;  // metres
  // A pose the file carries (a 3DTK `.pose` beside a `.3d`): world_T_scan, metres.
  std::optional<Rigid3> own_pose;
  size_t dropped = 0;          // points left out: not finite, 3DTK's no-returns or clipping
  std::string format;          // "PLY", "PCD", "LAS", "3DTK"
};

// By the extension (.ply, .pcd, .las, .3d). Throws std::runtime_error naming the path and what is
// wrong (not a cloud, unreadable, an unknown extension).
ScanFile loadScanFile(const std::string& path);

// 3DTK's pose: the translation (cm) and the rotations about x, y and z (degrees) of a `.pose`
// file, applied as 3DTK's EulerToMatrix4 does: R = Rx(x) Ry(y) Rz(z), p = R p_scan + t, metres out.
Rigid3 poseFrom3dtk(const Vector3& translation_cm, const Vector3& rotation_deg);

struct NamedPose {
  std::string scan;  // the file name without its folder
  Rigid3 pose = Rigid3::Identity();
};

// POSES.yaml: `poses:` a list of {scan, translation: [x, y, z] (m), quaternion_xyzw}. Read
// strictly; throws ConfigError naming the file, the key and the line.
std::vector<NamedPose> loadScanPoses(const std::string& path);
void saveScanPoses(const std::string& path, const std::vector<NamedPose>& poses);

// Binary PLY: float x y z, int scan. Throws std::runtime_error naming the path when it cannot.
void saveMergedPly(const std::string& path, const std::vector<Point3>& points,
                   const std::vector<int32_t>& scan);

// The file name without its folder.
std::string baseName(const std::string& path);

}  // namespace scanner
