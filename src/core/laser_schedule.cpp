#include "scanner/core/laser_schedule.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace scanner {
namespace {

constexpr size_t kMaxSteps = 8;  // the firmware's kMaxScheduleSteps
constexpr size_t kMaxOutputs = 16;

std::string idList(const std::vector<int>& ids) {
  std::ostringstream s;
  for (size_t i = 0; i < ids.size(); ++i) s << (i ? ", " : "") << ids[i];
  return "[" + s.str() + "]";
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

}  // namespace

LaserSchedule parseLaserSchedule(const std::string& text, const std::vector<int>& outputs) {
  if (outputs.empty() || outputs.size() > kMaxOutputs) {
    throw std::invalid_argument("the laser outputs must list 1.." + std::to_string(kMaxOutputs) +
                                " laser ids, one per output");
  }
  LaserSchedule schedule;
  const std::string name = trim(text);
  if (name == "alternate" || name == "alternate_ambient") {
    for (int id : outputs) schedule.steps.push_back({id});
    if (name == "alternate_ambient") schedule.steps.push_back({});
  } else if (name == "all") {
    schedule.steps.push_back(outputs);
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
        size_t used = 0;
        int id = 0;
        try {
          id = std::stoi(token, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != token.size()) {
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
  }
  if (schedule.steps.empty()) {
    throw std::invalid_argument("laser schedule is empty; use alternate, alternate_ambient, all, "
                                "or steps like \"0 | 1 | -\"");
  }
  if (schedule.steps.size() > kMaxSteps) {
    throw std::invalid_argument("laser schedule '" + text + "' has " +
                                std::to_string(schedule.steps.size()) + " steps; the device "
                                "holds at most " + std::to_string(kMaxSteps));
  }
  scheduleMasks(schedule, outputs);  // every id wired
  return schedule;
}

std::vector<uint16_t> scheduleMasks(const LaserSchedule& schedule, const std::vector<int>& outputs) {
  std::vector<uint16_t> masks;
  for (const auto& step : schedule.steps) {
    uint16_t mask = 0;
    for (int id : step) {
      const auto at = std::find(outputs.begin(), outputs.end(), id);
      if (at == outputs.end()) {
        throw std::invalid_argument("the laser schedule fires laser " + std::to_string(id) +
                                    ", which is wired to no output (outputs: " + idList(outputs) +
                                    ")");
      }
      mask |= static_cast<uint16_t>(1u << (at - outputs.begin()));
    }
    masks.push_back(mask);
  }
  return masks;
}

void checkLaserOutputs(const std::vector<int>& outputs, const std::vector<int>& calibrated_ids,
                       const std::string& calibration_source) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    if (std::find(calibrated_ids.begin(), calibrated_ids.end(), outputs[i]) ==
        calibrated_ids.end()) {
      throw std::invalid_argument("laser output " + std::to_string(i) + " drives laser " +
                                  std::to_string(outputs[i]) + ", which the calibration " +
                                  calibration_source + " lacks (its lasers: " +
                                  idList(calibrated_ids) +
                                  "); fix the outputs or calibrate that laser");
    }
    if (std::count(outputs.begin(), outputs.end(), outputs[i]) > 1) {
      throw std::invalid_argument("laser " + std::to_string(outputs[i]) +
                                  " is wired to more than one output: " + idList(outputs));
    }
  }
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
