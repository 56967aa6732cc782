// calibration_merge: the project's single calibration file from the calibration tools' outputs
// (camera_info YAML, port, lasers, axis) or earlier calibration files; later files override
// earlier ones, laser by laser id. The result is checked as the pipeline will load it.
//
//   rosrun scanner calibration_merge camera.yaml [port.yaml] lasers.yaml axis.yaml
//       --output calibration.yaml [--compare truth.yaml]
// --compare prints how far the merged calibration lies from another (the simulator's truth).
#include <cstdio>
#include <exception>

#include "tool_support.h"

int main(int argc, char** argv) {
  using namespace scanner;
  tools::ToolArgs args(argc, argv,
                       "usage: calibration_merge PART.yaml... --output calibration.yaml "
                       "[--compare truth.yaml]\n",
                       {}, {"output", "compare"});
  try {
    if (args.positional().empty()) args.fail("give the part files to merge");
    std::vector<CalibrationParts> parts;
    for (const std::string& file : args.positional()) parts.push_back(loadCalibrationParts(file));
    const Calibration merged = mergeCalibrationParts(parts, args.positional());
    saveCalibration(merged, args.get("output"));
    std::printf("wrote %s: camera %dx%d, %s, %zu laser(s), encoder offset %.6f rad\n",
                args.get("output").c_str(), merged.camera.width, merged.camera.height,
                merged.port ? "flat port" : "no port (pinhole)", merged.lasers.size(),
                merged.encoder_offset_rad);
    if (args.has("compare")) {
      const Calibration truth = loadCalibration(args.get("compare"));
      std::printf("against %s:\n%s", args.get("compare").c_str(),
                  calibrationErrorsTable(calibrationErrors(merged, truth)).c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibration_merge: %s\n", e.what());
    return 2;
  }
  return 0;
}
