// Parameter loading for the nodes: required parameters have no default, values are range-checked
// and a parameter nobody reads is an error (a typo'd key would otherwise be silently ignored).
#pragma once

#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "scanner/core/stage_settings.h"

namespace scanner {

// The private parameter every node of a scan takes, read by its ScanStage (scan_stage.h): stop on
// its own once the scan has ended. Every ParamReader accepts it.
constexpr char kExitWhenDoneParam[] = "exit_when_done";

// Reads the private parameters of one node and remembers which were asked for.
class ParamReader {
 public:
  explicit ParamReader(const ros::NodeHandle& private_nh) : nh_(private_nh) {
    asked_.insert(kExitWhenDoneParam);
  }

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

  // A number in [lo, hi], or the fallback when the parameter is not set.
  double inRange(const std::string& name, double fallback, double lo, double hi);
  // A whole number in [lo, hi], or the fallback when the parameter is not set. A parameter given
  // with a fraction (2.7) or as text is an error, not rounded.
  int integer(const std::string& name, int fallback, int lo, int hi);

  // A required list of integers and strings (YAML "[0, 1]" or "[red, yellow]"), each entry as
  // text: "0", "red". Throws std::invalid_argument naming the parameter when it is missing, no
  // list, or holds another type.
  std::vector<std::string> requiredIdsOrNames(const std::string& name);

  // The parameters among `keys` (a stage's settings keys, core/stage_settings.h) that are set, as
  // a layer of YAML over the stage's defaults or recording ("" when none is set); they count as
  // read.
  SettingsLayer settingsLayer(const std::vector<std::string>& keys);

  // A node's settings: the defaults, or with the parameter `settings: bag:FILE` what that bag
  // recorded on `topic` (the defaults, said so in the origin, when it recorded none: a bag made
  // before they were; a recording's missing keys from recorded_base); then `layers` (files the
  // node's parameters name); then the node's parameters of the settings' names. Throws
  // std::invalid_argument or ConfigError naming the parameter or key.
  template <class Settings>
  ResolvedSettings<Settings> settings(const char* topic, const Settings& defaults,
                                      const Settings& recorded_base,
                                      std::vector<SettingsLayer> layers,
                                      SettingsReader<Settings> read) {
    std::string note;
    const std::optional<SettingsLayer> recorded = recordedSettings(topic, &note);
    layers.push_back(settingsLayer(settingsKeys(toYaml(defaults))));
    ResolvedSettings<Settings> r = resolveSettings(defaults, recorded, recorded_base, layers, read);
    if (!note.empty()) r.origin = note;
    return r;
  }

  // Throws std::invalid_argument naming every private parameter that was set but never read.
  void rejectUnknown() const;

 private:
  // The parameter `settings` (bag:FILE): the bag's recording on `topic`, if any; *note set
  // when the bag has none.
  std::optional<SettingsLayer> recordedSettings(const char* topic, std::string* note);

  ros::NodeHandle nh_;
  std::set<std::string> asked_;
};

}  // namespace scanner
