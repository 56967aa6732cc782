// The end of a rostest's main: the scan's files go once every test passed. Header-only.
#pragma once

#include <string>

#include <gtest/gtest.h>
#include <ros/ros.h>

#include "processes.h"

namespace scanner {
namespace test_support {

// Runs the tests, then removes the files of the scan the test node's private `output` parameter
// names (FILE.ply: its PCD, frames, bag and rebuilds beside it; removeFilesStartingWith) unless a
// test failed. Returns RUN_ALL_TESTS()'s result.
inline int runTestsThenRemoveTheScan() {
  const int result = RUN_ALL_TESTS();
  std::string output;
  if (ros::NodeHandle("~").getParam("output", output) && output.size() > 4) {
    removeFilesStartingWith(output.substr(0, output.size() - 4), result != 0);
  }
  return result;
}

}  // namespace test_support
}  // namespace scanner
