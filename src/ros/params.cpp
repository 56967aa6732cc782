#include "scanner/ros/params.h"

#include <charconv>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "scanner/ros/recorded_scan.h"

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

int ParamReader::integer(const std::string& name, int fallback, int lo, int hi) {
  asked_.insert(name);
  XmlRpc::XmlRpcValue value;
  if (!nh_.getParam(name, value)) return fallback;
  std::ostringstream range;
  range << "; it must be a whole number in [" << lo << ", " << hi << "]";
  if (value.getType() != XmlRpc::XmlRpcValue::TypeInt) {
    std::ostringstream msg;
    msg << "parameter '" << nh_.resolveName(name) << "' is ";
    if (value.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
      msg << static_cast<double>(value);
    } else {
      msg << "not a number";
    }
    throw std::invalid_argument(msg.str() + range.str());
  }
  const int v = static_cast<int>(value);
  if (v < lo || v > hi) {
    throw std::invalid_argument("parameter '" + nh_.resolveName(name) + "' is " +
                                std::to_string(v) + range.str());
  }
  return v;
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

namespace {

// A parameter's value as YAML, numbers in their shortest exact text.
YAML::Node toYamlNode(XmlRpc::XmlRpcValue& v) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean: return YAML::Node(static_cast<bool>(v));
    case XmlRpc::XmlRpcValue::TypeInt: return YAML::Node(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble: {
      char buf[64];
      const auto r = std::to_chars(buf, buf + sizeof(buf), static_cast<double>(v));
      return YAML::Node(std::string(buf, r.ptr));
    }
    case XmlRpc::XmlRpcValue::TypeString: {
      YAML::Node n(static_cast<std::string>(v));
      n.SetStyle(YAML::EmitterStyle::Flow);
      return n;
    }
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node n(YAML::NodeType::Sequence);
      for (int i = 0; i < v.size(); ++i) n.push_back(toYamlNode(v[i]));
      return n;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node n(YAML::NodeType::Map);
      for (auto& kv : v) n[kv.first] = toYamlNode(kv.second);
      return n;
    }
    default: return YAML::Node();
  }
}

}  // namespace

std::optional<SettingsLayer> ParamReader::recordedSettings(const char* topic, std::string* note) {
  const std::string source = optional<std::string>("settings", "");
  if (source.empty()) return std::nullopt;
  const std::string bag = bagOfSource(source);
  if (bag.empty()) {
    throw std::invalid_argument("parameter '" + nh_.resolveName("settings") + "' is '" + source +
                                "'; give bag:FILE, the bag whose settings to start from");
  }
  std::optional<SettingsLayer> recorded = readRecordedScan(bag).stage(topic);
  if (!recorded) *note = missingSettingsNote(bag, topic);
  return recorded;
}

SettingsLayer ParamReader::settingsLayer(const std::vector<std::string>& keys) {
  YAML::Node layer(YAML::NodeType::Map);
  for (const std::string& key : keys) {
    asked_.insert(key);
    XmlRpc::XmlRpcValue value;
    if (nh_.getParam(key, value)) layer[key] = toYamlNode(value);
  }
  SettingsLayer out;
  out.source = "parameters of " + nh_.getNamespace();
  if (layer.size() > 0) out.yaml = YAML::Dump(layer);
  return out;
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
