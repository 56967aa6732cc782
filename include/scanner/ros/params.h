// Parameter loading for the nodes: required parameters have no default, values are range-checked
// and a parameter nobody reads is an error (a typo'd key would otherwise be silently ignored).
#pragma once

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <ros/node_handle.h>

namespace scanner {

// Reads the private parameters of one node and remembers which were asked for.
class ParamReader {
 public:
  explicit ParamReader(const ros::NodeHandle& private_nh) : nh_(private_nh) {}

  template <typename T>
  T required(const std::string& name) {
    asked_.insert(name);
    T value;
    if (!nh_.getParam(name, value)) {
      throw std::invalid_argument("parameter '" + nh_.resolveName(name) +
                                  "' is required and has no default; set it in the launch file "
                                  "or with _" + name + ":=VALUE");
    }
    return value;
  }

  template <typename T>
  T optional(const std::string& name, const T& fallback) {
    asked_.insert(name);
    T value;
    if (!nh_.hasParam(name)) return fallback;
    if (!nh_.getParam(name, value)) {
      throw std::invalid_argument("parameter '" + nh_.resolveName(name) + "' has the wrong type");
    }
    return value;
  }

  double inRange(const std::string& name, double fallback, double lo, double hi);

  // A required list of integers and strings (YAML "[0, 1]" or "[red, yellow]"), each entry as
  // text: "0", "red". Throws std::invalid_argument naming the parameter when it is missing, no
  // list, or holds another type.
  std::vector<std::string> requiredIdsOrNames(const std::string& name);

  // Throws std::invalid_argument naming every private parameter that was set but never read.
  void rejectUnknown() const;

 private:
  ros::NodeHandle nh_;
  std::set<std::string> asked_;
};

}  // namespace scanner
