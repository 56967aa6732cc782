#include "scanner/core/cloud_files.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <stdexcept>

#include "scanner/core/files.h"
#include "scanner/core/las_file.h"

namespace scanner {

CloudFormat cloudFormatFor(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".ply") return CloudFormat::kPly;
  if (ext == ".pcd") return CloudFormat::kPcd;
  if (ext == ".las") return CloudFormat::kLas;
  throw std::invalid_argument(
      "cannot write a cloud as '" + path + "': " +
      (ext.empty() ? std::string("the name has no extension")
                   : "'" + ext + "' is not a format the scanner writes") +
      "; end the name with .ply (binary PLY), .pcd (binary PCD) or .las (LAS 1.4)");
}

const char* cloudFormatName(CloudFormat format) {
  switch (format) {
    case CloudFormat::kPly: return "PLY";
    case CloudFormat::kPcd: return "PCD";
    case CloudFormat::kLas: return "LAS";
  }
  return "";
}

void prepareCloudOutput(const std::string& path, const std::string& what) {
  prepareOutputFile(path, what);
  cloudFormatFor(path);
}

void saveCloud(const std::string& path, const std::vector<ScanPoint>& points) {
  switch (cloudFormatFor(path)) {
    case CloudFormat::kPly: savePly(path, points); break;
    case CloudFormat::kPcd: savePcd(path, points); break;
    case CloudFormat::kLas: saveLas(path, points); break;
  }
}

std::vector<ScanPoint> loadCloud(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error("cloud '" + path + "' does not exist or is not a file");
  }
  CloudFormat format;
  try {
    format = cloudFormatFor(path);
  } catch (const std::invalid_argument&) {
    throw std::runtime_error("cloud '" + path + "': give a .ply, .pcd or .las file");
  }
  switch (format) {
    case CloudFormat::kPly: return loadPly(path);
    case CloudFormat::kPcd: return loadPcdScanPoints(path);
    case CloudFormat::kLas: return loadLas(path);
  }
  return {};
}

}  // namespace scanner
