#include "scanner/core/yaml_strict.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace scanner {
namespace {

std::string lineOf(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return "";
  return " (line " + std::to_string(mark.line + 1) + ")";
}

// std::to_string would print 1e-9 as "0.000000", which reads as a contradiction next to "must
// be positive".
std::string formatNumber(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace

YAML::Node StrictMap::child(const std::string& key) const {
  // Through a const node: yaml-cpp's non-const operator[] would add the key it looks for.
  const YAML::Node& self = node_;
  return self[key];
}

StrictMap::StrictMap(const YAML::Node& node, std::string source, std::string path)
    : node_(node), source_(std::move(source)), path_(std::move(path)) {
  if (!node_.IsMap()) {
    throw ConfigError(source_ + ": '" + (path_.empty() ? std::string("<root>") : path_) + "'" +
                      lineOf(node_) + ": must be a mapping of keys to values");
  }
}

std::string StrictMap::keyPath(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void StrictMap::fail(const std::string& key, const std::string& message) const {
  const YAML::Node value = child(key);
  throw ConfigError(source_ + ": '" + keyPath(key) + "'" + lineOf(value.IsDefined() ? value : node_) + ": " +
                    message);
}

bool StrictMap::defined(const std::string& key) const { return child(key).IsDefined(); }

bool StrictMap::has(const std::string& key) const {
  const YAML::Node value = child(key);
  return value.IsDefined() && !value.IsNull();
}

YAML::Node StrictMap::node(const std::string& key) {
  const YAML::Node value = child(key);
  if (!value.IsDefined()) {
    throw ConfigError(source_ + ": '" + keyPath(key) + "' is missing" + lineOf(node_) +
                      "; add it (see the shipped files under config/ for an example)");
  }
  used_.push_back(key);
  return value;
}

StrictMap StrictMap::map(const std::string& key) { return StrictMap(node(key), source_, keyPath(key)); }

std::vector<StrictMap> StrictMap::listOfMaps(const std::string& key) {
  const YAML::Node list = node(key);
  if (!list.IsSequence()) fail(key, "must be a list");
  std::vector<StrictMap> out;
  for (size_t i = 0; i < list.size(); ++i) {
    out.emplace_back(list[i], source_, keyPath(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

double StrictMap::number(const std::string& key) {
  const YAML::Node n = node(key);
  double value = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, value) || !std::isfinite(value)) {
    fail(key, "must be a finite number");
  }
  return value;
}

double StrictMap::number(const std::string& key, double fallback) {
  return defined(key) ? number(key) : fallback;
}

double StrictMap::positive(const std::string& key) {
  const double v = number(key);
  if (!(v > 0.0)) fail(key, "must be positive, not " + formatNumber(v));
  return v;
}

double StrictMap::positive(const std::string& key, double fallback) {
  return defined(key) ? positive(key) : fallback;
}

double StrictMap::nonNegative(const std::string& key, double fallback) {
  const double v = number(key, fallback);
  if (v < 0.0) fail(key, "must not be negative, not " + formatNumber(v));
  return v;
}

double StrictMap::inRange(const std::string& key, double lo, double hi) {
  const double v = number(key);
  if (v < lo || v > hi) {
    std::ostringstream msg;
    msg << "must lie in [" << lo << ", " << hi << "], not " << v;
    fail(key, msg.str());
  }
  return v;
}

double StrictMap::inRange(const std::string& key, double lo, double hi, double fallback) {
  return defined(key) ? inRange(key, lo, hi) : fallback;
}

int StrictMap::integer(const std::string& key) {
  const YAML::Node n = node(key);
  long long value = 0;
  if (!n.IsScalar() || !YAML::convert<long long>::decode(n, value)) {
    fail(key, "must be an integer");
  }
  return static_cast<int>(value);
}

int StrictMap::integer(const std::string& key, int fallback) {
  return defined(key) ? integer(key) : fallback;
}

int StrictMap::integerInRange(const std::string& key, int lo, int hi, int fallback) {
  if (!defined(key)) return fallback;
  // Read as a number first, so that a fraction or a huge value is reported as such rather than
  // rounded or wrapped into an int.
  const double v = number(key);
  std::ostringstream msg;
  msg.precision(15);
  if (v != std::floor(v)) {
    msg << "is " << v << "; it must be a whole number in " << lo << ".." << hi;
    fail(key, msg.str());
  }
  if (v < lo || v > hi) {
    msg << "must lie in " << lo << ".." << hi << ", not " << v;
    fail(key, msg.str());
  }
  return static_cast<int>(v);
}

bool StrictMap::boolean(const std::string& key, bool fallback) {
  if (!defined(key)) return fallback;
  const YAML::Node n = node(key);
  bool value = false;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, value)) fail(key, "must be true or false");
  return value;
}

std::string StrictMap::text(const std::string& key) {
  const YAML::Node n = node(key);
  if (!n.IsScalar()) fail(key, "must be a string");
  return n.as<std::string>();
}

std::string StrictMap::text(const std::string& key, const std::string& fallback) {
  return defined(key) ? text(key) : fallback;
}

std::string StrictMap::choice(const std::string& key, const std::vector<std::string>& choices) {
  const std::string value = text(key);
  if (std::find(choices.begin(), choices.end(), value) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    fail(key, "is '" + value + "'; it must be one of: " + list);
  }
  return value;
}

std::string StrictMap::choice(const std::string& key, const std::vector<std::string>& choices,
                              const std::string& fallback) {
  return defined(key) ? choice(key, choices) : fallback;
}

std::vector<double> StrictMap::numbers(const std::string& key, size_t count) {
  const YAML::Node n = node(key);
  if (!n.IsSequence() || n.size() != count) {
    fail(key, "must be a list of " + std::to_string(count) + " numbers");
  }
  std::vector<double> out(count);
  for (size_t i = 0; i < count; ++i) {
    if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], out[i]) ||
        !std::isfinite(out[i])) {
      fail(key, "element " + std::to_string(i) + " must be a finite number");
    }
  }
  return out;
}

Vector3 StrictMap::vector3(const std::string& key) {
  const auto v = numbers(key, 3);
  return Vector3(v[0], v[1], v[2]);
}

Vector3 StrictMap::vector3(const std::string& key, const Vector3& fallback) {
  return defined(key) ? vector3(key) : fallback;
}

Vector3 StrictMap::unitVector3(const std::string& key) {
  const Vector3 v = vector3(key);
  const double norm = v.norm();
  if (std::abs(norm - 1.0) > 1e-6) {
    std::ostringstream msg;
    msg.precision(9);
    msg << "must be a unit vector, but its norm is " << norm << "; divide it by its norm";
    fail(key, msg.str());
  }
  return v / norm;
}

void StrictMap::finish() const {
  std::string unknown;
  std::vector<std::string> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.as<std::string>();
    // yaml-cpp keeps duplicate keys and lookups return the first, so a second copy (often a
    // forgotten edit) would otherwise be ignored without a word.
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
      throw ConfigError(source_ + ": '" + keyPath(key) + "'" + lineOf(it->first) +
                        " appears a second time in the same mapping; keep only one");
    }
    seen.push_back(key);
    if (std::find(used_.begin(), used_.end(), key) == used_.end()) {
      unknown += (unknown.empty() ? "'" : ", '") + keyPath(key) + "'" + lineOf(it->first);
    }
  }
  if (!unknown.empty()) {
    throw ConfigError(source_ + ": unknown key " + unknown +
                      "; check its spelling against the documented keys (a misspelt key would "
                      "otherwise be silently ignored)");
  }
}

YAML::Node parseYaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not valid YAML at line " + std::to_string(e.mark.line + 1) +
                      ", column " + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

std::string readTextFile(const std::string& path, const std::string& what) {
  if (path.empty()) throw ConfigError("no " + what + " is given (an empty path); give its path");
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the " + what + "; check the path");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

YAML::Node loadYamlFile(const std::string& path) {
  return parseYaml(readTextFile(path, "file"), path);
}

}  // namespace scanner
