// A scan against a reference cloud (another scan of the same scene, a survey): per point the
// signed distance to the reference's surface there, a plane fitted to the reference's
// neighbours (not the nearest point, whose distance is mostly the reference's spacing), and the
// statistics a surveyor quotes; optionally the scan first moved onto the reference by ICP. PCL
// does the work inside the .cpp (a kd-tree, Generalized-ICP); this header keeps it out of its
// includers.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/types.h"

namespace scanner {

struct CloudComparisonOptions {
  int neighbours = 12;            // reference points a local plane is fitted to (at least)
  double max_gap_m = 0.02;        // a scan point whose foot on the reference's local plane is
                                  // farther than this from the nearest reference point has no
                                  // reference there (not covered): not scored
  double max_distance_m = 0.2;    // nor one farther than this from every reference point
  double max_flatness = 0.1;      // smallest / middle eigenvalue of the neighbours' scatter: a
                                  // reference not flat at that scale (an edge) is not scored
  double min_spread = 0.05;       // middle / largest: below, the neighbours lie along one line
                                  // (a scan's line): four times as many are taken, up to 16 x
};

struct ComparisonStatistics {
  size_t points = 0;        // scored
  double mean_mm = 0, rms_mm = 0, median_abs_mm = 0, p95_abs_mm = 0;
  // Fractions of the scored points whose |distance| is below 5 mm, 1 cm, 2 cm and 5 cm.
  double below_5mm = 0, below_1cm = 0, below_2cm = 0, below_5cm = 0;
};

struct CloudComparison {
  // Per scan point: the signed distance (m; positive on the side the reference saw it from, when
  // its viewpoints are given, else along a normal pointing up or towards +x); NaN when not scored.
  std::vector<float> distance_m;
  size_t not_covered = 0;  // no reference there (max_gap_m, max_distance_m)
  size_t at_edges = 0;     // the reference is not flat there, or only one line of it
  ComparisonStatistics all;
};

// The reference's points with, optionally, where each was seen from (for the distance's sign).
struct ReferenceCloud {
  std::vector<Point3> points;
  std::vector<Point3> viewpoints;  // empty, one for all, or one per point
};

// Throws std::invalid_argument for an empty reference or impossible options.
CloudComparison compareToReference(const std::vector<Point3>& scan, const ReferenceCloud& reference,
                                   const CloudComparisonOptions& options = {});

// The statistics of some of the distances (NaN ones skipped).
ComparisonStatistics comparisonStatistics(const std::vector<float>& distance_m);

struct IcpOptions {
  double max_correspondence_m = 0.05;
  int max_iterations = 60;
  size_t max_points = 60000;  // of the scan and of the reference, chosen at random (fixed seed)
};

struct IcpResult {
  Rigid3 reference_T_scan = Rigid3::Identity();  // moves the scan onto the reference
  bool converged = false;
  double fitness_mm = 0;  // RMS of the matched pairs' distances at the end
};

// Generalized-ICP of the scan onto the reference from `initial`.
IcpResult alignToReference(const std::vector<Point3>& scan, const std::vector<Point3>& reference,
                           const Rigid3& initial = Rigid3::Identity(),
                           const IcpOptions& options = {});

}  // namespace scanner
