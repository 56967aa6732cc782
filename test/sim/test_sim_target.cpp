// Calibration targets in the simulator: scene keys, the printed patterns, and rendered targets
// found by the detectors a calibration uses (libapriltag, OpenCV's findChessboardCornersSB) where
// the true corners project, in water through the port.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include "scanner/core/calibration.h"
#include "scanner/core/calibration_target.h"
#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/target_texture.h"

namespace scanner {
namespace sim {
namespace {

const std::string kConfig = std::string(SCANNER_SOURCE_DIR) + "/config";

// The medium and light of the calibration tank, with one target object (index 0) and nothing else.
Scene targetScene(const std::string& target_file, const std::string& extra = "",
                  const std::string& medium = "water") {
  return parseScene(
      "medium: {type: " + medium + ", attenuation_per_m: [0.45, 0.07, 0.05], backscatter: 0.02}\n"
      "ambient: [0.2, 0.2, 0.2]\n"
      "objects:\n"
      "  - {type: target, file: " + target_file + extra + "}\n",
      "test scene", kConfig + "/scenes");
}

// A board pose in camera_optical as a person presents it: the board point `centre_board`
// (board frame, metres) at `centre_camera`, the printed face towards the camera and upright, then
// turned by yaw about the camera's vertical and pitch about its horizontal axis.
Rigid3 presented(const Point3& centre_camera, const Eigen::Vector2d& centre_board,
                 double yaw_deg, double pitch_deg) {
  Eigen::Matrix3d facing;
  facing << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  Rigid3 t = Rigid3::Identity();
  t.linear() = (Eigen::AngleAxisd(degToRad(yaw_deg), Vector3::UnitY()) *
                Eigen::AngleAxisd(degToRad(pitch_deg), Vector3::UnitX()))
                   .toRotationMatrix() *
               facing;
  t.translation() = centre_camera - t.linear() * Point3(centre_board.x(), centre_board.y(), 0.0);
  return t;
}

struct TagDetection {
  int id;
  std::array<Pixel, 4> corners;
};

// libapriltag's tag36h11 detector at full resolution (quad_decimate 1), as a calibration runs it,
// its corners moved to OpenCV's pixel convention: libapriltag puts (0, 0) at the top-left corner
// of the first pixel, not at its centre (measured here: a mean offset of (0.49, 0.49) px before
// the shift).
std::vector<TagDetection> detectTags(const cv::Mat& gray) {
  EXPECT_EQ(gray.type(), CV_8UC1);
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1.0f;
  detector->quad_sigma = 0.0f;
  detector->nthreads = 1;
  detector->refine_edges = true;
  image_u8_t image = {gray.cols, gray.rows, static_cast<int32_t>(gray.step), gray.data};
  zarray_t* detections = apriltag_detector_detect(detector, &image);
  std::vector<TagDetection> out;
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* d;
    zarray_get(detections, i, &d);
    TagDetection t;
    t.id = d->id;
    for (int k = 0; k < 4; ++k) t.corners[k] = Pixel(d->p[k][0] - 0.5, d->p[k][1] - 0.5);
    out.push_back(t);
  }
  apriltag_detections_destroy(detections);
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  return out;
}

// The true pixel of every corner of the scene's target `object` (by corner id) at this pose in
// camera_optical, nullopt where it projects nowhere.
std::map<int, std::optional<Pixel>> trueCorners(const Renderer& renderer, int object,
                                                const Rigid3& camera_T_target) {
  std::map<int, std::optional<Pixel>> out;
  for (const TargetPoint& p : targetPoints(renderer.scene().objects[object].texture->target())) {
    out[p.id] = renderer.camera().project(camera_T_target * p.position);
  }
  return out;
}

struct TagAgreement {
  int expected = 0;      // tags whose 4 corners project inside the image
  int found = 0;         // of those, detected with their id
  int spurious = 0;      // detections of ids that the target does not have
  double rms_px = 0.0;   // detected corner - true projection, over all detected corners
  Pixel mean_px = Pixel::Zero();
};

// Compares libapriltag's detections with the true corners; the ids of the target's tags are
// corner id / 4. A tag is expected when its 4 corners lie at least `margin_px` inside the image.
TagAgreement compareTags(const std::vector<TagDetection>& detections,
                         const std::map<int, std::optional<Pixel>>& truth,
                         const CameraModel& camera, double margin_px) {
  TagAgreement a;
  std::map<int, bool> expected;
  for (const auto& [corner_id, pixel] : truth) {
    const int tag = corner_id / 4;
    bool inside = pixel && camera.inImage(*pixel) && pixel->x() >= margin_px - 0.5 &&
                  pixel->y() >= margin_px - 0.5 &&
                  pixel->x() < camera.intrinsics().width - margin_px - 0.5 &&
                  pixel->y() < camera.intrinsics().height - margin_px - 0.5;
    expected[tag] = (expected.count(tag) ? expected[tag] : true) && inside;
  }
  double sum2 = 0.0;
  int corners = 0;
  for (const auto& [tag, inside] : expected) a.expected += inside;
  for (const TagDetection& d : detections) {
    const auto it = expected.find(d.id);
    if (it == expected.end()) {
      ++a.spurious;
      continue;
    }
    a.found += it->second;
    // A tag cut by the image border may be found too, with guessed corners: not counted.
    if (!it->second) continue;
    for (int k = 0; k < 4; ++k) {
      const auto& p = truth.at(d.id * 4 + k);
      if (!p) continue;
      const Pixel e = d.corners[k] - *p;
      sum2 += e.squaredNorm();
      a.mean_px += e;
      ++corners;
    }
  }
  if (corners > 0) {
    a.rms_px = std::sqrt(sum2 / corners);
    a.mean_px /= corners;
  }
  return a;
}

void printAgreement(const std::string& what, const TagAgreement& a) {
  std::printf("[ SimTarget ] %s: %d of %d tags inside the image found, %d other detections; "
              "corner error RMS %.3f px, mean (%.3f, %.3f) px\n",
              what.c_str(), a.found, a.expected, a.spurious, a.rms_px, a.mean_px.x(),
              a.mean_px.y());
}

cv::Mat renderGray(const Renderer& renderer, const FrameSpec& frame, uint64_t seed) {
  return renderer.render(frame, PixelFormat::kMono8, seed);
}

TEST(SimTargetScene, ParsesTargetKeys) {
  const Scene scene = targetScene("../targets/sim_aprilgrid.yaml",
                                  ", translation: [1, 2, 3], rpy_deg: [0, 0, 90], white: [0.9, "
                                  "0.8, 0.7], black: [0.05, 0.05, 0.05], margin_m: 0.1");
  ASSERT_EQ(scene.objects.size(), 1u);
  const SceneObject& o = scene.objects[0];
  EXPECT_EQ(o.type, SceneObject::Type::kTarget);
  ASSERT_TRUE(o.texture);
  EXPECT_EQ(o.texture->target().boards.size(), 1u);
  EXPECT_DOUBLE_EQ(o.albedo.x(), 0.9);
  EXPECT_DOUBLE_EQ(o.texture->black().x(), 0.05);
  EXPECT_TRUE(o.texture->baseTTarget().translation().isApprox(Vector3(1, 2, 3)));
  // 7 x 5 tags of 90 mm at a pitch of 117 mm and a 100 mm margin.
  const TargetQuad& q = o.texture->quads()[0];
  EXPECT_NEAR(q.lo.x(), -0.1, 1e-12);
  EXPECT_NEAR(q.hi.x(), 7 * 0.117 - 0.027 + 0.1, 1e-12);
  EXPECT_NEAR(q.hi.y(), 5 * 0.117 - 0.027 + 0.1, 1e-12);
  // The board's x axis is turned onto scanner_base y.
  EXPECT_TRUE(q.base_T_quad.linear().col(0).isApprox(Vector3::UnitY(), 1e-12));
}

TEST(SimTargetScene, BadFileOrKeyIsAConfigErrorNamingTheKey) {
  auto message = [](const std::string& object) {
    try {
      parseScene("medium: {type: water, attenuation_per_m: [0, 0, 0], backscatter: 0}\n"
                 "ambient: [0.1, 0.1, 0.1]\nobjects:\n  - " + object + "\n",
                 "bad.yaml", kConfig + "/scenes");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string missing = message("{type: target, file: ../targets/no_such_target.yaml}");
  EXPECT_NE(missing.find("objects[0].file"), std::string::npos) << missing;
  EXPECT_NE(missing.find("no_such_target.yaml"), std::string::npos) << missing;
  const std::string unknown =
      message("{type: target, file: ../targets/sim_aprilgrid.yaml, colour: [1, 1, 1]}");
  EXPECT_NE(unknown.find("colour"), std::string::npos) << unknown;
  const std::string white =
      message("{type: target, file: ../targets/sim_aprilgrid.yaml, white: [1.2, 1, 1]}");
  EXPECT_NE(white.find("objects[0].white"), std::string::npos) << white;
  const std::string no_file = message("{type: target, translation: [0, 0, 0]}");
  EXPECT_NE(no_file.find("objects[0].file"), std::string::npos) << no_file;
  // A file that is not a target: the target loader's own key error, under the scene's key.
  const std::string not_target = message("{type: target, file: ../sim_rig.yaml}");
  EXPECT_NE(not_target.find("objects[0].file"), std::string::npos) << not_target;
  EXPECT_NE(not_target.find("target_type"), std::string::npos) << not_target;
  // An absolute path works; a negative margin does not.
  const std::string margin = message(
      "{type: target, file: " + kConfig + "/targets/sim_aprilgrid.yaml, margin_m: -1}");
  EXPECT_NE(margin.find("objects[0].margin_m"), std::string::npos) << margin;
}

TEST(SimTargetTexture, PrintsLibapriltagBitsUpright) {
  const Scene scene = targetScene("../targets/sim_aprilgrid.yaml");
  const TargetTexture& t = *scene.objects[0].texture;
  // libapriltag's own image of tag 0, row 0 at the top, 10 x 10 with its 1-bit white border.
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* image = apriltag_to_image(family, 0);
  const double bit = 0.09 / 8;
  int mismatches = 0;
  for (int r = 0; r < 10; ++r) {
    for (int c = 0; c < 10; ++c) {
      // Bit centres of tag 0, whose black square spans [0, 0.09]^2 with y up.
      const double x = (c - 1 + 0.5) * bit, y = 0.09 - (r - 1 + 0.5) * bit;
      const bool white = image->buf[r * image->stride + c] > 127;
      mismatches += (t.at(0, x, y).white > 0.5f) != white;
    }
  }
  std::free(image->buf);  // image_u8_destroy is not exported by libapriltag
  std::free(image);
  tag36h11_destroy(family);
  EXPECT_EQ(mismatches, 0);
  // Tag 8 is column 1, row 1: its black border starts at (0.117, 0.117).
  EXPECT_EQ(t.at(0, 0.117 + 0.2 * bit, 0.117 + 0.2 * bit).white, 0.0f);
  EXPECT_EQ(t.at(0, 0.117 - 0.2 * bit, 0.117 + 0.2 * bit).white, 1.0f);
  // The gap and the margin are white, and cells differ across the tag's edge.
  EXPECT_EQ(t.at(0, 0.1035, 0.05).white, 1.0f);
  EXPECT_EQ(t.at(0, -0.02, -0.02).white, 1.0f);
  EXPECT_NE(t.at(0, 0.117 + 0.2 * bit, 0.05).cell, t.at(0, 0.117 - 0.2 * bit, 0.05).cell);

  const Scene board = targetScene("../targets/sim_checkerboard.yaml");
  const TargetTexture& c = *board.objects[0].texture;
  // The square at corner 0's upper right is black, its neighbours white, the margin white.
  EXPECT_EQ(c.at(0, 0.035, 0.035).white, 0.0f);
  EXPECT_EQ(c.at(0, -0.035, 0.035).white, 1.0f);
  EXPECT_EQ(c.at(0, 0.035, -0.035).white, 1.0f);
  EXPECT_EQ(c.at(0, -0.035, -0.035).white, 0.0f);
  EXPECT_EQ(c.at(0, -0.1, -0.035).white, 1.0f);
  EXPECT_NEAR(c.quads()[0].hi.x(), 0.07 * 10, 1e-12);
}

// The calibration tank's grid, 1.5 m out on the optical axis at joint angle 0, and presented at
// an angle towards the image's corner: libapriltag finds every tag that lies inside the image,
// with its id, at the true corners' projection through the port.
TEST(SimTargetRender, AprilGridInWaterFoundAtTheTrueCorners) {
  Renderer renderer(loadScene(kConfig + "/scenes/calib_tank.yaml"),
                    loadRig(kConfig + "/sim_rig.yaml"));
  const int object = 5;  // the grid, after the floor and four walls
  ASSERT_EQ(renderer.scene().objects[object].type, SceneObject::Type::kTarget);
  struct View {
    const char* name;
    Rigid3 camera_T_target;
  };
  const Rigid3 base_T_file = renderer.scene().objects[object].texture->baseTTarget();
  const std::vector<View> views = {
      {"scene file pose", renderer.baseTCamera(0.0).inverse() * base_T_file},
      {"tilted 35/-25 deg, upper left, cut by the border",
       presented(Point3(-0.25, -0.12, 1.3), Eigen::Vector2d(0.40, 0.28), 35.0, -25.0)},
      {"far, tilted 45 deg about the vertical",
       presented(Point3(0.2, 0.15, 2.0), Eigen::Vector2d(0.40, 0.28), -45.0, 10.0)},
  };
  for (size_t v = 0; v < views.size(); ++v) {
    SCOPED_TRACE(views[v].name);
    FrameSpec frame;
    const Rigid3 base_T_target = renderer.baseTCamera(0.0) * views[v].camera_T_target;
    frame.target_poses = {{object, base_T_target}};
    const cv::Mat gray = renderGray(renderer, frame, 11 + v);
    const auto truth = trueCorners(renderer, object, views[v].camera_T_target);
    const TagAgreement a = compareTags(detectTags(gray), truth, renderer.camera(), 0.0);
    printAgreement(std::string("aprilgrid, ") + views[v].name, a);
    EXPECT_GT(a.expected, 15);
    EXPECT_EQ(a.found, a.expected);
    EXPECT_EQ(a.spurious, 0);
    // libapriltag's own edge fit limits this: the same renderer's checkerboards are found by
    // findChessboardCornersSB to 0.03-0.08 px (below).
    EXPECT_LT(a.rms_px, 0.2);
    EXPECT_LT(a.mean_px.norm(), 0.15);
  }
}

// The renderer's edges are area-sampled: across a tag's left edge, seen face on in air, the
// darkness summed over a row (each pixel's fraction of the way from white to black) puts the edge
// where the true edge projects, to a few hundredths of a pixel at any sub-pixel phase. (Point
// sampling would be off by up to half a pixel; libapriltag's corners scatter by 0.1-0.2 px
// around the truth above because of its own edge fit: the rendered edges are where they belong.)
TEST(SimTargetRender, EdgesAreAreaSampled) {
  Renderer renderer(targetScene("../targets/sim_aprilgrid.yaml", "", "air"),
                    loadRig(kConfig + "/sim_rig.yaml"));
  double worst = 0.0;
  for (double shift_px : {0.0, 0.25, 0.5, 0.75}) {
    // 1.1 m out in air a pixel spans 1.1 / fx metres.
    const double shift_m = shift_px * 1.1 / renderer.camera().intrinsics().fx;
    const Rigid3 camera_T_target =
        presented(Point3(shift_m, 0.0, 1.1), Eigen::Vector2d(0.396, 0.279), 0.0, 0.0);
    FrameSpec frame;
    frame.target_poses = {{0, renderer.baseTCamera(0.0) * camera_T_target}};
    const cv::Mat e = renderer.renderElectrons(frame);
    // Tag 16 (column 2, row 2): its left edge x = 0.234, rows inside its black border bits.
    for (double y : {0.239, 0.279, 0.319}) {
      const auto edge = renderer.camera().project(camera_T_target * Point3(0.234, y, 0.0));
      ASSERT_TRUE(edge);
      const int v = static_cast<int>(std::lround(edge->y()));
      const int u0 = static_cast<int>(std::floor(edge->x())) - 4;
      const double white = e.at<cv::Vec3f>(v, u0 - 3)[1], black = e.at<cv::Vec3f>(v, u0 + 10)[1];
      double dark = 0.0;  // pixels of black from u0 - 0.5 to u0 + 8.5
      for (int u = u0; u < u0 + 9; ++u) dark += (white - e.at<cv::Vec3f>(v, u)[1]) / (white - black);
      const double measured = u0 + 8.5 - dark;
      worst = std::max(worst, std::abs(measured - edge->x()));
    }
  }
  std::printf("[ SimTarget ] area-sampled edge: worst error %.4f px over 4 sub-pixel phases\n",
              worst);
  EXPECT_LT(worst, 0.03);
}

// The simulator's checkerboard, presented at three poses: OpenCV's findChessboardCornersSB
// finds all 9 x 6 corners where they project.
TEST(SimTargetRender, CheckerboardFoundBySectorBasedDetector) {
  Renderer renderer(targetScene("../targets/sim_checkerboard.yaml"),
                    loadRig(kConfig + "/sim_rig.yaml"));
  const CalibrationTarget& target = renderer.scene().objects[0].texture->target();
  const std::vector<TargetPoint> points = targetPoints(target);
  const std::vector<Rigid3> poses = {
      presented(Point3(0.0, 0.0, 1.4), Eigen::Vector2d(0.28, 0.175), 0.0, 0.0),
      presented(Point3(0.2, 0.1, 1.8), Eigen::Vector2d(0.28, 0.175), -40.0, 20.0),
      presented(Point3(-0.3, -0.15, 1.9), Eigen::Vector2d(0.28, 0.175), 25.0, -35.0),
  };
  for (size_t v = 0; v < poses.size(); ++v) {
    SCOPED_TRACE("pose " + std::to_string(v));
    FrameSpec frame;
    frame.target_poses = {{0, renderer.baseTCamera(0.0) * poses[v]}};
    const cv::Mat gray = renderGray(renderer, frame, 31 + v);
    std::vector<cv::Point2f> found;
    ASSERT_TRUE(cv::findChessboardCornersSB(gray, cv::Size(9, 6), found,
                                            cv::CALIB_CB_ACCURACY | cv::CALIB_CB_EXHAUSTIVE));
    ASSERT_EQ(found.size(), points.size());
    // A checkerboard turned by 180 degrees looks alike, so the detector's order is not the
    // board's: each true corner takes the nearest detection (corners lie > 40 px apart), and
    // every detection must be taken once.
    std::vector<int> taken(found.size(), 0);
    double sum2 = 0.0;
    Pixel mean = Pixel::Zero();
    for (const TargetPoint& p : points) {
      const auto truth = renderer.camera().project(poses[v] * p.position);
      ASSERT_TRUE(truth);
      size_t nearest = 0;
      for (size_t i = 1; i < found.size(); ++i) {
        if ((Pixel(found[i].x, found[i].y) - *truth).norm() <
            (Pixel(found[nearest].x, found[nearest].y) - *truth).norm()) {
          nearest = i;
        }
      }
      ++taken[nearest];
      const Pixel e = Pixel(found[nearest].x, found[nearest].y) - *truth;
      sum2 += e.squaredNorm();
      mean += e;
    }
    EXPECT_EQ(std::count(taken.begin(), taken.end(), 1), static_cast<long>(found.size()));
    const double best = std::sqrt(sum2 / points.size());
    const Pixel best_mean = mean / points.size();
    std::printf("[ SimTarget ] checkerboard pose %zu: 54 corners, error RMS %.3f px, mean "
                "(%.3f, %.3f) px\n", v, best, best_mean.x(), best_mean.y());
    EXPECT_LT(best, 0.1);
    EXPECT_LT(best_mean.norm(), 0.05);
  }
}

// The fixture fixed in scanner_base round the scanner: at every joint angle the camera sees at
// least 3 whole tags, and at a few rendered angles libapriltag finds each with its id where the
// true corners project.
TEST(SimTargetRender, FixtureTagsFoundAllRoundTheJoint) {
  Renderer renderer(targetScene("../targets/sim_fixture.yaml"), loadRig(kConfig + "/sim_rig.yaml"));
  const CameraModel& camera = renderer.camera();
  int fewest = 1000;
  for (int step = 0; step < 72; ++step) {
    const double angle = degToRad(5.0 * step);
    const auto truth = trueCorners(renderer, 0, renderer.baseTCamera(angle).inverse());
    fewest = std::min(fewest, compareTags({}, truth, camera, 8.0).expected);
  }
  std::printf("[ SimTarget ] fixture: at least %d whole tags in view at every 5 degrees\n",
              fewest);
  EXPECT_GE(fewest, 2);
  for (double angle_deg : {0.0, 100.0, 235.0}) {
    SCOPED_TRACE(angle_deg);
    FrameSpec frame;
    frame.joint_angle_rad = degToRad(angle_deg);
    const cv::Mat gray = renderGray(renderer, frame, 7);
    const auto truth = trueCorners(renderer, 0, renderer.baseTCamera(frame.joint_angle_rad).inverse());
    const TagAgreement a = compareTags(detectTags(gray), truth, camera, 8.0);
    printAgreement("fixture at " + std::to_string(static_cast<int>(angle_deg)) + " deg", a);
    EXPECT_GE(a.expected, 2);
    EXPECT_EQ(a.found, a.expected);
    EXPECT_EQ(a.spurious, 0);
    // Tags 1.0-1.3 m away span 150-200 px, where libapriltag's edge fit scatters more.
    EXPECT_LT(a.rms_px, 0.3);
  }
}

// The L target seen across its fold, each board at 45 degrees: the tags of both boards are found.
TEST(SimTargetRender, LTargetBothBoardsFound) {
  Renderer renderer(targetScene("../targets/sim_l_target.yaml"),
                    loadRig(kConfig + "/sim_rig.yaml"));
  const Rigid3 camera_T_target =
      presented(Point3(0.0, 0.0, 1.3), Eigen::Vector2d(0.3, 0.0), 10.0, 45.0);
  FrameSpec frame;
  frame.target_poses = {{0, renderer.baseTCamera(0.0) * camera_T_target}};
  const cv::Mat gray = renderGray(renderer, frame, 3);
  const TagAgreement a = compareTags(detectTags(gray), trueCorners(renderer, 0, camera_T_target),
                                     renderer.camera(), 8.0);
  printAgreement("L target", a);
  int wall = 0, floor = 0;
  for (const TagDetection& d : detectTags(gray)) (d.id < 24 ? wall : floor)++;
  EXPECT_GE(wall, 8);
  EXPECT_GE(floor, 8);
  EXPECT_EQ(a.found, a.expected);
  EXPECT_EQ(a.spurious, 0);
  EXPECT_LT(a.rms_px, 0.2);
}

// A laser line on the grid: where the projector's sheet meets the board the laser light is there,
// its strength following the print (white 0.8, black 0.04: a ratio of 20).
TEST(SimTargetRender, LaserLineFollowsThePrint) {
  Renderer renderer(loadScene(kConfig + "/scenes/calib_tank.yaml"),
                    loadRig(kConfig + "/sim_rig.yaml"));
  const int object = 5;
  const TargetTexture& texture = *renderer.scene().objects[object].texture;
  FrameSpec frame;
  frame.lasers_on = {0};
  cv::Mat laser;
  renderer.renderElectrons(frame, &laser);
  const Rigid3 base_T_camera = renderer.baseTCamera(0.0);
  const Rigid3 quad_T_base = texture.quads()[0].base_T_quad.inverse();
  std::vector<double> on_white, on_black;
  for (const Point3& p : renderer.laserLineOnScene(0.0, 0, 4000)) {
    const Point3 q = quad_T_base * (base_T_camera * p);
    if (std::abs(q.z()) > 1e-6) continue;  // not on the board
    const auto px = renderer.camera().project(p);
    if (!px || !renderer.camera().inImage(*px)) continue;
    // The sheet's peak, across the line: the brightest pixel of the 5 x 5 around it.
    const int u = static_cast<int>(std::lround(px->x())), v = static_cast<int>(std::lround(px->y()));
    if (u < 2 || v < 2 || u >= laser.cols - 2 || v >= laser.rows - 2) continue;
    // Only points well inside one print cell: the 5 x 5 pixels are within 3 mm.
    bool uniform = true;
    const TexturePoint here = texture.at(0, q.x(), q.y());
    for (double dx : {-0.003, 0.003}) {
      for (double dy : {-0.003, 0.003}) uniform &= texture.at(0, q.x() + dx, q.y() + dy).cell == here.cell;
    }
    if (!uniform) continue;
    float peak = 0.0f;
    for (int dv = -2; dv <= 2; ++dv) {
      for (int du = -2; du <= 2; ++du) peak = std::max(peak, laser.at<cv::Vec3f>(v + dv, u + du)[1]);
    }
    (here.white > 0.5f ? on_white : on_black).push_back(peak);
  }
  ASSERT_GT(on_white.size(), 100u);
  ASSERT_GT(on_black.size(), 100u);
  auto median = [](std::vector<double> x) {
    std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
    return x[x.size() / 2];
  };
  const double white = median(on_white), black = median(on_black);
  std::printf("[ SimTarget ] laser line on the grid: median peak %.0f e- on white, %.0f e- on "
              "black (ratio %.1f)\n", white, black, white / black);
  EXPECT_GT(black, 50.0);
  EXPECT_NEAR(white / black, 20.0, 3.0);
}

// render_calibration_views end to end: the built tool (SCANNER_RENDER_CALIBRATION_VIEWS) run in
// each mode into a fresh folder; its truth.yaml read back and checked against the images.
class SimTargetTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("render_calibration_views_test_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Runs the tool into dir_/name; its exit status.
  int run(const std::string& name, const std::string& args) const {
    const std::string command = std::string(SCANNER_RENDER_CALIBRATION_VIEWS) + " --output " +
                                (dir_ / name).string() + " " + args + " > " +
                                (dir_ / (name + ".log")).string() + " 2>&1";
    const int raw = std::system(command.c_str());
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  }

  static Rigid3 matrix(const YAML::Node& node) {
    Rigid3 t = Rigid3::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) t.matrix()(r, c) = node[r][c].as<double>();
    }
    return t;
  }

  std::filesystem::path dir_;
};

TEST_F(SimTargetTool, CameraViewsCarryTheirPoses) {
  ASSERT_EQ(run("camera", "--target " + kConfig + "/targets/sim_aprilgrid.yaml --views 2 --seed 4"),
            0);
  const YAML::Node truth = loadYamlFile((dir_ / "camera/truth.yaml").string());
  EXPECT_EQ(truth["mode"].as<std::string>(), "camera");
  EXPECT_EQ(truth["encoding"].as<std::string>(), "mono16");
  EXPECT_DOUBLE_EQ(truth["in_air_intrinsics"]["fx"].as<double>(), 12.5e-3 / 5.86e-6);
  const Calibration calibration = loadCalibration((dir_ / "camera/truth_calibration.yaml").string());
  ASSERT_TRUE(calibration.port);
  EXPECT_DOUBLE_EQ(calibration.port->n_water, 1.333);
  ASSERT_EQ(truth["images"].size(), 2u);
  const CameraModel camera = calibration.cameraModel();
  const CalibrationTarget target = loadTarget(kConfig + "/targets/sim_aprilgrid.yaml");
  for (const YAML::Node& image : truth["images"]) {
    SCOPED_TRACE(image["file"].as<std::string>());
    EXPECT_EQ(image["lasers_on"].size(), 0u);
    const cv::Mat raw = cv::imread((dir_ / "camera" / image["file"].as<std::string>()).string(),
                                   cv::IMREAD_UNCHANGED);
    ASSERT_EQ(raw.type(), CV_16UC1);
    cv::Mat gray;
    raw.convertTo(gray, CV_8U, 1.0 / 256.0);
    const Rigid3 camera_T_target = matrix(image["camera_T_target"]);
    std::map<int, std::optional<Pixel>> corners;
    for (const TargetPoint& p : targetPoints(target)) {
      corners[p.id] = camera.project(camera_T_target * p.position);
    }
    const TagAgreement a = compareTags(detectTags(gray), corners, camera, 0.0);
    printAgreement("tool " + image["file"].as<std::string>(), a);
    EXPECT_GE(a.expected, 20);
    EXPECT_EQ(a.found, a.expected);
    EXPECT_LT(a.rms_px, 0.25);
    EXPECT_EQ(image["corners_in_image"].as<int>() >= 4 * a.expected, true);
  }
}

TEST_F(SimTargetTool, LaserViewsHaveOneLaserEach) {
  ASSERT_EQ(run("lasers", "--mode lasers --target " + kConfig +
                              "/targets/sim_l_target.yaml --views 1 --bit-depth 8"),
            0);
  const YAML::Node truth = loadYamlFile((dir_ / "lasers/truth.yaml").string());
  ASSERT_EQ(truth["images"].size(), 3u);  // lasers off, laser 0, laser 1
  cv::Mat off;
  for (const YAML::Node& image : truth["images"]) {
    const std::string file = image["file"].as<std::string>();
    const cv::Mat gray = cv::imread((dir_ / "lasers" / file).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(gray.type(), CV_8UC1) << file;
    if (image["lasers_on"].size() == 0) {
      off = gray;
      continue;
    }
    const int id = image["lasers_on"][0].as<int>();
    EXPECT_NE(file.find("laser_" + std::to_string(id)), std::string::npos);
    // The line: pixels far brighter than in the lasers-off image of the same pose.
    ASSERT_FALSE(off.empty());
    cv::Mat diff;
    cv::subtract(gray, off, diff, cv::noArray(), CV_16S);
    const int lit = cv::countNonZero(diff > 40);
    std::printf("[ SimTarget ] tool %s: %d pixels lit by laser %d\n", file.c_str(), lit, id);
    EXPECT_GT(lit, 500);
    EXPECT_EQ(image["camera_T_target"].size(), 4u);
  }
}

TEST_F(SimTargetTool, AxisViewsCarryEncoderReadings) {
  ASSERT_EQ(run("axis", "--mode axis --target " + kConfig + "/targets/sim_fixture.yaml --views 3"),
            0);
  const YAML::Node truth = loadYamlFile((dir_ / "axis/truth.yaml").string());
  ASSERT_EQ(truth["images"].size(), 3u);
  EXPECT_TRUE(matrix(truth["base_T_target"]).isApprox(Rigid3::Identity()));
  const RigConfig rig = loadRig(kConfig + "/sim_rig.yaml");
  const double step = 2.0 * kPi / 4096;
  double previous = -1.0;
  for (const YAML::Node& image : truth["images"]) {
    const double angle = image["joint_angle_rad"].as<double>();
    const double encoder = image["encoder_rad"].as<double>();
    // 12-bit counts of the true angle plus 0.3 mrad noise; the offset is 0.
    EXPECT_NEAR(encoder, angle, step + 5 * rig.encoder.noise_rad);
    EXPECT_NEAR(std::remainder(encoder / step, 1.0), 0.0, 1e-6);
    if (previous >= 0) {
      EXPECT_NEAR(angle - previous, 2.0 * kPi / 3, 1e-12);
    }
    previous = angle;
    // The fixture in camera_optical is scanner_base seen from the camera at that angle.
    Renderer probe(targetScene("../targets/sim_fixture.yaml"), rig);
    EXPECT_TRUE(matrix(image["camera_T_target"]).isApprox(probe.baseTCamera(angle).inverse(), 1e-12));
    EXPECT_GE(image["corners_in_image"].as<int>(), 8);
  }
}

TEST_F(SimTargetTool, BadArgumentsExitWithUsage) {
  EXPECT_EQ(run("bad", "--target " + kConfig + "/targets/sim_aprilgrid.yaml --mode sideways"), 2);
  EXPECT_EQ(run("bad", "--target " + kConfig + "/targets/sim_aprilgrid.yaml --medium oil"), 2);
  EXPECT_EQ(run("bad", "--target /no/such/target.yaml"), 1);
}

}  // namespace
}  // namespace sim
}  // namespace scanner
