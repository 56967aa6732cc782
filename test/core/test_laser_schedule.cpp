#include <gtest/gtest.h>

#include "scanner/core/laser_schedule.h"

namespace scanner {
namespace {

const LaserWiring kCross = {{0}, {1}};

// Lasers with ids and colours only (the wiring needs nothing else).
std::vector<Laser> lasers(const std::vector<std::pair<int, std::string>>& ids_and_colors) {
  std::vector<Laser> out;
  for (const auto& [id, color] : ids_and_colors) {
    Laser l;
    l.id = id;
    l.color = color;
    out.push_back(l);
  }
  return out;
}

// Six sheets in three colours, listed out of id order as a calibration file may list them.
const std::vector<Laser> kSheets =
    lasers({{3, "red"}, {0, "red"}, {1, "green"}, {4, "green"}, {2, "blue"}, {5, "red"}});

// The message of the std::invalid_argument `f` throws, or "accepted".
template <typename F>
std::string errorOf(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(LaserSchedule, NamedSchedules) {
  EXPECT_EQ(parseLaserSchedule("alternate", kCross).steps,
            (std::vector<std::vector<int>>{{0}, {1}}));
  EXPECT_EQ(parseLaserSchedule(" alternate_ambient ", kCross).steps,
            (std::vector<std::vector<int>>{{0}, {1}, {}}));
  EXPECT_EQ(parseLaserSchedule("all", kCross).steps, (std::vector<std::vector<int>>{{0, 1}}));
  EXPECT_EQ(scheduleMasks(parseLaserSchedule("alternate_ambient", kCross), kCross),
            (std::vector<uint16_t>{0x1, 0x2, 0x0}));
}

TEST(LaserSchedule, ExplicitStepsAndTheirMasks) {
  const LaserWiring wiring = {{7}, {3}, {5}};  // laser 7 on output 0, 3 on 1, 5 on 2
  const LaserSchedule s = parseLaserSchedule("7 | 3,5 | - | 5", wiring);
  ASSERT_EQ(s.steps.size(), 4u);
  EXPECT_EQ(scheduleMasks(s, wiring), (std::vector<uint16_t>{0x1, 0x6, 0x0, 0x4}));
  EXPECT_EQ(scheduleToString(s), "7 | 3 5 | - | 5");
  EXPECT_EQ(parseLaserSchedule(scheduleToString(s), wiring).steps, s.steps);
}

TEST(LaserSchedule, BadTextIsRejectedWithTheReason) {
  auto message = [](const std::string& text) {
    return errorOf([&] { parseLaserSchedule(text, kCross); });
  };
  EXPECT_NE(message("alternating").find("'alternating' is no laser id"), std::string::npos);
  EXPECT_NE(message("0 | 2").find("laser 2, which is wired to no output (outputs: [0, 1])"),
            std::string::npos);
  EXPECT_NE(message("0 || 1").find("empty step"), std::string::npos);
  EXPECT_NE(message("0 | 1 |").find("ends with '|'"), std::string::npos);
  EXPECT_NE(message("0|1|0|1|0|1|0|1|0").find("at most 8"), std::string::npos);
  EXPECT_NE(message("").find("empty"), std::string::npos);
}

TEST(LaserWiring, CrossLineIdsAreOneLaserPerOutput) {
  EXPECT_EQ(parseLaserWiring({"0", "1"}), kCross);
  EXPECT_EQ(parseLaserWiring({" 1", "0 "}, lasers({{0, "green"}, {1, "green"}, {2, "red"}}),
                             "cal.yaml"),
            (LaserWiring{{1}, {0}}));
  EXPECT_EQ(wiringToString(kCross), "[0, 1]");
}

TEST(LaserWiring, AColourDrivesEveryLaserOfIt) {
  const LaserWiring wiring = parseLaserWiring({"red", "green", "2"}, kSheets, "cal.yaml");
  EXPECT_EQ(wiring, (LaserWiring{{0, 3, 5}, {1, 4}, {2}}));
  EXPECT_EQ(wiringToString(wiring), "[[0, 3, 5], [1, 4], 2]");
  EXPECT_EQ(outputOfLaser(wiring, 4), 1);
  EXPECT_EQ(outputOfLaser(wiring, 2), 2);
  EXPECT_EQ(outputOfLaser(wiring, 6), -1);
  EXPECT_EQ(laserIdsOfMask(0x5, wiring), (std::vector<int>{0, 2, 3, 5}));
  EXPECT_EQ(laserIdsOfMask(0x0, wiring), std::vector<int>{});
  EXPECT_EQ(laserIdsOfMask(0xFFFF, wiring), (std::vector<int>{0, 1, 2, 3, 4, 5}));
}

TEST(LaserWiring, SchedulesFireWholeOutputs) {
  const LaserWiring wiring = parseLaserWiring({"red", "green", "blue"}, kSheets, "cal.yaml");
  const LaserSchedule alternate = parseLaserSchedule("alternate_ambient", wiring);
  EXPECT_EQ(alternate.steps, (std::vector<std::vector<int>>{{0, 3, 5}, {1, 4}, {2}, {}}));
  EXPECT_EQ(scheduleMasks(alternate, wiring), (std::vector<uint16_t>{0x1, 0x2, 0x4, 0x0}));
  const LaserSchedule all = parseLaserSchedule("all", wiring);
  EXPECT_EQ(all.steps, (std::vector<std::vector<int>>{{0, 1, 2, 3, 4, 5}}));
  EXPECT_EQ(scheduleMasks(all, wiring), std::vector<uint16_t>{0x7});
  // Naming one sheet fires its colour: the step says so.
  const LaserSchedule named = parseLaserSchedule("3 | 4 2 | -", wiring);
  EXPECT_EQ(named.steps, (std::vector<std::vector<int>>{{0, 3, 5}, {1, 2, 4}, {}}));
  EXPECT_EQ(scheduleMasks(named, wiring), (std::vector<uint16_t>{0x1, 0x6, 0x0}));
  EXPECT_EQ(parseLaserSchedule(scheduleToString(named), wiring).steps, named.steps);
  // A step made by hand that holds part of an output would not say what fired.
  LaserSchedule partial;
  partial.steps = {{3}};
  EXPECT_NE(errorOf([&] { scheduleMasks(partial, wiring); })
                .find("fires laser 3 but not laser 0, which shares laser output 0"),
            std::string::npos);
}

TEST(LaserWiring, EachMistakeIsNamed) {
  auto message = [](const std::vector<std::string>& entries) {
    return errorOf([&] { parseLaserWiring(entries, kSheets, "cal.yaml"); });
  };
  EXPECT_NE(message({}).find("list 0 entries; give one per output, 1..16"), std::string::npos);
  EXPECT_NE(message(std::vector<std::string>(17, "0")).find("list 17 entries"), std::string::npos);
  EXPECT_NE(message({"0", "9"}).find("laser output 1 drives laser 9, which the calibration "
                                     "cal.yaml lacks (its lasers: [0, 1, 2, 3, 4, 5])"),
            std::string::npos)
      << message({"0", "9"});
  EXPECT_NE(message({"red", "cyan"}).find("laser output 1 drives every cyan laser, but the "
                                          "calibration cal.yaml has none (its colours: blue, "
                                          "green, red)"),
            std::string::npos)
      << message({"red", "cyan"});
  EXPECT_NE(message({"gren"}).find("laser output 0's entry 'gren' is neither a laser id nor a "
                                   "colour (green, red,"),
            std::string::npos)
      << message({"gren"});
  EXPECT_NE(message({"-1"}).find("laser ids are >= 0"), std::string::npos);
  EXPECT_NE(message({"1", "1"}).find("laser 1 is wired to more than one output: output 0 ('1') "
                                     "and output 1 ('1')"),
            std::string::npos);
  // Laser 5 is red: on its own output and with the red ones.
  EXPECT_NE(message({"red", "5"}).find("laser 5 is wired to more than one output: output 0 "
                                       "('red') and output 1 ('5')"),
            std::string::npos)
      << message({"red", "5"});
  // Without the calibration ids are taken as they are, and a colour cannot be resolved.
  EXPECT_EQ(parseLaserWiring({"0", "9"}), (LaserWiring{{0}, {9}}));
  EXPECT_NE(errorOf([] { parseLaserWiring({"0", "red"}); })
                .find("laser output 1's entry 'red' is a colour; which lasers have it comes from "
                      "the calibration"),
            std::string::npos);
  EXPECT_THROW(parseLaserWiring({"4", "4"}), std::invalid_argument);
  // A wiring made by hand is checked by the schedule.
  EXPECT_NE(errorOf([] { parseLaserSchedule("all", LaserWiring{{0}, {}}); })
                .find("laser output 1 drives no laser"),
            std::string::npos);
  EXPECT_NE(errorOf([] { parseLaserSchedule("all", LaserWiring{}); }).find("has 0 outputs"),
            std::string::npos);
}

}  // namespace
}  // namespace scanner
