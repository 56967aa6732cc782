// Renders camera frames of the scanner under water by tracing each pixel's ray through the port
// into the scene (docs/design.md, "The simulator"), and applies the sensor model.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "scanner/core/camera_model.h"
#include "scanner/sim/rig.h"
#include "scanner/sim/scene.h"

namespace scanner {
namespace sim {

enum class PixelFormat { kBgr8, kMono8, kBayerRggb8, kBgr16, kMono16, kBayerRggb16 };

// The sensor_msgs/image_encodings name of a format ("bgr8", "mono16", "bayer_rggb8", ...).
std::string encodingName(PixelFormat format);
// The format of an encoding name; throws std::invalid_argument listing the supported ones.
PixelFormat pixelFormatFromName(const std::string& name);

struct FrameSpec {
  double joint_angle_rad = 0.0;   // true joint angle during the exposure
  std::vector<int> lasers_on;     // ids of the lasers that emit
  std::vector<double> power_percent;  // per entry of lasers_on; empty: all at 100 %
  double exposure_us = -1.0;      // <= 0: the rig's exposure
  // Where the scanner's base stands in the scene's frame (a vehicle carrying it: odom_T_
  // scanner_base at the exposure). Identity: the scene is given in scanner_base, as for a static
  // scan.
  Rigid3 scene_T_base = Rigid3::Identity();
  // Targets moved for this frame (a board presented by hand): a `target` object's index in the
  // scene and the pose of its target frame in scanner_base, in place of the scene file's. Any
  // other index makes the render throw std::invalid_argument.
  std::vector<std::pair<int, Rigid3>> target_poses;
  // Set by another thread to give the frame up (the simulator is stopping; a frame of many sheets
  // renders for seconds): the render then returns an empty image. Null: never.
  const std::atomic<bool>* cancel = nullptr;
  // The sheets' backscatter of a many-sheet projector, which is traced per pixel in float arrays
  // several sheets at a time, traced instead sheet by sheet in double: the reference the fast
  // path is tested and benchmarked against (a few sheets are tabulated either way).
  bool reference_backscatter = false;
};

// What a camera ray meets first at a joint angle: the distance along it (metres), the surface's
// unit normal there (camera_optical, facing the ray's origin) and the scene object's index.
struct SurfaceHit {
  double t = 0.0;
  Vector3 normal = Vector3::UnitZ();
  int object = -1;
};

class Renderer {
 public:
  Renderer(Scene scene, RigConfig rig);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Expected photo-electrons per pixel (CV_32FC3, channels R, G, B) before any sensor noise:
  // ambient light and the laser sheets on the surfaces seen, with shadows, incidence, albedo,
  // Lambert-Beer attenuation on both paths, and backscatter. Deterministic. Empty when
  // frame.cancel was set during the render (likewise render()).
  cv::Mat renderElectrons(const FrameSpec& frame) const;

  // As above, and the part of it that is laser light (surface and backscatter) in *laser.
  cv::Mat renderElectrons(const FrameSpec& frame, cv::Mat* laser) const;

  // The sensor: shot and read noise, gain, quantisation and saturation, in the requested format
  // (16-bit formats hold 12-bit values scaled to the full 16 bits; mono is the luma of R, G, B;
  // Bayer is RGGB). noise = false gives the expected image, rounded. Same seed, same image.
  cv::Mat applySensor(const cv::Mat& electrons, PixelFormat format, uint64_t seed,
                      bool noise = true) const;

  // A whole frame: renderElectrons, laser speckle when the rig has it, then applySensor.
  cv::Mat render(const FrameSpec& frame, PixelFormat format, uint64_t seed,
                 bool noise = true) const;

  const CameraModel& camera() const;
  const RigConfig& rig() const;
  const Scene& scene() const;
  // camera_optical pose in scanner_base at the joint angle.
  Rigid3 baseTCamera(double joint_angle_rad) const;

  // Distance along a ray (camera_optical, metres) to the first surface at this joint angle.
  std::optional<double> firstHit(double joint_angle_rad, const Ray& ray_camera) const;
  // firstHit for many rays at one joint angle, the scene prepared once: entry i is rays[i]'s.
  std::vector<std::optional<double>> firstHits(double joint_angle_rad,
                                               const std::vector<Ray>& rays_camera) const;
  // The same rays' first surfaces whole: which object each meets, where and facing how.
  std::vector<std::optional<SurfaceHit>> surfaceHits(double joint_angle_rad,
                                                     const std::vector<Ray>& rays_camera) const;
  // As above with the scanner's base where the frame puts it (a moving base: scene_T_base).
  std::vector<std::optional<SurfaceHit>> surfaceHits(const FrameSpec& frame,
                                                     const std::vector<Ray>& rays_camera) const;

  // Where the projector's sheet `laser_id` meets the scene at this joint angle, traced from the
  // projector's side: `samples` rays spread over the fan, each to its first surface, in
  // camera_optical. Points the camera cannot see are included; project() and compare with a
  // camera ray to test that. An independent check of where a frame's line must appear.
  std::vector<Point3> laserLineOnScene(double joint_angle_rad, int laser_id, int samples) const;
  // As above with the scanner's base where the frame puts it (a moving base).
  std::vector<Point3> laserLineOnScene(const FrameSpec& frame, int laser_id, int samples) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sim
}  // namespace scanner
