// The camera: a pinhole with OpenCV's 5-coefficient (plumb_bob) distortion, optionally behind a
// flat refractive port traced exactly with Snell's law (docs/design.md, "Geometry").
#pragma once

#include <array>
#include <optional>

#include "scanner/core/types.h"

namespace scanner {

// Pinhole intrinsics in pixels and the plumb_bob distortion (k1, k2, p1, p2, k3), exactly as
// sensor_msgs/CameraInfo and cv::projectPoints use them.
struct Intrinsics {
  int width = 0;   // pixels
  int height = 0;  // pixels
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> distortion{};  // k1, k2, p1, p2, k3
};

// A flat port: the window between the camera's air and the water. Its inner surface is the plane
// normal . X = distance_m in camera_optical; the outer one lies thickness_m further out.
struct FlatPort {
  Vector3 normal = Vector3::UnitZ();  // unit, pointing from the camera into the water
  double distance_m = 0.0;            // camera centre to the inner surface, along normal
  double thickness_m = 0.0;
  double n_air = 1.0;     // refractive index inside the housing
  double n_port = 1.49;   // acrylic 1.49, glass about 1.52
  double n_water = 1.333; // the medium outside; 1.0 when scanning in air
};

class CameraModel {
 public:
  explicit CameraModel(const Intrinsics& intrinsics, std::optional<FlatPort> port = std::nullopt);

  const Intrinsics& intrinsics() const { return intrinsics_; }
  const std::optional<FlatPort>& port() const { return port_; }

  // Pixel of a point given in camera_optical (metres), through the port when there is one.
  // nullopt when the point is behind the camera, inside the port, or no ray reaches it. The pixel
  // may lie outside the image: check with inImage().
  std::optional<Pixel> project(const Point3& point_camera) const;

  // The ray that the pixel sees, in camera_optical. Without a port it starts at the camera centre;
  // with one it starts on the port's outer surface and points into the water.
  Ray pixelToRay(const Pixel& pixel) const;

  // Unit direction, inside the housing, of the ray from the camera centre that reaches
  // point_camera (identical to the point's direction without a port). nullopt as for project().
  std::optional<Vector3> airDirectionTo(const Point3& point_camera) const;

  // Normalised image coordinates (x/z, y/z) -> distorted pixel: the plumb_bob model.
  Pixel distortNormalized(const Eigen::Vector2d& normalized) const;
  // Pixel -> undistorted normalised coordinates, by Newton's method to machine precision.
  Eigen::Vector2d undistortPixel(const Pixel& pixel) const;

  // True when the pixel lies on the sensor: -0.5 <= u < width - 0.5, same for v.
  bool inImage(const Pixel& pixel) const;

 private:
  Intrinsics intrinsics_;
  std::optional<FlatPort> port_;
};

// The seed approach: a plain pinhole for a camera behind a flat port, its focal lengths scaled so
// that the view angle across the image is the one Snell's law gives in water:
// f_w = (W / 2) / tan(asin(n_air / n_water * sin(atan((W / 2) / f_air)))), likewise for H.
// The principal point and distortion are kept. Used to compare against the refractive model.
Intrinsics inWaterPinhole(const Intrinsics& in_air, double n_air, double n_water);

}  // namespace scanner
