// The lasers' firing schedule: which lasers each trigger pulse fires, in a cycle, and the wiring of
// laser ids to the microcontroller's outputs (an output may drive a group of lasers: the coded
// projector's sheets of one colour). ROS-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scanner/core/calibration.h"

namespace scanner {

// wiring[i]: the laser ids output i (bit i of the device's masks) drives, in id order; every
// output drives at least one laser and no laser is on two outputs.
using LaserWiring = std::vector<std::vector<int>>;

// The wiring from one entry per output (the nodes' `outputs` parameter): a laser id ("3") drives
// that laser, a colour ("red", one of laserColors()) every calibrated laser of that colour, in id
// order. Throws std::invalid_argument naming the entry, what is wrong and how to fix it: no entry
// or more than 16, an entry that is neither an id nor a colour, an id the calibration lacks (with
// its ids), a colour no calibrated laser has (with its colours), a laser on two outputs.
LaserWiring parseLaserWiring(const std::vector<std::string>& entries,
                             const std::vector<Laser>& calibrated,
                             const std::string& calibration_source);

// The same without a calibration: every entry must be a laser id (>= 0), taken as it is. Throws
// std::invalid_argument as above, and for a colour (it needs the calibration's lasers).
LaserWiring parseLaserWiring(const std::vector<std::string>& entries);

// The output that drives `laser_id`, or -1 when none does.
int outputOfLaser(const LaserWiring& wiring, int laser_id);

// The laser ids a device mask fires (bit i: every laser of output i; bits beyond the wiring are
// ignored), sorted.
std::vector<int> laserIdsOfMask(uint16_t mask, const LaserWiring& wiring);

// "[0, 1]", with a group of more than one laser in brackets: "[[0, 6, 12], [1, 7]]".
std::string wiringToString(const LaserWiring& wiring);

// Pulse k fires steps[k % steps.size()]: the laser ids of that step, sorted (empty: every laser
// off, a frame of ambient light alone).
struct LaserSchedule {
  std::vector<std::vector<int>> steps;
};

// A schedule from its name or its steps, for the lasers wired as `wiring`:
//   alternate          one output's lasers per frame in output order (the cross-line projector:
//                      A, B, A, ...; the coded one wired by colour: one colour per frame)
//   alternate_ambient  the same, then a frame with every laser off (for ambient subtraction)
//   all                every output in every frame (the coded projector's single shot)
//   "0 | 1 | -"        explicit steps separated by '|', laser ids by spaces or commas, '-' for none;
//                      a laser fires its whole output, so its step holds every laser of the output
// Throws std::invalid_argument naming the text and what is wrong (an id that is no number, no
// step, more than 8 steps, an id not wired to an output, a wiring that is not 1..16 outputs).
LaserSchedule parseLaserSchedule(const std::string& text, const LaserWiring& wiring);

// The device's masks (bit i: output i) of each step. Throws std::invalid_argument for an id with
// no output, and for a step that holds some but not all lasers of an output (the device fires
// them all: the step would not say what fired).
std::vector<uint16_t> scheduleMasks(const LaserSchedule& schedule, const LaserWiring& wiring);

// "0 | 1 | -": the schedule in the explicit form.
std::string scheduleToString(const LaserSchedule& schedule);

}  // namespace scanner
