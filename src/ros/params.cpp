#include "scanner/ros/params.h"

#include <sstream>
#include <vector>

namespace scanner {

double ParamReader::inRange(const std::string& name, double fallback, double lo, double hi) {
  const double value = optional<double>(name, fallback);
  if (value < lo || value > hi) {
    std::ostringstream msg;
    msg << "parameter '" << nh_.resolveName(name) << "' is " << value << "; it must lie in [" << lo
        << ", " << hi << "]";
    throw std::invalid_argument(msg.str());
  }
  return value;
}

std::vector<std::string> ParamReader::requiredIdsOrNames(const std::string& name) {
  XmlRpc::XmlRpcValue list = required<XmlRpc::XmlRpcValue>(name);
  const std::string usage = "; give a list of integers or names, e.g. [0, 1] or [red, yellow]";
  if (list.getType() != XmlRpc::XmlRpcValue::TypeArray) {
    throw std::invalid_argument("parameter '" + nh_.resolveName(name) + "' is no list" + usage);
  }
  std::vector<std::string> entries;
  for (int i = 0; i < list.size(); ++i) {
    XmlRpc::XmlRpcValue& v = list[i];
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
      entries.push_back(std::to_string(static_cast<int>(v)));
    } else if (v.getType() == XmlRpc::XmlRpcValue::TypeString) {
      entries.push_back(static_cast<std::string>(v));
    } else {
      throw std::invalid_argument("parameter '" + nh_.resolveName(name) + "' entry " +
                                  std::to_string(i) + " is neither an integer nor a string" +
                                  usage);
    }
  }
  return entries;
}

void ParamReader::rejectUnknown() const {
  std::vector<std::string> names;
  nh_.getParamNames(names);
  const std::string prefix = nh_.getNamespace() + "/";
  std::string unknown;
  for (const std::string& full : names) {
    if (full.compare(0, prefix.size(), prefix) != 0) continue;
    std::string key = full.substr(prefix.size());
    key = key.substr(0, key.find('/'));
    if (asked_.count(key) == 0 && unknown.find("'" + key + "'") == std::string::npos) {
      unknown += (unknown.empty() ? "'" : ", '") + key + "'";
    }
  }
  if (!unknown.empty()) {
    throw std::invalid_argument("unknown parameter " + unknown + " under " + nh_.getNamespace() +
                                "; check the spelling against the node's documented parameters");
  }
}

}  // namespace scanner
