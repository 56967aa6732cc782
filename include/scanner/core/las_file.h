// LAS 1.4, the exchange format of survey software (Qimera, CARIS, CloudCompare, PDAL, LAStools):
// the scanner's points as point data record format 6 with three extra bytes attributes. ROS-free,
// PCL-free.
//
// What goes where (README, "Survey formats"):
//   X Y Z           the point, metres, stored as integers of 0.1 mm (scale 0.0001) from an offset
//                   of whole metres below the cloud's minimum
//   intensity       the ridge strength (8-bit grey levels / px^2) times 256, at most 65535
//   GPS time        the middle of the frame's exposure: adjusted standard GPS time (GPS seconds
//                   less 10^9, global encoding bit 0 set) when the scan's clock is a wall clock
//                   (ROS time after 2001); otherwise the scan's own seconds (simulated time), bit 0
//                   clear
//   point source ID the laser (sheet) id; user data the quality times 255
//   return 1 of 1, classification 0 (never classified)
//   extra bytes     ridge_strength (float), quality (float), laser_id (int32): the exact values
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "scanner/core/scan_cloud.h"

namespace scanner {

// The header fields a reader checks first.
struct LasHeader {
  int version_major = 0, version_minor = 0;
  int point_format = 0;
  int record_length = 0;
  uint16_t global_encoding = 0;
  uint64_t points = 0;
  uint32_t legacy_points = 0;
  std::array<double, 3> scale{}, offset{}, min{}, max{};
  uint32_t offset_to_points = 0;
  uint32_t vlrs = 0;
};

// Writes the points as LAS 1.4, point format 6. Throws std::runtime_error naming the path when it
// cannot be written, or when the cloud spans more than the format's integers hold at 0.1 mm
// (214 km), or a point is not finite.
void saveLas(const std::string& path, const std::vector<ScanPoint>& points);

// Reads a LAS 1.2 to 1.4 file of point format 0 to 10: x y z, and the scanner's fields from the
// extra bytes saveLas writes when present, else from intensity / 256, user data / 255, the point
// source id and the GPS time. Throws std::runtime_error naming the path and the problem.
std::vector<ScanPoint> loadLas(const std::string& path);
LasHeader readLasHeader(const std::string& path);

}  // namespace scanner
