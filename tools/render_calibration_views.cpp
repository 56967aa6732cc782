// Renders calibration images of a target with their ground truth, for the calibration tools and
// their tests (ROS-free).
//   render_calibration_views --target FILE --output DIR [--mode camera|lasers|axis] [--views N]
//       [--seed S] [--rig FILE] [--scene FILE] [--medium water|air] [--bit-depth 8|12]
//       [--encoding mono|bgr] [--no-noise] [--laser-power-percent P]
//       [--fixture-pose X,Y,Z,ROLL,PITCH,YAW] [--no-port]
// --no-port renders the bare camera, out of its housing: how in-air intrinsics are calibrated
// before the camera goes behind its port (a flat port refracts in air too).
// Modes:
//   camera  N views (default 30) of the target at random, well-spread poses in front of the camera
//           at joint angle 0, as a person presents a board: its area fills 20-70 % of the image
//           (distance kept within 0.6-2 m), tilted up to 45 degrees about both axes and up to 20
//           in its plane, its centre spread over the image (corners included, stratified over a
//           3 x 3 grid). Lasers off. Views with fewer than half of the target's corners inside the
//           image are drawn again.
//   lasers  N poses (default 6) of the target (an apriltag_l_target across its fold, or a board)
//           1.3-2.2 m out near the optical axis, each where every laser's line crosses it; per
//           pose one image with the lasers off and one per laser with only it on (at
//           --laser-power-percent, default 30, so that the line does not saturate on white);
//           with a coded projector (`projector: coded` in the rig), 0.9-1.5 m out where its
//           pattern is, every sheet on the target for over a third of its fan, and one image with every sheet on (pose_NNN_all_lasers.png) in place of
//           the one per laser.
//   axis    the target (an apriltag_fixture) fixed in scanner_base, its frame scanner_base unless
//           --fixture-pose (metres, degrees) moves it; N joint angles (default 36) evenly over 360
//           degrees from a random start, each with the encoder's reading (the rig's encoder model:
//           noise, then quantisation, then offset), also in encoder.csv for calibrate_axis.
// The scene (default config/scenes/calib_tank.yaml) gives the medium, ambient light and the tank;
// its own target objects are left out, --target takes their place. --medium overrides its medium
// (air: no attenuation, no backscatter, refractive index 1). The sensor is the rig's, with its bit
// depth set by --bit-depth (default 12); images are mono16 (12 bits in the top of 16) or, with
// --encoding bgr, bgr16; at 8 bits mono8 or bgr8.
//
// Output in DIR: the PNG images, truth_calibration.yaml (sim::trueCalibration for this rig and
// medium, in the calibration file format) and truth.yaml:
//   mode: camera                        # camera | lasers | axis
//   target: /abs/path/target.yaml
//   rig: ..., scene: ..., medium: water, seed: 1, encoding: mono16, bit_depth: 12
//   truth_calibration: truth_calibration.yaml
//   in_air_intrinsics: {width, height, fx, fy, cx, cy, distortion: [k1, k2, p1, p2, k3]}
//   in_water_pinhole_intrinsics: {...}  # the seed approach's approximation (inWaterPinhole)
//   base_T_target: [[4 x 4]]            # axis mode: the fixture in scanner_base
//   images:
//     - file: view_000.png
//       joint_angle_rad: 0.0            # the true joint angle
//       encoder_rad: 0.0                # axis mode only: the encoder's reading
//       lasers_on: [0]                  # ids; [] for none
//       laser_power_percent: 30         # lasers mode only
//       camera_T_target: [[r00, r01, r02, tx], [...], [...], [0, 0, 0, 1]]
//       corners_in_image: 140           # target corners that project inside the image
// camera_T_target maps target-frame points (metres) into camera_optical; 17 significant digits.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "scanner/core/calibration.h"
#include "scanner/core/calibration_target.h"
#include "scanner/core/geometry.h"
#include "scanner/sim/renderer.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"
#include "scanner/sim/target_texture.h"
#include "tool_args.h"

namespace {

using namespace scanner;
namespace fs = std::filesystem;

constexpr const char* kUsage =
    "usage: render_calibration_views --target FILE --output DIR [--mode camera|lasers|axis]\n"
    "           [--views N] [--seed S] [--rig FILE] [--scene FILE] [--medium water|air]\n"
    "           [--bit-depth 8|12] [--encoding mono|bgr] [--no-noise]\n"
    "           [--laser-power-percent P] [--fixture-pose X,Y,Z,ROLL,PITCH,YAW]\n"
    "           [--no-port]\n"
    "(see the header of tools/render_calibration_views.cpp for the output format)\n";

struct Options {
  std::string target_path, output, mode = "camera", medium;
  std::string rig_path = std::string(SCANNER_SOURCE_DIR) + "/config/sim_rig.yaml";
  std::string scene_path = std::string(SCANNER_SOURCE_DIR) + "/config/scenes/calib_tank.yaml";
  int views = -1;  // per mode default
  uint64_t seed = 1;
  int bit_depth = 12;
  std::string encoding = "mono";
  bool noise = true;
  bool no_port = false;  // the bare camera, out of its housing (in-air intrinsics)
  double laser_power_percent = 30.0;
  Rigid3 base_T_fixture = Rigid3::Identity();
};

std::vector<double> numberList(const std::string& text, size_t count, const std::string& what) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) v.push_back(std::stod(item));
  if (v.size() != count) {
    throw std::invalid_argument(what + " needs " + std::to_string(count) +
                                " comma-separated numbers");
  }
  return v;
}

std::string matrixYaml(const Rigid3& t) {
  std::ostringstream out;
  out << std::setprecision(17) << "[";
  for (int r = 0; r < 4; ++r) {
    out << (r ? ", [" : "[");
    for (int c = 0; c < 4; ++c) out << (c ? ", " : "") << t.matrix()(r, c);
    out << "]";
  }
  out << "]";
  return out.str();
}

std::string intrinsicsYaml(const Intrinsics& k) {
  std::ostringstream out;
  out << std::setprecision(17) << "{width: " << k.width << ", height: " << k.height
      << ", fx: " << k.fx << ", fy: " << k.fy << ", cx: " << k.cx << ", cy: " << k.cy
      << ", distortion: [";
  for (size_t i = 0; i < k.distortion.size(); ++i) out << (i ? ", " : "") << k.distortion[i];
  out << "]}";
  return out.str();
}

// A target pose in camera_optical: its point `centre_target` at `centre_camera`, the printed face
// (+z) towards the camera and upright (target y up in the image), then turned by roll about the
// view axis, yaw about the camera's vertical and pitch about its horizontal.
Rigid3 presented(const Point3& centre_camera, const Point3& centre_target, double yaw_deg,
                 double pitch_deg, double roll_deg) {
  Eigen::Matrix3d facing;
  facing << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  Rigid3 t = Rigid3::Identity();
  t.linear() = (Eigen::AngleAxisd(degToRad(yaw_deg), Vector3::UnitY()) *
                Eigen::AngleAxisd(degToRad(pitch_deg), Vector3::UnitX()) *
                Eigen::AngleAxisd(degToRad(roll_deg), Vector3::UnitZ()))
                   .toRotationMatrix() *
               facing;
  t.translation() = centre_camera - t.linear() * centre_target;
  return t;
}

class ViewRenderer {
 public:
  ViewRenderer(const Options& options, sim::Scene scene, sim::RigConfig rig, int target_object)
      : options_(options),
        renderer_(std::move(scene), std::move(rig)),
        target_object_(target_object),
        texture_(*renderer_.scene().objects[target_object].texture),
        points_(targetPoints(texture_.target())) {
    const bool bgr = options.encoding == "bgr";
    format_ = options.bit_depth == 12 ? (bgr ? sim::PixelFormat::kBgr16 : sim::PixelFormat::kMono16)
                                      : (bgr ? sim::PixelFormat::kBgr8 : sim::PixelFormat::kMono8);
  }

  const sim::Renderer& renderer() const { return renderer_; }
  const std::vector<TargetPoint>& points() const { return points_; }
  std::string encoding() const { return sim::encodingName(format_); }

  // Corners of the target that project inside the image, at least margin_px from its border.
  int cornersInImage(const Rigid3& camera_T_target, double margin_px = 10.0) const {
    const Intrinsics& k = renderer_.camera().intrinsics();
    int inside = 0;
    for (const TargetPoint& p : points_) {
      const Point3 c = camera_T_target * p.position;
      if (c.z() <= 0) continue;
      const auto px = renderer_.camera().project(c);
      inside += px && px->x() >= margin_px && px->y() >= margin_px &&
                px->x() <= k.width - 1 - margin_px && px->y() <= k.height - 1 - margin_px;
    }
    return inside;
  }

  // Renders and writes one image; returns its truth.yaml entry.
  std::string render(const std::string& file, double joint_angle_rad, const Rigid3& base_T_target,
                     const std::vector<int>& lasers_on, double power_percent, uint64_t seed,
                     const std::string& extra = "") const {
    sim::FrameSpec frame;
    frame.joint_angle_rad = joint_angle_rad;
    frame.lasers_on = lasers_on;
    if (!lasers_on.empty()) frame.power_percent.assign(lasers_on.size(), power_percent);
    frame.target_poses = {{target_object_, base_T_target}};
    const cv::Mat image = renderer_.render(frame, format_, seed, options_.noise);
    const std::string path = (fs::path(options_.output) / file).string();
    if (!cv::imwrite(path, image)) throw std::runtime_error("cannot write " + path);
    const Rigid3 camera_T_target = renderer_.baseTCamera(joint_angle_rad).inverse() * base_T_target;
    std::ostringstream entry;
    entry << std::setprecision(17) << "  - file: " << file << "\n"
          << "    joint_angle_rad: " << joint_angle_rad << "\n"
          << extra << "    lasers_on: [";
    for (size_t i = 0; i < lasers_on.size(); ++i) entry << (i ? ", " : "") << lasers_on[i];
    entry << "]\n";
    if (!lasers_on.empty()) entry << "    laser_power_percent: " << power_percent << "\n";
    entry << "    camera_T_target: " << matrixYaml(camera_T_target) << "\n"
          << "    corners_in_image: " << cornersInImage(camera_T_target, 0.0) << "\n";
    std::cout << "wrote " << path << "\n";
    return entry.str();
  }

  // How many of 400 rays spread over a laser's fan meet the target at this pose where the camera
  // sees it (occlusion by the rest of the scene aside).
  int laserPointsOnTarget(const Rigid3& base_T_target, int laser_id) const {
    const Rigid3 camera_T_base = renderer_.baseTCamera(0.0).inverse();
    const Rigid3 moved = base_T_target * texture_.baseTTarget().inverse();
    int seen = 0;
    const auto it = std::find_if(renderer_.rig().lasers.begin(), renderer_.rig().lasers.end(),
                                 [&](const sim::SimLaser& l) { return l.laser.id == laser_id; });
    const Vector3 along = it->laser.plane.normal.cross(it->central_direction).normalized();
    for (int i = 0; i < 400; ++i) {
      const double a = it->fan_angle_rad * ((i + 0.5) / 400 - 0.5);
      const Vector3 d = std::cos(a) * it->central_direction + std::sin(a) * along;
      for (const sim::TargetQuad& q : texture_.quads()) {
        const Rigid3 camera_T_quad = camera_T_base * moved * q.base_T_quad;
        const Vector3 n = camera_T_quad.linear().col(2);
        const double denom = n.dot(d);
        if (std::abs(denom) < 1e-9) continue;
        const double t = n.dot(camera_T_quad.translation() - it->origin_camera) / denom;
        if (t <= 0) continue;
        const Point3 local = camera_T_quad.inverse() * (it->origin_camera + t * d);
        const Eigen::Vector2d tex = texture_.textureCoordinates(
            static_cast<int>(&q - texture_.quads().data()), local.x(), local.y());
        if (tex.x() < q.lo.x() || tex.x() > q.hi.x() || tex.y() < q.lo.y() || tex.y() > q.hi.y()) {
          continue;
        }
        const auto px = renderer_.camera().project(it->origin_camera + t * d);
        if (px && renderer_.camera().inImage(*px)) {
          ++seen;
          break;
        }
      }
    }
    return seen;
  }

 private:
  const Options& options_;
  sim::Renderer renderer_;
  int target_object_;
  const sim::TargetTexture& texture_;
  std::vector<TargetPoint> points_;
  sim::PixelFormat format_;
};

// The target's corners' bounding box in its own frame: centre and extent.
void targetExtent(const std::vector<TargetPoint>& points, Point3* centre, Vector3* size) {
  Point3 lo = Point3::Constant(1e9), hi = Point3::Constant(-1e9);
  for (const TargetPoint& p : points) {
    lo = lo.cwiseMin(p.position);
    hi = hi.cwiseMax(p.position);
  }
  *centre = 0.5 * (lo + hi);
  *size = hi - lo;
}

int run(const Options& o) {
  fs::create_directories(o.output);
  const auto target = std::make_shared<const CalibrationTarget>(loadTarget(o.target_path));
  sim::RigConfig rig = sim::loadRig(o.rig_path);
  rig.sensor.bit_depth = o.bit_depth;
  if (o.no_port) rig.port.reset();
  sim::Scene scene = sim::loadScene(o.scene_path);
  if (!o.medium.empty() && o.medium != scene.medium.type) {
    scene.medium.type = o.medium;
    if (o.medium == "air") {
      scene.medium.attenuation_per_m.setZero();
      scene.medium.backscatter = 0.0;
      scene.medium.refractive_index = 1.0;
    } else {
      scene.medium.refractive_index = 1.333;
    }
  }
  scene.objects.erase(std::remove_if(scene.objects.begin(), scene.objects.end(),
                                     [](const sim::SceneObject& x) {
                                       return x.type == sim::SceneObject::Type::kTarget;
                                     }),
                      scene.objects.end());
  sim::SceneObject object;
  object.type = sim::SceneObject::Type::kTarget;
  object.name = "target";
  object.label = "--target " + o.target_path;
  object.albedo = Rgb::Constant(0.8);
  const Rigid3 base_T_file = o.mode == "axis" ? o.base_T_fixture : Rigid3::Identity();
  object.texture = std::make_shared<const sim::TargetTexture>(target, base_T_file, object.albedo,
                                                              Rgb::Constant(0.04));
  object.center = base_T_file.translation();
  object.rotation = base_T_file.linear();
  scene.objects.push_back(object);
  const int target_object = static_cast<int>(scene.objects.size()) - 1;
  const sim::Medium medium = scene.medium;

  ViewRenderer views(o, std::move(scene), rig, target_object);
  const sim::Renderer& renderer = views.renderer();
  const CameraModel& camera = renderer.camera();
  const Intrinsics& k = camera.intrinsics();
  std::mt19937_64 rng(o.seed);
  auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  Point3 centre;
  Vector3 size;
  targetExtent(views.points(), &centre, &size);
  // The view's size per metre of distance, in the medium.
  const Ray right = camera.pixelToRay(Pixel(k.width - 0.5, k.cy));
  const Ray bottom = camera.pixelToRay(Pixel(k.cx, k.height - 0.5));
  const double view_w = 2.0 * right.direction.x() / right.direction.z();
  const double view_h = 2.0 * bottom.direction.y() / bottom.direction.z();
  const Rigid3 base_T_camera = renderer.baseTCamera(0.0);

  std::vector<std::string> entries;
  const int n = o.views > 0 ? o.views : o.mode == "camera" ? 30 : o.mode == "lasers" ? 6 : 36;
  if (o.mode == "camera" || o.mode == "lasers") {
    const bool lasers = o.mode == "lasers";
    const bool l_target = target->type == CalibrationTarget::Type::kAprilTagLTarget;
    for (int i = 0; i < n; ++i) {
      Rigid3 camera_T_target;
      int tries = 0;
      for (;; ++tries) {
        if (tries > 500) {
          throw std::runtime_error("no pose found with the target in view; is it far too big "
                                   "or too small for this camera?");
        }
        double yaw = uniform(-45, 45), pitch = uniform(-45, 45), roll = uniform(-20, 20);
        double distance, a, b;
        if (lasers) {
          // Near the optical axis, where the sheets cross (the rig aims them 2 m out).
          yaw = uniform(-25, 25);
          pitch = l_target ? uniform(30, 60) : uniform(-25, 25);
          roll = uniform(-10, 10);
          distance = uniform(1.3, 2.2);
          a = uniform(-0.15, 0.15);
          b = uniform(-0.15, 0.15);
        } else {
          const double fill = uniform(0.2, 0.7);
          const double area = std::max(size.x(), 1e-3) * std::max(size.y(), 1e-3) *
                              std::cos(degToRad(yaw)) * std::cos(degToRad(pitch));
          distance = std::clamp(std::sqrt(area / (fill * view_w * view_h)), 0.6, 2.0);
          // Stratified over a 3 x 3 grid of the image, so that corners get their share.
          const int cell = i % 9;
          const double free_w = std::max(0.0, 1.0 - size.x() / (distance * view_w));
          const double free_h = std::max(0.0, 1.0 - size.y() / (distance * view_h));
          a = ((cell % 3) - 1 + uniform(-0.5, 0.5)) / 1.5 * free_w;
          b = ((cell / 3) - 1 + uniform(-0.5, 0.5)) / 1.5 * free_h;
        }
        const Ray ray = camera.pixelToRay(Pixel(k.cx + 0.5 * a * k.width, k.cy + 0.5 * b * k.height));
        Point3 at = ray.origin + (distance - ray.origin.z()) / ray.direction.z() * ray.direction;
        if (lasers && rig.projector == ProjectorKind::kCoded) {
          // A coded projector's pattern lies off the optical axis, beside its aim: the target
          // goes where the sheets' central rays reach this depth (further out, the pattern
          // nears the image's edge: 1.5 m puts it at a quarter of the width).
          distance = uniform(0.9, 1.5);
          at = Point3::Zero();
          for (const sim::SimLaser& l : rig.lasers) {
            at += l.origin_camera + (distance - l.origin_camera.z()) / l.central_direction.z() *
                                        l.central_direction;
          }
          at /= static_cast<double>(rig.lasers.size());
          at += Vector3(uniform(-0.05, 0.05), uniform(-0.1, 0.1), 0.0);
        }
        camera_T_target = presented(at, centre, yaw, pitch, roll);
        if (views.cornersInImage(camera_T_target) < 0.5 * views.points().size()) continue;
        if (lasers) {
          bool all = true;
          // A coded pattern decodes from its neighbours: each sheet well inside the view.
          const int least = rig.projector == ProjectorKind::kCoded ? 140 : 100;
          for (const sim::SimLaser& l : rig.lasers) {
            all &= views.laserPointsOnTarget(base_T_camera * camera_T_target, l.laser.id) > least;
          }
          if (!all) continue;
        }
        break;
      }
      const Rigid3 base_T_target = base_T_camera * camera_T_target;
      char name[64];
      if (!lasers) {
        std::snprintf(name, sizeof(name), "view_%03d.png", i);
        entries.push_back(views.render(name, 0.0, base_T_target, {}, 0.0, o.seed * 1000 + i));
        continue;
      }
      std::snprintf(name, sizeof(name), "pose_%03d_lasers_off.png", i);
      entries.push_back(views.render(name, 0.0, base_T_target, {}, 0.0, o.seed * 1000 + 10 * i));
      if (rig.projector == ProjectorKind::kCoded) {
        // A coded projector fires every sheet at once, and its decoding needs them all.
        std::vector<int> all;
        for (const sim::SimLaser& l : rig.lasers) all.push_back(l.laser.id);
        std::snprintf(name, sizeof(name), "pose_%03d_all_lasers.png", i);
        entries.push_back(views.render(name, 0.0, base_T_target, all, o.laser_power_percent,
                                       o.seed * 1000 + 10 * i + 1));
        continue;
      }
      for (size_t l = 0; l < rig.lasers.size(); ++l) {
        const int id = rig.lasers[l].laser.id;
        std::snprintf(name, sizeof(name), "pose_%03d_laser_%d.png", i, id);
        entries.push_back(views.render(name, 0.0, base_T_target, {id}, o.laser_power_percent,
                                       o.seed * 1000 + 10 * i + 1 + l));
      }
    }
  } else {
    std::normal_distribution<double> gaussian(0.0, 1.0);
    const double start = uniform(0.0, 2.0 * kPi / n);
    // The readings also as calibrate_axis reads them.
    std::ofstream encoder_csv(fs::path(o.output) / "encoder.csv");
    encoder_csv << std::setprecision(17) << "image,encoder_rad\n";
    for (int i = 0; i < n; ++i) {
      const double angle = start + 2.0 * kPi * i / n;
      const double reading = sim::encoderReading(rig.encoder, angle, gaussian(rng));
      std::ostringstream extra;
      extra << std::setprecision(17) << "    encoder_rad: " << reading << "\n";
      char name[64];
      std::snprintf(name, sizeof(name), "angle_%03d.png", i);
      encoder_csv << name << "," << reading << "\n";
      entries.push_back(
          views.render(name, angle, o.base_T_fixture, {}, 0.0, o.seed * 1000 + i, extra.str()));
    }
  }

  const Calibration truth = sim::trueCalibration(rig, medium);
  saveCalibration(truth, (fs::path(o.output) / "truth_calibration.yaml").string());
  std::ofstream out(fs::path(o.output) / "truth.yaml");
  out << std::setprecision(17);
  out << "# Ground truth of the images beside it: see tools/render_calibration_views.cpp.\n"
      << "mode: " << o.mode << "\n"
      << "target: " << fs::absolute(o.target_path).string() << "\n"
      << "rig: " << fs::absolute(o.rig_path).string() << "\n"
      << "scene: " << fs::absolute(o.scene_path).string() << "\n"
      << "medium: " << medium.type << "\n"
      << "seed: " << o.seed << "\n"
      << "encoding: " << views.encoding() << "\n"
      << "bit_depth: " << o.bit_depth << "\n"
      << "noise: " << (o.noise ? "true" : "false") << "\n"
      << "truth_calibration: truth_calibration.yaml\n"
      << "in_air_intrinsics: " << intrinsicsYaml(rig.camera) << "\n"
      << "in_water_pinhole_intrinsics: "
      << intrinsicsYaml(inWaterPinhole(rig.camera, 1.0, medium.refractive_index)) << "\n";
  if (o.mode == "axis") out << "base_T_target: " << matrixYaml(o.base_T_fixture) << "\n";
  out << "images:\n";
  for (const std::string& e : entries) out << e;
  if (!out) throw std::runtime_error("cannot write truth.yaml in " + o.output);
  std::cout << "wrote " << entries.size() << " images and truth.yaml to " << o.output << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const scanner::tools::ToolArgs args(
      argc, argv, kUsage, {"no-noise", "no-port"},
      {"target", "output", "mode", "views", "seed", "rig", "scene", "medium", "bit-depth",
       "encoding", "laser-power-percent", "fixture-pose"});
  Options o;
  o.target_path = args.get("target");
  o.output = args.get("output");
  o.mode = args.get("mode", o.mode);
  o.views = args.integer("views", o.views, 1, 100000);
  o.seed = static_cast<uint64_t>(args.integer("seed", static_cast<int>(o.seed), 0, 2147483647));
  o.rig_path = args.get("rig", o.rig_path);
  o.scene_path = args.get("scene", o.scene_path);
  o.medium = args.get("medium", o.medium);
  o.bit_depth = args.integer("bit-depth", o.bit_depth, 8, 12);
  o.encoding = args.get("encoding", o.encoding);
  o.noise = !args.has("no-noise");
  o.no_port = args.has("no-port");
  o.laser_power_percent = args.number("laser-power-percent", o.laser_power_percent, 1e-6, 100.0);
  if (args.has("fixture-pose")) {
    try {
      const std::vector<double> v = numberList(args.get("fixture-pose"), 6, "--fixture-pose");
      o.base_T_fixture = rigidFromRpyDeg(Vector3(v[0], v[1], v[2]), Vector3(v[3], v[4], v[5]));
    } catch (const std::exception& e) {
      args.fail(e.what());
    }
  }
  if (o.mode != "camera" && o.mode != "lasers" && o.mode != "axis") {
    args.fail("--mode must be camera, lasers or axis, not '" + o.mode + "'");
  }
  if (!o.medium.empty() && o.medium != "water" && o.medium != "air") {
    args.fail("--medium must be water or air, not '" + o.medium + "'");
  }
  if (o.bit_depth != 8 && o.bit_depth != 12) args.fail("--bit-depth must be 8 or 12");
  if (o.encoding != "mono" && o.encoding != "bgr") args.fail("--encoding must be mono or bgr");
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::cerr << "render_calibration_views: " << e.what() << "\n";
    return 1;
  }
}
