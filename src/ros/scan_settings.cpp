#include "scanner/ros/scan_settings.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "scanner/core/yaml_strict.h"

namespace scanner {

std::string scanSettingsToYaml(const ScanSettings& s) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "# scanner accumulator settings (reconstruct_bag reads them back)\n"
      << "revolutions: " << s.accumulator.revolutions << "\n"
      << "voxel_m: " << s.accumulator.voxel_m << "\n"
      << "standstill_deg: " << s.accumulator.standstill_rad * 180.0 / M_PI << "\n"
      << "encoder_latency_s: " << s.encoder.latency_s << "\n"
      << "encoder_smoothing_s: " << s.encoder.smoothing_window_s << "\n"
      << "encoder_max_gap_s: " << s.encoder.max_gap_s << "\n"
      << "joint_name: \"" << s.joint_name << "\"\n";
  return out.str();
}

ScanSettings parseScanSettings(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  ScanSettings s;
  s.accumulator.revolutions = root.inRange("revolutions", 0.0, 1000.0);
  s.accumulator.voxel_m = root.inRange("voxel_m", 0.0, 1.0);
  // Bags recorded before the key existed kept every frame.
  s.accumulator.standstill_rad = root.inRange("standstill_deg", 0.0, 10.0, 0.0) * M_PI / 180.0;
  s.encoder.latency_s = root.inRange("encoder_latency_s", -1.0, 1.0);
  s.encoder.smoothing_window_s = root.inRange("encoder_smoothing_s", 0.0, 1.0);
  s.encoder.max_gap_s = root.inRange("encoder_max_gap_s", 1e-4, 10.0);
  s.joint_name = root.text("joint_name");
  root.finish();
  return s;
}

}  // namespace scanner
