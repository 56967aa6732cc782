// Several scans of one object or site brought into one frame (rosrun scanner register_scans):
// every overlapping pair aligned by PCL's point-to-plane ICP (coarse to fine, a median-distance
// rejector), each pair's overlap, residual and pose covariance measured on its own
// correspondences, then a pose graph (Ceres) over the pairs so that loops close, the pairs
// aligned again from the graph's poses, and last every pair's matches refined at once. A scan
// without a starting pose is first placed by FPFH features (PCL's SampleConsensusPrerejective)
// against the others. A scan that cannot be registered (no overlap, or an overlap that fixes
// fewer than six directions, such as one flat wall or a corridor) is named with the reason and
// left out, never placed on a guess. PCL and Ceres stay inside
// the .cpp files; this header carries Eigen only.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "scanner/core/types.h"

namespace scanner {

struct RegistrationScan {
  std::string name;             // as the reports and the poses file name it
  std::vector<Point3> points;   // in the scan's own frame, metres
  std::optional<Rigid3> initial;  // fixed_T_scan, roughly; absent: found from features
};

struct RegistrationOptions {
  size_t fixed = 0;             // the scan that stays where it is
  double spacing_m = 0.0;       // the scans' point spacing; 0: measured (median nearest neighbour)
  double max_offset_m = 0.0;    // how far the starting poses may put a point from where it belongs;
                                // 0: a tenth of the scans' median extent
  double min_overlap = 0.15;    // fraction of the smaller scan near the other's surface for a pair
  double degenerate_ratio = 5e-3;  // a pair whose information's smallest eigenvalue (rotation
                                   // scaled by the overlap's size) is below this fraction of its
                                   // largest fixes fewer than six directions: not used (a
                                   // corridor's slide: 1.0e-3, 7.6e-3 from its true pose; the
                                   // bunny's and the tank's weakest pairs: 1.4e-2 and 0.23)
  size_t max_points = 10000;    // per scan in the fine alignment (chosen at random, fixed seed)
  int rounds = 2;               // pairwise alignment, then the graph: repeated
  // Then every used pair's correspondences refined at once, the scans' poses together, matched
  // again after each solve: at most this many times (0: the graph's poses are the answer).
  int joint_rounds = 8;
  // Called as the work goes: a stage's name, done, total (for a progress bar); from the pairs'
  // worker threads too, one call at a time.
  std::function<void(const std::string& stage, size_t done, size_t total)> progress;
};

struct PairRegistration {
  size_t a = 0, b = 0;
  Rigid3 a_T_b = Rigid3::Identity();
  double overlap = 0.0;          // fraction of the smaller scan's points matched on the other
  size_t correspondences = 0;    // the matched points within the last ICP gate (of a line scan:
                                 // those near the other's profiles), which the residual and the
                                 // covariance are of
  double rms_mm = 0.0;           // point-to-plane residuals of those points
  // Of a_T_b's left perturbation in a's frame: rotation (rad) then translation (m).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int observed_directions = 0;   // of 6: the information's eigenvalues above degenerate_ratio
  // The least observed direction: its eigenvalue as a fraction of the largest, and the direction
  // (rotation scaled by the overlap's size, then translation; unit length) in a's frame.
  double weakest_ratio = 0.0;
  Eigen::Matrix<double, 6, 1> weakest = Eigen::Matrix<double, 6, 1>::Zero();
  bool used = false;
  std::string why_not;           // when not used
};

struct ScanRegistrationResult {
  std::vector<Rigid3> poses;        // fixed_T_scan, per scan (the start for one not registered)
  std::vector<bool> registered;
  std::vector<std::string> why_not; // per scan: empty, or why it was left out
  std::vector<PairRegistration> pairs;  // every pair tried in the last round
  double spacing_m = 0.0;
  std::vector<std::string> log;
};

// The pair's least observed direction in words: a slide along an axis or a turn about one (the
// larger part of the unit direction), in a's frame, and its information as a fraction of the best
// observed one's, e.g. "a slide along [1.00, -0.00, -0.03] at 1.5e-03".
std::string weakestDirectionText(const PairRegistration& pair);

// Throws std::invalid_argument for fewer than two scans, an empty scan, a point that is not
// finite, or a fixed index out of range.
ScanRegistrationResult registerScans(const std::vector<RegistrationScan>& scans,
                                     const RegistrationOptions& options = {});

// A relative pose measured between two scans, with its information (inverse covariance, the
// convention of PairRegistration::covariance).
struct PoseGraphEdge {
  size_t a = 0, b = 0;
  Rigid3 a_T_b = Rigid3::Identity();
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

// The poses (fixed_T_scan) that best agree with every edge, the fixed one held (core/pose_graph.cpp).
std::vector<Rigid3> solvePoseGraph(std::vector<Rigid3> poses, const std::vector<PoseGraphEdge>& edges,
                                   size_t fixed);

// A point of scan b matched on scan a's surface: b's point and a's point with its normal, each in
// its own scan's frame; the distance along the normal is multiplied by the weight (1 / its sigma).
struct SurfaceMatch {
  size_t a = 0, b = 0;
  Vector3 p_b = Vector3::Zero();
  Vector3 q_a = Vector3::Zero();
  Vector3 n_a = Vector3::UnitZ();
  double weight = 1.0;
};

// The poses that put every matched point on its plane, all scans together (point-to-plane, a Huber
// loss at `huber` weighted distances), and agree with the edges, the fixed one held
// (core/pose_graph.cpp; solvePoseGraph is this without matches). A scan that nothing touches
// keeps its pose.
std::vector<Rigid3> solveSurfaceMatches(std::vector<Rigid3> poses,
                                        const std::vector<SurfaceMatch>& matches,
                                        const std::vector<PoseGraphEdge>& edges, size_t fixed,
                                        double huber = 2.0);

}  // namespace scanner
