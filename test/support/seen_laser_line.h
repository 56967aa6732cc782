// A laser line as the camera would see it, without an image: where the sheet meets the scene
// (Renderer::laserLineOnScene, traced from the projector's side), kept where the camera sees that
// point (its pixel's ray meets the scene there first). For tests that need the points a frame
// would give, quickly: the registration's static scans, the trajectory optimisation's tow.
#pragma once

#include <vector>

#include "scanner/core/camera_model.h"
#include "scanner/sim/renderer.h"

namespace scanner {
namespace test_support {

// The points, in the camera's frame, of `samples` rays over laser_id's fan that the camera sees.
inline std::vector<Point3> seenLaserLine(const sim::Renderer& renderer, const sim::FrameSpec& spec,
                                         int laser_id, int samples) {
  const CameraModel& camera = renderer.camera();
  std::vector<Ray> rays;
  std::vector<Point3> candidates;
  for (const Point3& p : renderer.laserLineOnScene(spec, laser_id, samples)) {
    if (const auto pixel = camera.project(p)) {
      rays.push_back(camera.pixelToRay(*pixel));
      candidates.push_back(p);
    }
  }
  const auto hits = renderer.surfaceHits(spec, rays);
  std::vector<Point3> seen;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (hits[i] && (rays[i].at(hits[i]->t) - candidates[i]).norm() <= 0.002) {
      seen.push_back(candidates[i]);
    }
  }
  return seen;
}

}  // namespace test_support
}  // namespace scanner
