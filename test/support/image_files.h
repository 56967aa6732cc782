// Shared by the tests on real data: the image files of a data set's folder.
#pragma once

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace scanner {
namespace test_support {

// The PNG and JPEG files of a folder, sorted by name; empty when the folder is missing.
inline std::vector<std::string> imagesIn(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace test_support
}  // namespace scanner
