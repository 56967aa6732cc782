// The real third-party data sets the tests read (../shared/data/real, README.md): where they are,
// and what a test does when they are not there. A clone without them beside it still passes: each
// test on real data reports itself skipped, with the path it looked for. Where they must be there
// (CI sets SCANNER_REQUIRE_REAL_DATA, .ci/run), their absence fails the test instead.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace scanner {
namespace test_support {

// The folder of a real data set: realData("turntable_vase").
inline std::string realData(const std::string& set) {
  return std::string(SCANNER_SHARED_DATA) + "/real/" + set;
}

inline bool realDataRequired() { return std::getenv("SCANNER_REQUIRE_REAL_DATA") != nullptr; }

}  // namespace test_support
}  // namespace scanner

// In a test body (or a fixture's SetUp): skips the test when the folder is missing, saying which,
// or fails it where the real data are required.
#define SCANNER_NEEDS_REAL_DATA(folder)                                                       \
  do {                                                                                        \
    const std::string scanner_real_data_folder_ = (folder);                                   \
    if (!std::filesystem::exists(scanner_real_data_folder_)) {                                \
      if (::scanner::test_support::realDataRequired()) {                                      \
        FAIL() << "the real data set " << scanner_real_data_folder_                           \
               << " is missing, and SCANNER_REQUIRE_REAL_DATA says it must be there";         \
      }                                                                                       \
      GTEST_SKIP() << "real data not found at " << scanner_real_data_folder_                  \
                   << " (the data sets belong in ../shared/data/real beside the repository)"; \
    }                                                                                         \
  } while (0)
