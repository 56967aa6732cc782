// How well a measured cloud matches the scene it was scanned from. With the frames that made the
// cloud (scan_frames.h), each point is scored against what its camera saw: the surface that the
// camera ray through the point met first at the point's frame. A point on a surface the camera did
// not see there (a hidden board behind a block, a sheet decoded a line off) is on a wrong surface
// and an outlier, however near some true surface it lies. Without the frames each point is
// assigned to the object whose true surface is nearest, which such points fool. Per object (and
// per range bin) the distance statistics and the fraction of the visible surface that the cloud
// covers are reported. Everything is in scanner_base (docs/design.md, "Frames"), metres, unless a
// name says mm.
#pragma once

#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "scanner/core/scan_accumulator.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/types.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {

// Unsigned distance, metres, from p (scanner_base) to the true surface of the object: plane
// |n.(p - c)|, sphere ||p - c| - r|, box and capped cylinder |signed distance|, mesh the exact
// distance to the nearest triangle (brute force over the triangles: use SceneDistance for many
// points). A mesh without triangles is infinitely far.
double surfaceDistance(const SceneObject& object, const Point3& p);

// Exact distance, metres, from p to the triangle (a, b, c).
double pointTriangleDistance(const Point3& p, const Point3& a, const Point3& b, const Point3& c);

// The signed distance to one mesh, as a reference model is compared: the exact distance to its
// nearest triangle, positive on the side that triangle's normal (counter-clockwise winding)
// points to. Thread-safe for queries.
class MeshDistance {
 public:
  explicit MeshDistance(const Mesh& mesh);  // throws std::invalid_argument without triangles
  ~MeshDistance();
  MeshDistance(const MeshDistance&) = delete;
  MeshDistance& operator=(const MeshDistance&) = delete;

  // NaN when no triangle lies within max_distance_m.
  double signedDistance(const Point3& p, double max_distance_m) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct NearestSurface {
  int object = -1;  // index into Scene::objects; -1 when the scene has no surface
  double distance_m = std::numeric_limits<double>::infinity();
};

// Nearest-surface queries against a whole scene. Meshes are indexed once in a uniform grid of
// their triangles. Holds its own copy of the objects; thread-safe for queries.
class SceneDistance {
 public:
  explicit SceneDistance(const Scene& scene);
  ~SceneDistance();
  SceneDistance(const SceneDistance&) = delete;
  SceneDistance& operator=(const SceneDistance&) = delete;

  // The object whose surface is nearest to p, and that unsigned distance (ties: lowest index).
  NearestSurface nearest(const Point3& p) const;
  // Unsigned distance from p to object `index`'s surface (same values as surfaceDistance).
  double distance(int index, const Point3& p) const;
  size_t size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct EvaluationOptions {
  double outlier_mm = 10.0;          // points farther than this from their surface are outliers
  // Scored by what the camera saw: a point farther than this from the surface its camera ray met
  // first (along that surface's normal at the hit), and within it of some true surface, lies on
  // a surface the camera did not see there.
  double wrong_surface_mm = 3.0;
  // What a pixel saw is what lies within this of its centre (px): at an occluding edge a line's
  // centre falls a fraction of a pixel to either side of the edge (the board's line beside a
  // block, half hidden by it), and the surface beyond the edge is as much what its pixel saw.
  // A point off the surface its own ray met is on what its pixel saw when it lies within
  // wrong_surface_mm of where a ray this far to either side, in u or in v, met a surface (the
  // straight distance). A point whose own ray met nothing stays unseen. 0: the centre's ray
  // alone.
  double footprint_px = 0.5;
  bool coverage = true;              // with a rig, measure the coverage (it casts many rays)
  // Coverage (needs a rig): camera rays every coverage_pixel_step px at joint angles every
  // coverage_step_deg over a full turn; a visible sample is covered when a point of the same
  // object lies within coverage_radius_mm.
  double coverage_step_deg = 2.0;
  int coverage_pixel_step = 16;
  double coverage_radius_mm = 20.0;
  double coverage_voxel_mm = 10.0;   // visible samples are deduplicated on this grid, per object
  double visible_assign_mm = 1.0;    // a ray's hit belongs to the object within this distance
  double lit_tolerance_mm = 2.0;     // the projector apex sees a hit when nothing is nearer
                                     // than its distance minus this
  // Range bins (horizontal range from the joint axis, m): [0, e0), [e0, e1), ..., [en, inf).
  std::vector<double> bin_edges_m = {1.5, 2.75};
  std::vector<std::string> bin_labels = {"about 1 m", "about 2 m", "about 3.5 m"};
};

// Throws std::invalid_argument naming the option and its allowed range.
void validate(const EvaluationOptions& options);

struct DistanceStats {
  size_t points = 0;
  // mm; NaN when there are no points. p95 is the nearest-rank 95th percentile.
  double rms_mm = std::numeric_limits<double>::quiet_NaN();
  double mean_mm = std::numeric_limits<double>::quiet_NaN();
  double p95_mm = std::numeric_limits<double>::quiet_NaN();
  double max_mm = std::numeric_limits<double>::quiet_NaN();
};

// The statistics of distances given in metres (the vector is reordered).
DistanceStats distanceStats(std::vector<float>* distances_m);

struct ObjectStats {
  int index = -1;          // into Scene::objects
  std::string name;        // the scene's name, or the label when it has none
  std::string type;        // plane | box | sphere | cylinder | mesh
  bool is_plane = false;
  DistanceStats distance;  // of the points assigned to it
  // Median horizontal distance sqrt(x^2 + y^2) of its points from the joint axis, m; NaN when it
  // has no points.
  double range_m = std::numeric_limits<double>::quiet_NaN();
  // Visible surface samples (voxels) and how many of them the cloud covers; coverage is their
  // ratio, NaN without a rig or when nothing of it is visible.
  size_t visible_samples = 0;
  size_t covered_samples = 0;
  double coverage = std::numeric_limits<double>::quiet_NaN();
  // Scored by what the camera saw: points whose camera saw this object but which lie on another
  // surface (or another part of this one), and their share of all the points seen on it
  // (distance.points + wrong_surface); NaN when none were.
  size_t wrong_surface = 0;
  double wrong_surface_percent = std::numeric_limits<double>::quiet_NaN();
};

struct RangeBinStats {
  std::string label;
  double min_range_m = 0.0;
  double max_range_m = std::numeric_limits<double>::infinity();
  // Non-plane objects whose range lies in the bin (an object without points by the horizontal
  // range of its centre), and their points pooled.
  std::vector<int> objects;
  DistanceStats distance;
};

// What became of a point in the evaluation: the object it was scored on (>= 0), or one of these.
enum PointVerdict : int {
  kOutlier = -1,       // farther than outlier_mm from its surface
  kNonFinite = -2,     // NaN or infinite coordinates, skipped
  kWrongSurface = -3,  // on a surface its camera did not see there (scored by what it saw)
  kUnseen = -4,        // its camera ray meets nothing, or the point is outside the image
};

struct ScanEvaluation {
  EvaluationOptions options;
  bool has_coverage = false;     // a rig was given and options.coverage set
  bool scored_by_sight = false;  // frames were given: scored against what the camera saw
  size_t total_points = 0;       // finite points of the cloud
  size_t non_finite_points = 0;  // NaN or infinite coordinates, skipped
  // Outliers: farther than outlier_mm from their surface, on a wrong surface, or unseen.
  size_t outliers = 0;
  double outlier_percent = 0.0;  // of total_points
  size_t wrong_surface = 0;      // of the outliers, those on a wrong surface
  size_t unseen = 0;             // of the outliers, those no camera ray of their frame saw
  // Per cloud point, the object it was scored on or its PointVerdict.
  std::vector<int> verdicts;
  DistanceStats inliers;         // all assigned points pooled
  std::vector<ObjectStats> objects;  // one per scene object, in scene order
  std::vector<RangeBinStats> bins;
};

// Visible surface of the scene as the camera sees it over a full turn of the joint, kept only
// where the projector's apex (rig.lasers[0]) sees it too, assigned to objects and deduplicated on
// the coverage voxel grid: one list of scanner_base samples per scene object. Parallel over
// angles. Throws std::invalid_argument when the rig has no laser or the scene has more than 1023
// objects.
std::vector<std::vector<Point3>> visibleSurface(const Scene& scene, const RigConfig& rig,
                                                const SceneDistance& distance,
                                                const EvaluationOptions& options);

// A mobile scan (docs/design.md, "Mobile mapping"): the cloud is in the scene's frame (odom), and
// its frames were placed where the navigation put the scanner's base. Scoring by sight then
// takes each point's pixel from where it was placed (placed: the cloud's trajectory file) and
// traces that pixel's ray from where the base truly stood (truth: the simulator's
// base_truth.csv), so a point is scored by the surface its camera truly saw, and the
// navigation's error is part of its own. Each frame's pose in each is the one of its time
// (within 0.1 ms).
struct MovingBase {
  std::vector<PathPose> placed;  // world_T_base the cloud was made with
  std::vector<PathPose> truth;   // world_T_base as it truly was
};

// Evaluates a cloud (scanner_base) against the scene. rig may be null: no coverage and no
// scoring by sight. frames (the cloud's frames file, loadFrames) may be null: each point is then
// scored against the nearest surface. With them each point is traced by its time field to its
// frame, and its camera ray at that frame's joint angle (the rig's camera, which is the truth in
// the simulator) to the surface it met first. Parallel over points, frames and angles. Throws
// std::invalid_argument on invalid options, more than 1023 objects, frames without a rig, or a
// point whose time matches no frame (the frames file is not this cloud's). moving (with frames):
// a mobile scan, see MovingBase; a frame missing from either path throws, naming it.
ScanEvaluation evaluateScan(const Scene& scene, const RigConfig* rig,
                            const std::vector<ScanPoint>& cloud, const EvaluationOptions& options,
                            const std::vector<PlacedFrame>* frames = nullptr,
                            const MovingBase* moving = nullptr);

// A JSON document: parameters, totals, outliers, objects, bins. NaN becomes null.
std::string toJson(const ScanEvaluation& evaluation);
// Aligned text tables for a terminal: objects, range bins, outliers and parameters.
std::string toTable(const ScanEvaluation& evaluation);

// The scene file's type name of an object type ("plane", "box", ...).
// A block standing on a board, measured from the points that fell on it, as the coded-projector
// paper measures its test blocks.
struct BlockMeasurement {
  size_t points = 0;        // within tolerance of the block's surface
  double length_m = 0.0;    // the points' extent along the block's longest edge
  double width_m = 0.0;     // on the face towards the camera, along its shorter edge
  double depth_m = 0.0;     // from that face to the board, along the block's axis towards it
  bool has_depth = false;   // the board was seen beside the block
};

// Measures `block` (a box) from points in scanner_base: the points within tolerance_m of its
// surface; its depth against the points on `board` (any object) within 30 mm of the block's
// outline. Throws std::invalid_argument when block is not a box.
BlockMeasurement measureBlock(const SceneObject& block, const SceneObject& board,
                              const std::vector<Point3>& points, double tolerance_m = 0.003);

std::string typeName(SceneObject::Type type);

}  // namespace sim
}  // namespace scanner
