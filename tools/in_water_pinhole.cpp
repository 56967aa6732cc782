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
#include "tool_args.h"

int main(int argc, char** argv) {
  const scanner::tools::ToolArgs args(argc, argv, "usage: in_water_pinhole IN.yaml OUT.yaml\n",
                                      {}, {});
  if (args.positional().size() != 2) args.fail("give IN.yaml and OUT.yaml");
  const std::string in = args.positional()[0], out = args.positional()[1];
  try {
    scanner::Calibration c = scanner::loadCalibration(in);
    if (!c.port) {
      std::fprintf(stderr, "in_water_pinhole: %s has no port: it is a pinhole already\n",
                   in.c_str());
      return 2;
    }
    c.camera = scanner::inWaterPinhole(c.camera, c.port->n_air, c.port->n_water);
    c.port.reset();
    scanner::saveCalibration(c, out);
    std::printf("wrote %s: fx %.3f fy %.3f px (in-water pinhole, no port)\n", out.c_str(),
                c.camera.fx, c.camera.fy);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "in_water_pinhole: %s\n", e.what());
    return 2;
  }
  return 0;
}
