// The tool tests' fixture: a fresh folder of the test's own (removed after it), and a built tool
// run in it with its output captured. Header-only.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace scanner {
namespace test_support {

class ToolTest : public ::testing::Test {
 protected:
  // `tool`: the binary; `folder`: the temporary folder's name, the process id appended.
  ToolTest(std::string tool, const std::string& folder)
      : tool_(std::move(tool)),
        dir_(std::filesystem::temp_directory_path() / (folder + "_" + std::to_string(::getpid()))) {}
  void SetUp() override {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // The tool's exit status (-1 when it did not exit), its stdout and stderr in *out.
  int run(const std::string& args, std::string* out) const {
    const std::string file = path("out.txt");
    const int raw = std::system((tool_ + " " + args + " >" + file + " 2>&1").c_str());
    std::stringstream ss;
    ss << std::ifstream(file).rdbuf();
    *out = ss.str();
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  }

 private:
  std::string tool_;
  std::filesystem::path dir_;
};

}  // namespace test_support
}  // namespace scanner
