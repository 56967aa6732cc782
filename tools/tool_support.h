// What the calibration tools share: file globs, the camera model from part files, and the
// per-view report (and, through tool_args.h, the command line every tool reads). Header-only;
// each tool is one main().
#pragma once

#include <glob.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "scanner/core/calibration.h"
#include "scanner/core/camera_calibration.h"
#include "scanner/core/yaml_strict.h"
#include "tool_args.h"

namespace scanner {
namespace tools {

// The files a shell glob names, sorted. Throws ConfigError when none match.
inline std::vector<std::string> globFiles(const std::string& pattern) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> files;
  if (rc == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) files.emplace_back(g.gl_pathv[i]);
  }
  globfree(&g);
  if (files.empty()) {
    throw ConfigError("no file matches " + pattern +
                      " (quote the pattern so that the shell does not expand it)");
  }
  std::sort(files.begin(), files.end());
  return files;
}

// The camera a tool works with: intrinsics from --camera (a camera_info YAML or a calibration
// file) and the port from --port (a part file with `port:`) or from the --camera file itself.
inline CameraModel loadCameraModel(const std::string& camera_path, const std::string& port_path) {
  const CalibrationParts camera = loadCalibrationParts(camera_path);
  if (!camera.camera) {
    throw ConfigError(camera_path + " has no camera intrinsics: give the camera_info YAML that "
                      "calibrate_camera wrote, or a calibration file");
  }
  std::optional<FlatPort> port = camera.port;
  if (!port_path.empty()) {
    const CalibrationParts p = loadCalibrationParts(port_path);
    if (!p.has_port) throw ConfigError(port_path + " has no `port` key: give calibrate_port's output");
    port = p.port;
  }
  return CameraModel(*camera.camera, port);
}

// Writes text to a file, or throws ConfigError saying where it could not.
inline void writeTextFile(const std::string& path, const std::string& text) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw ConfigError(path + ": cannot write; check that the folder exists");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) throw ConfigError(path + ": writing failed");
}

}  // namespace tools
}  // namespace scanner
