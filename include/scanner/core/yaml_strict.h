// Strict reading of YAML configuration: every key must be known and used exactly once, every
// value checked, and every error names the file, the key path and the line, and says how to fix
// it. Shared by the calibration, scene and rig loaders. Include only from .cpp files.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "scanner/core/types.h"

namespace scanner {

// Thrown by every configuration loader; what() names the file, key and fix.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A YAML mapping whose keys are consumed one by one. finish() rejects the keys nobody asked for,
// which is how a typo'd key is caught.
class StrictMap {
 public:
  // `source` names the file, `path` the key path of this map inside it ("" for the root).
  StrictMap(const YAML::Node& node, std::string source, std::string path);

  // True when the key is present with a non-null value.
  bool has(const std::string& key) const;
  // True when the key is present at all; the optional readers below return their fallback
  // only when it is absent, so `key: ~` is an error for a number, not a silent default.
  bool defined(const std::string& key) const;
  // The raw node of a required key (marks it used). Throws ConfigError when it is missing.
  YAML::Node node(const std::string& key);
  StrictMap map(const std::string& key);
  std::vector<StrictMap> listOfMaps(const std::string& key);

  double number(const std::string& key);
  double number(const std::string& key, double fallback);
  double positive(const std::string& key);
  double positive(const std::string& key, double fallback);
  double nonNegative(const std::string& key, double fallback);
  double inRange(const std::string& key, double lo, double hi);
  double inRange(const std::string& key, double lo, double hi, double fallback);
  int integer(const std::string& key);
  int integer(const std::string& key, int fallback);
  // A whole number in [lo, hi] (2.7 is an error, not 2 or 3), or the fallback when absent.
  int integerInRange(const std::string& key, int lo, int hi, int fallback);
  bool boolean(const std::string& key, bool fallback);
  std::string text(const std::string& key);
  std::string text(const std::string& key, const std::string& fallback);
  // One of `choices`; the error lists them.
  std::string choice(const std::string& key, const std::vector<std::string>& choices);
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     const std::string& fallback);
  std::vector<double> numbers(const std::string& key, size_t count);
  Vector3 vector3(const std::string& key);
  Vector3 vector3(const std::string& key, const Vector3& fallback);
  // A 3-vector that must have unit length within 1e-6 (the error gives the norm).
  Vector3 unitVector3(const std::string& key);

  // Throws ConfigError naming every key of this map that was never read.
  void finish() const;

  // "file: 'a.b' (line N): message" for the given key of this map.
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  std::string keyPath(const std::string& key) const;
  const std::string& source() const { return source_; }

 private:
  YAML::Node child(const std::string& key) const;

  YAML::Node node_;
  std::string source_;
  std::string path_;
  std::vector<std::string> used_;
};

// Parses YAML text; a syntax error becomes a ConfigError with the line and column.
YAML::Node parseYaml(const std::string& text, const std::string& source);
// The whole text of a file; a missing or unreadable file is a ConfigError naming `what` it is.
std::string readTextFile(const std::string& path, const std::string& what);
// Reads and parses a file; a missing or unreadable file is a ConfigError.
YAML::Node loadYamlFile(const std::string& path);

}  // namespace scanner
