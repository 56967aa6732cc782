// Shared by the rostest nodes: the latest report of every diagnostic task on /diagnostics.
#pragma once

#include <map>
#include <string>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>

namespace scanner {
namespace test_support {

class DiagnosticsCollector {
 public:
  explicit DiagnosticsCollector(ros::NodeHandle nh)
      : sub_(nh.subscribe<diagnostic_msgs::DiagnosticArray>(
            "/diagnostics", 100, [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
              for (const auto& st : m->status) statuses_[st.name] = st;
            })) {}

  // Every task's latest status, by name ("line_extractor: frames", ...).
  std::map<std::string, diagnostic_msgs::DiagnosticStatus>& statuses() { return statuses_; }
  // The value of `key` in task `status`'s latest report, or `missing`.
  std::string value(const std::string& status, const std::string& key,
                    const std::string& missing = "(none)") const {
    const auto it = statuses_.find(status);
    if (it == statuses_.end()) return missing;
    for (const auto& kv : it->second.values) {
      if (kv.key == key) return kv.value;
    }
    return missing;
  }

 private:
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> statuses_;
  ros::Subscriber sub_;
};

}  // namespace test_support
}  // namespace scanner
