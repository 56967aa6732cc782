// in_water_pinhole: the seed approach's calibration from a refractive one. Reads a calibration with
// a flat port and writes the same calibration with the port replaced by a plain pinhole whose
// focal lengths are scaled to the view angle in water (scanner::inWaterPinhole), so that the
// pipeline can be run both ways and compared.
//
//   rosrun scanner in_water_pinhole IN.yaml OUT.yaml
#include <cstdio>
#include <exception>
#include <string>

#include "scanner/core/calibration.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: in_water_pinhole IN.yaml OUT.yaml\n");
    return 2;
  }
  try {
    scanner::Calibration c = scanner::loadCalibration(argv[1]);
    if (!c.port) {
      std::fprintf(stderr, "in_water_pinhole: %s has no port: it is a pinhole already\n", argv[1]);
      return 2;
    }
    c.camera = scanner::inWaterPinhole(c.camera, c.port->n_air, c.port->n_water);
    c.port.reset();
    scanner::saveCalibration(c, argv[2]);
    std::printf("wrote %s: fx %.3f fy %.3f px (in-water pinhole, no port)\n", argv[2], c.camera.fx,
                c.camera.fy);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "in_water_pinhole: %s\n", e.what());
    return 2;
  }
  return 0;
}
