#include <gtest/gtest.h>

#include "scanner/core/laser_schedule.h"

namespace scanner {
namespace {

const std::vector<int> kCross = {0, 1};

TEST(LaserSchedule, NamedSchedules) {
  EXPECT_EQ(parseLaserSchedule("alternate", kCross).steps,
            (std::vector<std::vector<int>>{{0}, {1}}));
  EXPECT_EQ(parseLaserSchedule(" alternate_ambient ", kCross).steps,
            (std::vector<std::vector<int>>{{0}, {1}, {}}));
  EXPECT_EQ(parseLaserSchedule("all", kCross).steps, (std::vector<std::vector<int>>{{0, 1}}));
}

TEST(LaserSchedule, ExplicitStepsAndTheirMasks) {
  const std::vector<int> outputs = {7, 3, 5};  // laser 7 on output 0, 3 on 1, 5 on 2
  const LaserSchedule s = parseLaserSchedule("7 | 3,5 | - | 5", outputs);
  ASSERT_EQ(s.steps.size(), 4u);
  EXPECT_EQ(scheduleMasks(s, outputs), (std::vector<uint16_t>{0x1, 0x6, 0x0, 0x4}));
  EXPECT_EQ(scheduleToString(s), "7 | 3 5 | - | 5");
  EXPECT_EQ(parseLaserSchedule(scheduleToString(s), outputs).steps, s.steps);
}

TEST(LaserSchedule, BadTextIsRejectedWithTheReason) {
  auto message = [](const std::string& text) {
    try {
      parseLaserSchedule(text, kCross);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("alternating").find("'alternating' is no laser id"), std::string::npos);
  EXPECT_NE(message("0 | 2").find("laser 2, which is wired to no output"), std::string::npos);
  EXPECT_NE(message("0 || 1").find("empty step"), std::string::npos);
  EXPECT_NE(message("0 | 1 |").find("ends with '|'"), std::string::npos);
  EXPECT_NE(message("0|1|0|1|0|1|0|1|0").find("at most 8"), std::string::npos);
  EXPECT_NE(message("").find("empty"), std::string::npos);
}

TEST(LaserSchedule, OutputsMustBeCalibrated) {
  EXPECT_NO_THROW(checkLaserOutputs({0, 1}, {0, 1, 2}, "cal.yaml"));
  try {
    checkLaserOutputs({0, 4}, {0, 1}, "cal.yaml");
    FAIL() << "accepted a laser the calibration lacks";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("laser output 1 drives laser 4, which the calibration "
                                         "cal.yaml lacks (its lasers: [0, 1])"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(checkLaserOutputs({1, 1}, {0, 1}, "cal.yaml"), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
