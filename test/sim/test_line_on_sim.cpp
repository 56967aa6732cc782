// Line centres on simulated frames against the renderer's ground truth (issue 3, "Accuracy,
// measured": simulated frames). The truth is independent of the rendered image: the laser's
// sheet traced from the projector's side onto the scene (Renderer::laserLineOnScene), projected
// into the camera where the camera sees it, as render_frame --overlay draws it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/geometry.h"
#include "scanner/core/line_extraction.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {
namespace {

// The projected truth of one laser: a polyline of densely spaced pixels where the camera sees
// the sheet on the scene, broken where the line is hidden or jumps (an occlusion edge).
class TruthPolyline {
 public:
  TruthPolyline(const Renderer& renderer, double joint_angle_rad, int laser_id, int samples) {
    const CameraModel& camera = renderer.camera();
    bool previous_visible = false;
    for (const Point3& p : renderer.laserLineOnScene(joint_angle_rad, laser_id, samples)) {
      const auto px = camera.project(p);
      bool visible = px && camera.inImage(*px);
      if (visible) {
        // Visible when the pixel's own ray reaches this point and nothing nearer.
        const Ray ray = camera.pixelToRay(*px);
        const auto t = renderer.firstHit(joint_angle_rad, ray);
        visible = t && *t >= (p - ray.origin).norm() - 1e-4;
      }
      if (visible) {
        if (previous_visible && (*px - pixels_.back()).norm() < kMaxStepPx) {
          addSegment(pixels_.size() - 1);
        }
        pixels_.push_back(*px);
      }
      previous_visible = visible;
    }
  }

  const std::vector<Pixel>& pixels() const { return pixels_; }
  size_t segments() const { return segments_.size(); }

  // Distance of p from the nearest truth segment, px (infinity when none is within a cell).
  double distance(const Pixel& p) const {
    double best = std::numeric_limits<double>::infinity();
    const int cx = cell(p.x()), cy = cell(p.y());
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const auto it = grid_.find(key(cx + dx, cy + dy));
        if (it == grid_.end()) continue;
        for (size_t s : it->second) best = std::min(best, segmentDistance(p, s));
      }
    }
    return best;
  }

 private:
  static constexpr double kMaxStepPx = 2.0;  // longer steps cross a hidden part
  static constexpr double kCellPx = 8.0;

  static int cell(double x) { return static_cast<int>(std::floor(x / kCellPx)); }
  static int64_t key(int x, int y) { return (static_cast<int64_t>(y) << 32) ^ (x & 0xffffffffLL); }

  void addSegment(size_t first) {
    const size_t s = segments_.size();
    segments_.push_back(first);
    const Pixel mid = 0.5 * (pixels_[first] + pixels_.back());
    grid_[key(cell(mid.x()), cell(mid.y()))].push_back(s);
  }

  double segmentDistance(const Pixel& p, size_t s) const {
    const Pixel& a = pixels_[segments_[s]];
    const Pixel& b = pixels_[segments_[s] + 1];
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
    return (a + t * ab - p).norm();
  }

  std::vector<Pixel> pixels_;
  std::vector<size_t> segments_;  // index of each segment's first pixel
  std::unordered_map<int64_t, std::vector<size_t>> grid_;
};

struct SimFigures {
  size_t centres = 0, judged = 0, false_centres = 0;
  double rms_px = 0, max_px = 0, completeness = 0, median_width_px = 0;
};

class LineOnSimTest : public ::testing::Test {
 protected:
  static constexpr double kJointAngleRad = 0.3;
  static constexpr double kFalsePx = 2.0;     // as for the synthetic stripes
  static constexpr double kMarginPx = 8.0;    // image border excluded from RMS, completeness

  void SetUp() override {
    rig_ = loadRig(SCANNER_SOURCE_DIR "/config/sim_rig.yaml");
    // The central 960 x 600 pixels: the same optics, a quarter of the rays.
    rig_.camera.cx -= 0.5 * (rig_.camera.width - 960);
    rig_.camera.cy -= 0.5 * (rig_.camera.height - 600);
    rig_.camera.width = 960;
    rig_.camera.height = 600;
    scene_.medium = Medium();  // clear water
    scene_.medium.backscatter = 0.02;
    scene_.ambient = Rgb(0.02, 0.03, 0.04);
  }

  // A plane 1.8 m ahead on the optical axis, turned 25 degrees about the camera's x and 15
  // about its y axis, so that range and the stripe's width vary along both lines.
  void addTiltedPlane() {
    const Rigid3 base_T_camera = rotationAboutZ(kJointAngleRad) * rig_.rotor_T_camera;
    const Vector3 normal_camera =
        (Eigen::AngleAxisd(degToRad(25), Vector3::UnitX()) *
         Eigen::AngleAxisd(degToRad(15), Vector3::UnitY()) * Vector3(0, 0, -1))
            .normalized();
    SceneObject o;
    o.type = SceneObject::Type::kPlane;
    o.label = "tilted plane";
    o.center = base_T_camera * Point3(0, 0, 1.8);
    o.normal = base_T_camera.linear() * normal_camera;
    o.albedo = Rgb(0.5, 0.5, 0.5);
    scene_.objects.push_back(o);
  }

  // The extractor's options for these frames: green, and sigma_px 1.2 for a stripe whose
  // Gaussian sigma is about 1 px (printed as the median width).
  static LineExtractorOptions options() {
    LineExtractorOptions o;
    o.segmentation.color = LaserColor::kGreen;
    o.steger.sigma_px = 1.2;
    return o;
  }

  // Renders laser `laser_id` (bgr8, with or without sensor noise), extracts its centres and
  // judges them against the traced truth: RMS and completeness away from the image border
  // (where the filters see replicated pixels), false centres over the whole frame.
  SimFigures measure(int laser_id, bool noise, const LineExtractorOptions& options) const {
    const Renderer renderer(scene_, rig_);
    FrameSpec frame;
    frame.joint_angle_rad = kJointAngleRad;
    frame.lasers_on = {laser_id};
    const cv::Mat image = renderer.render(frame, PixelFormat::kBgr8, 11, noise);
    const LineDetections detections = LineExtractor(options).extract(image, "bgr8");
    const TruthPolyline truth(renderer, kJointAngleRad, laser_id, 40000);
    EXPECT_GT(truth.segments(), 500u) << "the traced line should cross the cropped view";

    const double w = rig_.camera.width, h = rig_.camera.height;
    auto interior = [&](const Pixel& p) {
      return p.x() >= kMarginPx && p.y() >= kMarginPx && p.x() <= w - 1 - kMarginPx &&
             p.y() <= h - 1 - kMarginPx;
    };
    SimFigures f;
    std::vector<Pixel> good;
    std::vector<float> widths;
    double sum2 = 0;
    for (const LinePolyline& line : detections.lines) {
      for (const LinePoint& p : line.points) {
        ++f.centres;
        const Pixel px(p.u, p.v);
        const double d = truth.distance(px);
        if (!(d <= kFalsePx)) {
          ++f.false_centres;
          continue;
        }
        good.push_back(px);
        if (!interior(px)) continue;
        widths.push_back(p.width);
        ++f.judged;
        sum2 += d * d;
        f.max_px = std::max(f.max_px, d);
      }
    }
    if (f.judged) f.rms_px = std::sqrt(sum2 / f.judged);
    if (!widths.empty()) {
      std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
      f.median_width_px = widths[widths.size() / 2];
    }
    // Completeness: the truth pixels away from the border with a true centre within 1 px.
    size_t inside = 0, found = 0;
    for (const Pixel& t : truth.pixels()) {
      if (!interior(t)) continue;
      ++inside;
      for (const Pixel& g : good) {
        if ((g - t).squaredNorm() <= 1.0) {
          ++found;
          break;
        }
      }
    }
    f.completeness = inside ? double(found) / inside : 0.0;
    std::printf("[ measure  ] sim frame, laser %d, %s, sigma_px %.2f: %zu centres, RMS %.4f px, "
                "max %.3f px, completeness %.4f, false %.4f %%, median width %.2f px\n",
                laser_id, noise ? "sensor noise" : "no noise", options.steger.sigma_px, f.centres,
                f.rms_px,
                f.max_px, f.completeness, 100.0 * f.false_centres / std::max<size_t>(f.centres, 1),
                f.median_width_px);
    return f;
  }

  RigConfig rig_;
  Scene scene_;
};

// Both lasers of the cross-line projector on a tilted plane in clear water: the centres lie on
// the traced truth to well under a tenth of a pixel, nearly all of the line is found, and no
// centre lies off it.
TEST_F(LineOnSimTest, CentresOnTiltedPlaneMatchTracedTruth) {
  addTiltedPlane();
  for (int laser_id : {0, 1}) {
    for (bool noise : {false, true}) {
      const SimFigures f = measure(laser_id, noise, options());
      EXPECT_GT(f.centres, 400u);
      EXPECT_LT(f.rms_px, 0.05) << "laser " << laser_id << (noise ? " with noise" : "");
      EXPECT_GT(f.completeness, 0.95) << "laser " << laser_id;
      EXPECT_LT(double(f.false_centres), 0.01 * f.centres) << "laser " << laser_id;
      EXPECT_GT(f.median_width_px, 0.5);
      EXPECT_LT(f.median_width_px, 2.5);
    }
  }
}

// The default tank scene (objects at several ranges, the floor, occlusions) at one joint angle,
// in the full-size camera. Part of the line falls on the far floor, where its signal is below
// 20 grey levels: the thresholds are lowered for it, as a user would for this scene.
TEST_F(LineOnSimTest, CentresOnTankSceneMatchTracedTruth) {
  rig_ = loadRig(SCANNER_SOURCE_DIR "/config/sim_rig.yaml");
  scene_ = loadScene(SCANNER_SOURCE_DIR "/config/scenes/tank_clear.yaml");
  LineExtractorOptions o = options();
  o.segmentation.min_signal = 8.0;
  o.steger.min_strength = 1.0;
  const SimFigures f = measure(0, true, o);
  EXPECT_GT(f.centres, 300u);
  EXPECT_LT(f.rms_px, 0.1);
  EXPECT_GT(f.completeness, 0.9);
  EXPECT_LT(double(f.false_centres), 0.01 * f.centres);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
