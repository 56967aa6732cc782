// The lasers' firing schedule: which lasers each trigger pulse fires, in a cycle, and the wiring of
// laser ids to the microcontroller's outputs. ROS-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace scanner {

// Pulse k fires steps[k % steps.size()]: the laser ids of that step (empty: every laser off, a
// frame of ambient light alone).
struct LaserSchedule {
  std::vector<std::vector<int>> steps;
};

// A schedule from its name or its steps, for the lasers wired to `outputs` (outputs[i]: the laser
// id on output i):
//   alternate          one laser per frame in output order (the cross-line projector: A, B, A, ...)
//   alternate_ambient  the same, then a frame with every laser off (for ambient subtraction)
//   all                every laser in every frame (the coded projector's single shot)
//   "0 | 1 | -"        explicit steps separated by '|', laser ids by spaces or commas, '-' for none
// Throws std::invalid_argument naming the text and what is wrong (an id that is no number, no
// step, more than 8 steps, an id not wired to an output).
LaserSchedule parseLaserSchedule(const std::string& text, const std::vector<int>& outputs);

// The device's masks (bit i: output i) of each step. Throws std::invalid_argument for an id with
// no output.
std::vector<uint16_t> scheduleMasks(const LaserSchedule& schedule, const std::vector<int>& outputs);

// Checks the wiring against the calibration's lasers: every output's laser must be calibrated and
// no laser wired twice. Throws std::invalid_argument naming the laser and the calibration's ids.
void checkLaserOutputs(const std::vector<int>& outputs, const std::vector<int>& calibrated_ids,
                       const std::string& calibration_source);

// "0 | 1 | -": the schedule in the explicit form.
std::string scheduleToString(const LaserSchedule& schedule);

}  // namespace scanner
