#include "scanner/core/laser_schedule.h"

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace scanner {
namespace {

constexpr size_t kMaxSteps = 8;  // the firmware's kMaxScheduleSteps
constexpr size_t kMaxOutputs = 16;  // the firmware's kMaxLasers

std::string idList(const std::vector<int>& ids) {
  std::ostringstream s;
  for (size_t i = 0; i < ids.size(); ++i) s << (i ? ", " : "") << ids[i];
  return "[" + s.str() + "]";
}

std::string nameList(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

// A whole integer ("7", not "7a" or "red").
bool parseInteger(const std::string& text, int* value) {
  size_t used = 0;
  try {
    *value = std::stoi(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size();
}

std::string outputName(size_t output) { return "laser output " + std::to_string(output); }

// Both forms of parseLaserWiring; calibrated == nullptr: no calibration at hand.
LaserWiring wiringOf(const std::vector<std::string>& entries, const std::vector<Laser>* calibrated,
                     const std::string& calibration_source) {
  if (entries.empty() || entries.size() > kMaxOutputs) {
    throw std::invalid_argument(
        "the laser outputs list " + std::to_string(entries.size()) + " entries; give one per "
        "output, 1.." + std::to_string(kMaxOutputs) + " of them, each a laser id or a colour (e.g. "
        "[0, 1] or [red, yellow, green, cyan, blue, magenta])");
  }
  std::vector<int> calibrated_ids;
  std::set<std::string> calibrated_colors;
  if (calibrated) {
    for (const Laser& l : *calibrated) {
      calibrated_ids.push_back(l.id);
      calibrated_colors.insert(l.color);
    }
    std::sort(calibrated_ids.begin(), calibrated_ids.end());
  }
  LaserWiring wiring;
  std::map<int, size_t> output_of;  // laser id -> the output that drives it
  for (size_t i = 0; i < entries.size(); ++i) {
    const std::string entry = trim(entries[i]);
    std::vector<int> group;
    int id = 0;
    const auto& colors = laserColors();
    if (parseInteger(entry, &id)) {
      if (id < 0) {
        throw std::invalid_argument(outputName(i) + " drives laser " + entry + "; laser ids are "
                                    ">= 0");
      }
      if (calibrated && std::find(calibrated_ids.begin(), calibrated_ids.end(), id) ==
                            calibrated_ids.end()) {
        throw std::invalid_argument(outputName(i) + " drives laser " + std::to_string(id) +
                                    ", which the calibration " + calibration_source +
                                    " lacks (its lasers: " + idList(calibrated_ids) +
                                    "); fix the outputs or calibrate that laser");
      }
      group.push_back(id);
    } else if (std::find(colors.begin(), colors.end(), entry) != colors.end()) {
      if (!calibrated) {
        throw std::invalid_argument(outputName(i) + "'s entry '" + entry + "' is a colour; "
                                    "which lasers have it comes from the calibration, so give "
                                    "the calibration too, or list laser ids");
      }
      for (const Laser& l : *calibrated) {
        if (l.color == entry) group.push_back(l.id);
      }
      if (group.empty()) {
        throw std::invalid_argument(
            outputName(i) + " drives every " + entry + " laser, but the calibration " +
            calibration_source + " has none (its colours: " +
            nameList({calibrated_colors.begin(), calibrated_colors.end()}) +
            "); fix the outputs or the lasers' colours in the calibration");
      }
      std::sort(group.begin(), group.end());
    } else {
      throw std::invalid_argument(outputName(i) + "'s entry '" + entry + "' is neither a laser id "
                                  "nor a colour (" + nameList(colors) + "); write an id such as "
                                  "0 or a colour such as red");
    }
    for (int laser : group) {
      const auto [at, fresh] = output_of.emplace(laser, i);
      if (!fresh) {
        throw std::invalid_argument(
            "laser " + std::to_string(laser) + " is wired to more than one output: output " +
            std::to_string(at->second) + " ('" + trim(entries[at->second]) + "') and output " +
            std::to_string(i) + " ('" + entry + "'); wire each laser to one output only");
      }
    }
    wiring.push_back(group);
  }
  return wiring;
}

void checkWiring(const LaserWiring& wiring) {
  if (wiring.empty() || wiring.size() > kMaxOutputs) {
    throw std::invalid_argument("the laser wiring has " + std::to_string(wiring.size()) +
                                " outputs; the device has 1.." + std::to_string(kMaxOutputs));
  }
  for (size_t i = 0; i < wiring.size(); ++i) {
    if (wiring[i].empty()) throw std::invalid_argument(outputName(i) + " drives no laser");
  }
}

}  // namespace

LaserWiring parseLaserWiring(const std::vector<std::string>& entries,
                             const std::vector<Laser>& calibrated,
                             const std::string& calibration_source) {
  return wiringOf(entries, &calibrated, calibration_source);
}

LaserWiring parseLaserWiring(const std::vector<std::string>& entries) {
  return wiringOf(entries, nullptr, "");
}

int outputOfLaser(const LaserWiring& wiring, int laser_id) {
  for (size_t i = 0; i < wiring.size(); ++i) {
    if (std::find(wiring[i].begin(), wiring[i].end(), laser_id) != wiring[i].end()) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

std::vector<int> laserIdsOfMask(uint16_t mask, const LaserWiring& wiring) {
  std::vector<int> ids;
  for (size_t i = 0; i < wiring.size() && i < kMaxOutputs; ++i) {
    if (mask & (1u << i)) ids.insert(ids.end(), wiring[i].begin(), wiring[i].end());
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::string wiringToString(const LaserWiring& wiring) {
  std::ostringstream s;
  for (size_t i = 0; i < wiring.size(); ++i) {
    s << (i ? ", " : "") << (wiring[i].size() == 1 ? std::to_string(wiring[i][0])
                                                    : idList(wiring[i]));
  }
  return "[" + s.str() + "]";
}

LaserSchedule parseLaserSchedule(const std::string& text, const LaserWiring& wiring) {
  checkWiring(wiring);
  LaserSchedule schedule;
  const std::string name = trim(text);
  if (name == "alternate" || name == "alternate_ambient") {
    schedule.steps = wiring;
    if (name == "alternate_ambient") schedule.steps.push_back({});
  } else if (name == "all") {
    schedule.steps.push_back(laserIdsOfMask(static_cast<uint16_t>((1u << wiring.size()) - 1),
                                            wiring));
  } else {
    std::stringstream steps(name);
    std::string step;
    while (std::getline(steps, step, '|')) {
      std::string ids = trim(step);
      std::replace(ids.begin(), ids.end(), ',', ' ');
      schedule.steps.emplace_back();
      if (ids == "-") continue;
      std::istringstream in(ids);
      std::string token;
      while (in >> token) {
        int id = 0;
        if (!parseInteger(token, &id)) {
          throw std::invalid_argument(
              "laser schedule '" + text + "': '" + token +
              "' is no laser id; use alternate, alternate_ambient, all, or steps like \"0 | 1 | -\"");
        }
        schedule.steps.back().push_back(id);
      }
      if (schedule.steps.back().empty()) {
        throw std::invalid_argument("laser schedule '" + text +
                                    "' has an empty step; write '-' for a frame with every laser off");
      }
    }
    if (!name.empty() && name.back() == '|') {
      throw std::invalid_argument("laser schedule '" + text + "' ends with '|'; write '-' for a "
                                  "frame with every laser off");
    }
    // A laser fires its whole output: the step holds every laser that fires.
    for (auto& ids : schedule.steps) {
      uint16_t mask = 0;
      for (int id : ids) {
        const int output = outputOfLaser(wiring, id);
        if (output < 0) {
          throw std::invalid_argument("the laser schedule fires laser " + std::to_string(id) +
                                      ", which is wired to no output (outputs: " +
                                      wiringToString(wiring) + ")");
        }
        mask |= static_cast<uint16_t>(1u << output);
      }
      ids = laserIdsOfMask(mask, wiring);
    }
  }
  for (auto& ids : schedule.steps) std::sort(ids.begin(), ids.end());
  if (schedule.steps.empty()) {
    throw std::invalid_argument("laser schedule is empty; use alternate, alternate_ambient, all, "
                                "or steps like \"0 | 1 | -\"");
  }
  if (schedule.steps.size() > kMaxSteps) {
    throw std::invalid_argument("laser schedule '" + text + "' has " +
                                std::to_string(schedule.steps.size()) + " steps; the device "
                                "holds at most " + std::to_string(kMaxSteps));
  }
  return schedule;
}

std::vector<uint16_t> scheduleMasks(const LaserSchedule& schedule, const LaserWiring& wiring) {
  std::vector<uint16_t> masks;
  for (size_t k = 0; k < schedule.steps.size(); ++k) {
    const std::vector<int>& step = schedule.steps[k];
    uint16_t mask = 0;
    for (int id : step) {
      const int output = outputOfLaser(wiring, id);
      if (output < 0) {
        throw std::invalid_argument("the laser schedule fires laser " + std::to_string(id) +
                                    ", which is wired to no output (outputs: " +
                                    wiringToString(wiring) + ")");
      }
      for (int shared : wiring[output]) {
        if (std::find(step.begin(), step.end(), shared) == step.end()) {
          throw std::invalid_argument(
              "laser schedule step " + std::to_string(k) + " " + idList(step) + " fires laser " +
              std::to_string(id) + " but not laser " + std::to_string(shared) + ", which shares " +
              outputName(output) + "; a step fires whole outputs, so list every laser of it "
              "(parseLaserSchedule does)");
        }
      }
      mask |= static_cast<uint16_t>(1u << output);
    }
    masks.push_back(mask);
  }
  return masks;
}

std::string scheduleToString(const LaserSchedule& schedule) {
  std::ostringstream s;
  for (size_t k = 0; k < schedule.steps.size(); ++k) {
    s << (k ? " | " : "");
    if (schedule.steps[k].empty()) s << "-";
    for (size_t i = 0; i < schedule.steps[k].size(); ++i) s << (i ? " " : "") << schedule.steps[k][i];
  }
  return s.str();
}

}  // namespace scanner
