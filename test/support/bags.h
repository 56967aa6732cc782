// Shared by the tests that damage a recording on purpose: a copy of a bag without some of its
// topics (as a bag recorded without them would be).
#pragma once

#include <set>
#include <string>

#include <rosbag/bag.h>
#include <rosbag/view.h>

namespace scanner {
namespace test_support {

inline void copyBagWithout(const std::string& from, const std::string& to,
                           const std::set<std::string>& left_out) {
  rosbag::Bag in(from), out(to, rosbag::bagmode::Write);
  for (const rosbag::MessageInstance& m : rosbag::View(in)) {
    if (!left_out.count(m.getTopic())) {
      out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
    }
  }
}

}  // namespace test_support
}  // namespace scanner
