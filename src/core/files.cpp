#include "scanner/core/files.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace scanner {

void prepareOutputFolder(const std::string& folder, const std::string& what) {
  namespace fs = std::filesystem;
  const fs::path dir = folder.empty() ? fs::path(".") : fs::path(folder);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) {
    throw std::runtime_error("cannot make the folder '" + dir.string() + "' for " + what + ": " +
                             (ec ? ec.message() : std::string("a file of that name is in the way")) +
                             "; choose another path or fix the folder");
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    throw std::runtime_error("cannot write " + what + " into '" + dir.string() + "': " +
                             std::strerror(errno) + "; choose a folder you may write to");
  }
}

void prepareOutputFile(const std::string& path, const std::string& what) {
  if (path.empty()) throw std::runtime_error("no path given for " + what);
  const std::filesystem::path file(path);
  if (std::filesystem::is_directory(file)) {
    throw std::runtime_error("'" + path + "' is a folder; give a file name for " + what);
  }
  prepareOutputFolder(file.parent_path().string(), what);
}

}  // namespace scanner
