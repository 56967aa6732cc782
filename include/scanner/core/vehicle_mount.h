// The scanner on its vehicle: vehicle_T_scanner_base, as a mount file gives it
// (config/mounts/*.yaml: `translation_m: [x, y, z]`, `rpy_deg: [roll, pitch, yaw]`, REP 103,
// Rz * Ry * Rx) and as a trajectory file's `mount:` map does. Read strictly.
#pragma once

#include <string>

#include "scanner/core/types.h"

namespace scanner {

class StrictMap;

// The map's two keys (both optional, zero by default); throws ConfigError for any other.
Rigid3 readMount(StrictMap& map);
Rigid3 parseMount(const std::string& yaml_text, const std::string& source);
Rigid3 loadMount(const std::string& path);

}  // namespace scanner
