// Which build of the scanner is running: recorded with every scan's settings, so that a bag says
// what made it. ROS-free; the definition is generated at build time (cmake/build_info.cmake).
#pragma once

#include <string>

namespace scanner {

struct BuildInfo {
  std::string version;  // the package's (package.xml)
  std::string commit;   // git describe of the source tree ("-dirty": uncommitted changes)
};

const BuildInfo& thisBuild();

// "scanner 0.1.0 (0e8833e0b1c2)".
std::string describeBuild(const BuildInfo& build);

}  // namespace scanner
