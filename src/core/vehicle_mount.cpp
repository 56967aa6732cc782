#include "scanner/core/vehicle_mount.h"

#include "scanner/core/geometry.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {

Rigid3 readMount(StrictMap& map) {
  const Rigid3 mount = rigidFromRpyDeg(map.vector3("translation_m", Vector3::Zero()),
                                       map.vector3("rpy_deg", Vector3::Zero()));
  map.finish();
  return mount;
}

Rigid3 parseMount(const std::string& yaml_text, const std::string& source) {
  StrictMap root(parseYaml(yaml_text, source), source, "");
  return readMount(root);
}

Rigid3 loadMount(const std::string& path) {
  return parseMount(readTextFile(path, "mount file"), path);
}

}  // namespace scanner
