// What the calibration tools share: command-line options, file globs, the camera model from
// part files, and the per-view report. Header-only; each tool is one main().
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

namespace scanner {
namespace tools {

// --name value and --flag options. A wrong option prints the usage and exits with 2.
class ToolArgs {
 public:
  ToolArgs(int argc, char** argv, std::string usage, const std::set<std::string>& flags,
           const std::set<std::string>& options)
      : usage_(std::move(usage)), name_(argc > 0 ? argv[0] : "tool") {
    const size_t slash = name_.find_last_of('/');
    if (slash != std::string::npos) name_ = name_.substr(slash + 1);
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg == "-h" || arg == "--help") {
        std::printf("%s", usage_.c_str());
        std::exit(0);
      }
      if (arg.rfind("--", 0) != 0) {
        positional_.push_back(arg);
        continue;
      }
      arg = arg.substr(2);
      if (flags.count(arg)) {
        values_[arg].push_back("");
      } else if (options.count(arg)) {
        if (i + 1 >= argc) fail("--" + arg + " needs a value");
        values_[arg].push_back(argv[++i]);
      } else {
        fail("unknown option --" + arg);
      }
    }
  }

  bool has(const std::string& key) const { return values_.count(key) > 0; }
  std::string get(const std::string& key) const {
    if (!has(key)) fail("--" + key + " is required");
    return values_.at(key).back();
  }
  std::string get(const std::string& key, const std::string& fallback) const {
    return has(key) ? values_.at(key).back() : fallback;
  }
  std::vector<std::string> all(const std::string& key) const {
    return has(key) ? values_.at(key) : std::vector<std::string>{};
  }
  double number(const std::string& key, double fallback) const {
    if (!has(key)) return fallback;
    const std::string text = get(key);
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (end == text.c_str() || *end != '\0') fail("--" + key + " must be a number, not " + text);
    return value;
  }
  const std::vector<std::string>& positional() const { return positional_; }
  const std::string& name() const { return name_; }

  [[noreturn]] void fail(const std::string& message) const {
    std::fprintf(stderr, "%s\n%s: %s\n", usage_.c_str(), name_.c_str(), message.c_str());
    std::exit(2);
  }

 private:
  std::string usage_;
  std::string name_;
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
};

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
