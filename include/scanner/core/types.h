// Domain names for the Eigen types used throughout the ROS-free core (docs/design.md, "Frames").
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace scanner {

using Point3 = Eigen::Vector3d;    // a position, metres
using Vector3 = Eigen::Vector3d;   // a direction or displacement, metres or unitless
using Pixel = Eigen::Vector2d;     // (u, v): OpenCV convention, (0, 0) is the centre of the
                                   // top-left pixel, u to the right, v down
using Rigid3 = Eigen::Isometry3d;  // a_T_b maps points in frame b into frame a
using Rgb = Eigen::Vector3d;       // a per-channel quantity in R, G, B order

// A half-line: origin + t * direction for t >= 0; direction is unit length.
struct Ray {
  Point3 origin = Point3::Zero();
  Vector3 direction = Vector3::UnitZ();

  Point3 at(double t) const { return origin + t * direction; }
};

}  // namespace scanner
