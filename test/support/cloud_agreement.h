// How far two clouds of the same points in the same order lie apart: the largest difference of
// any coordinate, metres (a LAS file's points agree with the original to half its 0.1 mm scale).
// Header-only.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "scanner/core/scan_cloud.h"

namespace scanner {
namespace test_support {

// Infinity when the clouds differ in size.
inline double largestCoordinateDifference(const std::vector<ScanPoint>& a,
                                          const std::vector<ScanPoint>& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max({worst, std::abs(double{a[i].x} - b[i].x), std::abs(double{a[i].y} - b[i].y),
                      std::abs(double{a[i].z} - b[i].z)});
  }
  return worst;
}

}  // namespace test_support
}  // namespace scanner
