// rostest for line_extractor on simulated frames (test/ros/line_extractor.test): one LaserLine
// per frame with the laser and exposure stamp of its trigger, points on the image, the debug
// image, bad images dropped, dynamic_reconfigure, and the parameter checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <dynamic_reconfigure/Reconfigure.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include "scanner/FrameTruth.h"
#include "scanner/LaserLine.h"
#include "scanner/LineExtractorConfig.h"
#include "scanner/ros/line_extractor_node.h"
#include "scanner/ros/topics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::spinUntil;

constexpr int kWidth = 1920, kHeight = 1200;  // the reference camera of config/sim_rig.yaml

class LineExtractorTest : public ::testing::Test {
 protected:
  LineExtractorTest() : it_(nh_) {}

  void SetUp() override {
    lines_sub_ = nh_.subscribe(topics::kLaserLines, 1000, &LineExtractorTest::onLines, this);
    truth_sub_ = nh_.subscribe(topics::kFrameTruth, 1000, &LineExtractorTest::onTruth, this);
  }
  void onLines(const LaserLineConstPtr& m) { lines_.push_back(m); }
  void onTruth(const FrameTruthConstPtr& m) { truths_[m->sequence] = m; }
  void onDebug(const sensor_msgs::ImageConstPtr& m) { debug_.push_back(m); }
  image_transport::Subscriber subscribeDebug() {
    return it_.subscribe(topics::kLineExtractorDebugImage, 10, &LineExtractorTest::onDebug, this);
  }


  // Calls line_extractor's dynamic_reconfigure service; returns the config in force after it.
  LineExtractorConfig reconfigure(const std::string& name, double value) {
    dynamic_reconfigure::Reconfigure srv;
    if (name == "min_points" || name == "sample_step") {
      dynamic_reconfigure::IntParameter p;
      p.name = name;
      p.value = static_cast<int>(value);
      srv.request.config.ints.push_back(p);
    } else {
      dynamic_reconfigure::DoubleParameter p;
      p.name = name;
      p.value = value;
      srv.request.config.doubles.push_back(p);
    }
    EXPECT_TRUE(ros::service::waitForService("line_extractor/set_parameters", 30000));
    EXPECT_TRUE(ros::service::call("line_extractor/set_parameters", srv));
    LineExtractorConfig config;
    config.__fromMessage__(srv.response.config);
    return config;
  }

  ros::NodeHandle nh_;
  image_transport::ImageTransport it_;
  ros::Subscriber lines_sub_, truth_sub_;
  std::vector<LaserLineConstPtr> lines_;
  std::map<uint64_t, FrameTruthConstPtr> truths_;
  std::vector<sensor_msgs::ImageConstPtr> debug_;
};

TEST_F(LineExtractorTest, OneLaserLinePerFrameWithTheLaserAndStampOfItsTrigger) {
  const size_t wanted = 20;
  ASSERT_TRUE(spinUntil([&] { return lines_.size() >= wanted; }, 200.0))
      << "got " << lines_.size() << " LaserLine messages on " << topics::kLaserLines;

  size_t first_paired = lines_.size();
  for (size_t i = 0; i < lines_.size(); ++i) {
    if (lines_[i]->laser_id >= 0) {
      first_paired = i;
      break;
    }
  }
  ASSERT_LT(first_paired, lines_.size()) << "no frame was paired with a trigger event";
  std::set<uint64_t> sequences;
  size_t matched = 0, min_points = SIZE_MAX, max_points = 0, total_points = 0;
  std::vector<int> laser_ids;
  for (size_t i = first_paired; i < lines_.size(); ++i) {
    const LaserLine& line = *lines_[i];
    EXPECT_GE(line.laser_id, 0) << "a frame after the first paired one was not paired, seq "
                                << line.sequence;
    EXPECT_TRUE(sequences.insert(line.sequence).second) << "two LaserLines for one frame";
    EXPECT_EQ(line.header.frame_id, "camera_optical");
    EXPECT_EQ(line.image_width, static_cast<uint32_t>(kWidth));
    EXPECT_EQ(line.image_height, static_cast<uint32_t>(kHeight));
    const auto truth = truths_.find(line.sequence);
    if (truth != truths_.end()) {
      ++matched;
      EXPECT_EQ(line.header.stamp, truth->second->header.stamp) << "stamp: the exposure start";
      ASSERT_EQ(truth->second->laser_ids_on.size(), 1u);
      EXPECT_EQ(line.laser_id, truth->second->laser_ids_on[0]);
    }
    laser_ids.push_back(line.laser_id);

    const size_t n = line.u.size();
    ASSERT_EQ(line.v.size(), n);
    ASSERT_EQ(line.strength.size(), n);
    ASSERT_EQ(line.width.size(), n);
    ASSERT_EQ(line.line_index.size(), n);
    min_points = std::min(min_points, n);
    max_points = std::max(max_points, n);
    total_points += n;
    for (size_t k = 0; k < n; ++k) {
      ASSERT_GE(line.u[k], -0.5f);
      ASSERT_LT(line.u[k], kWidth - 0.5f);
      ASSERT_GE(line.v[k], -0.5f);
      ASSERT_LT(line.v[k], kHeight - 0.5f);
      ASSERT_GT(line.strength[k], 0.0f);
    }
  }
  EXPECT_GE(matched, 8u) << "too few LaserLines matched a frame's ground truth";
  // Every frame from the first paired to the last one has exactly one LaserLine.
  EXPECT_EQ(*sequences.rbegin() - *sequences.begin() + 1, sequences.size())
      << "frames without a LaserLine";
  // The cross-line schedule: lasers 0 and 1 alternate.
  for (size_t i = 1; i < laser_ids.size(); ++i) EXPECT_NE(laser_ids[i], laser_ids[i - 1]);
  // The simulated line crosses most of the frame: hundreds of centres, in few polylines.
  EXPECT_GE(min_points, 300u);
  EXPECT_LE(max_points, 20000u);
  std::printf("[ line_extractor ] %zu LaserLines (%zu before the first paired one), %zu matched "
              "to truth; points per frame min %zu, mean %.0f, max %zu\n",
              lines_.size(), first_paired, matched, min_points,
              static_cast<double>(total_points) / (lines_.size() - first_paired), max_points);
}

TEST_F(LineExtractorTest, DebugImageIsTheFrameWithTheLinesDrawn) {
  const image_transport::Subscriber debug_sub = subscribeDebug();
  ASSERT_TRUE(spinUntil([&] { return debug_.size() >= 2; }, 120.0))
      << "no debug image on " << topics::kLineExtractorDebugImage << " while subscribed";
  for (const auto& image : debug_) {
    EXPECT_EQ(image->encoding, sensor_msgs::image_encodings::BGR8);
    EXPECT_EQ(image->width, static_cast<uint32_t>(kWidth));
    EXPECT_EQ(image->height, static_cast<uint32_t>(kHeight));
    EXPECT_EQ(image->header.frame_id, "camera_optical");
    // The polylines are drawn in magenta, a colour the green lasers do not make.
    size_t magenta = 0;
    for (uint32_t y = 0; y < image->height; ++y) {
      const uint8_t* row = &image->data[y * image->step];
      for (uint32_t x = 0; x < image->width; ++x) {
        const uint8_t* px = row + 3 * x;
        magenta += px[0] > 150 && px[1] < 100 && px[2] > 150;
      }
    }
    EXPECT_GT(magenta, 300u) << "no lines drawn";
  }
}

TEST_F(LineExtractorTest, BadImagesAreDroppedAndTheNodeKeepsRunning) {
  std::vector<std::string> warnings;
  const ros::Subscriber log_sub = nh_.subscribe<rosgraph_msgs::Log>(
      "/rosout", 1000, [&](const rosgraph_msgs::LogConstPtr& log) {
        if (log->level == rosgraph_msgs::Log::WARN) warnings.push_back(log->msg);
      });
  ros::Publisher bad_pub = nh_.advertise<sensor_msgs::Image>(topics::kImage, 10);
  ASSERT_TRUE(spinUntil([&] { return bad_pub.getNumSubscribers() > 0; }, 30.0));
  // Stamped long before any trigger, so that none can pair with them.
  const ros::Time bad_stamp(0, 500000000);
  auto publishBad = [&] {
    sensor_msgs::Image image;
    image.header.stamp = bad_stamp;
    image.header.frame_id = "camera_optical";
    image.width = 64;
    image.height = 48;
    image.encoding = "bgr8";
    image.step = 64 * 3;
    image.data.resize(image.step * 10);  // too short for 48 rows
    bad_pub.publish(image);
    image.encoding = "no_such_encoding";
    image.data.resize(image.step * image.height);
    bad_pub.publish(image);
    image.encoding = "yuv422";  // known to ROS, not to the extractor
    image.step = 64 * 2;
    image.data.resize(image.step * image.height);
    bad_pub.publish(image);
  };
  publishBad();

  const size_t before = lines_.size();
  ASSERT_TRUE(spinUntil([&] { return lines_.size() >= before + 3; }, 120.0))
      << "line_extractor stopped publishing after the bad images";
  for (const auto& line : lines_) {
    EXPECT_NE(line->header.stamp, bad_stamp);
    EXPECT_NE(line->image_width, 64u);
  }
  EXPECT_GE(lines_.back()->laser_id, 0);
  // Each is named in a warning with the topic and what to do (throttled: at least the first).
  auto warned = [&](const std::string& what) {
    return std::any_of(warnings.begin(), warnings.end(), [&](const std::string& w) {
      return w.find("dropped an image on /camera/image_raw") != std::string::npos &&
             w.find(what) != std::string::npos && w.find("camera driver") != std::string::npos;
    });
  };
  // The node's /rosout connection to this test may come up after the first warnings, and they
  // are throttled (5 s): the bad images are sent again until both kinds have been seen.
  bool seen = false;
  for (int attempt = 0; attempt < 6 && !seen; ++attempt) {
    seen = spinUntil([&] { return warned("bytes") && warned("yuv422"); }, 6.0);
    if (!seen) publishBad();
  }
  EXPECT_TRUE(seen) << warnings.size() << " warnings, none about the bad images";
}

TEST_F(LineExtractorTest, ReconfigureCoercesAndRebuildsTheExtractor) {
  ASSERT_TRUE(spinUntil([&] { return !lines_.empty(); }, 120.0));
  // A high-pass narrower than 3 sigma_px is raised to it.
  LineExtractorConfig config = reconfigure("high_pass_sigma_px", 1.0);
  EXPECT_DOUBLE_EQ(config.high_pass_sigma_px, 3.0 * config.sigma_px);
  config = reconfigure("high_pass_sigma_px", 0.0);
  EXPECT_EQ(config.high_pass_sigma_px, 0.0);

  // No polyline of a frame has 10000 centres: the frames after the change are empty.
  config = reconfigure("min_points", 10000);
  EXPECT_EQ(config.min_points, 10000);
  // Frames already being extracted when the change lands keep their lines; count by arrival,
  // not by stamps (this process's simulated clock may lag the simulator's under load). Within
  // three frames the lines stop, and none comes back while the setting holds.
  const size_t at_change = lines_.size();
  ASSERT_TRUE(spinUntil([&] { return lines_.size() >= at_change + 6; }, 120.0));
  size_t first_empty = lines_.size();
  for (size_t i = at_change; i < lines_.size(); ++i) {
    if (lines_[i]->u.empty()) {
      first_empty = i;
      break;
    }
  }
  EXPECT_LE(first_empty, at_change + 3) << "the change did not take effect";
  for (size_t i = first_empty; i < lines_.size(); ++i) {
    EXPECT_TRUE(lines_[i]->u.empty()) << "frame " << i - at_change << " after the change";
  }
  config = reconfigure("min_points", LineExtractorOptions().steger.min_points);
  const size_t at_restore = lines_.size();
  ASSERT_TRUE(spinUntil([&] { return lines_.size() >= at_restore + 4; }, 120.0));
  EXPECT_GE(lines_.back()->u.size(), 300u);
}

// Parameters (no simulator needed, but a parameter server).
TEST(LineExtractorOptions, BadParametersAreRejectedWithTheirNames) {
  ros::NodeHandle pnh("~bad_line_extractor");
  auto message = [&]() -> std::string {
    try {
      readLineExtractorNodeOptions(pnh);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message(), "");  // every parameter has a default
  pnh.setParam("sigma_px_typo", 2.0);
  EXPECT_NE(message().find("sigma_px_typo"), std::string::npos) << message();
  pnh.deleteParam("sigma_px_typo");
  pnh.setParam("color", "purple");
  EXPECT_NE(message().find("color"), std::string::npos) << message();
  pnh.deleteParam("color");
  pnh.setParam("sigma_px", 50.0);
  EXPECT_NE(message().find("sigma_px"), std::string::npos) << message();
  pnh.deleteParam("sigma_px");
  pnh.setParam("max_latency_s", 0.0);
  EXPECT_NE(message().find("max_latency_s"), std::string::npos) << message();
  pnh.deleteParam("max_latency_s");
  pnh.setParam("frame_queue_size", 0);
  EXPECT_NE(message().find("frame_queue_size"), std::string::npos) << message();
  pnh.deleteParam("frame_queue_size");
  // An integer given with a fraction is an error, not rounded.
  pnh.setParam("min_points", 12.5);
  EXPECT_NE(message().find("min_points"), std::string::npos) << message();
  EXPECT_NE(message().find("whole number"), std::string::npos) << message();
  pnh.deleteParam("min_points");
  pnh.setParam("image_queue_size", 2.7);
  EXPECT_NE(message().find("image_queue_size"), std::string::npos) << message();
  pnh.deleteParam("image_queue_size");
  pnh.setParam("settings", "/no/bag:here");
  EXPECT_NE(message().find("bag:FILE"), std::string::npos) << message();
  pnh.deleteParam("settings");
  pnh.setParam("color", "red");
  pnh.setParam("min_signal", 40);  // an int where a double is expected is fine
  EXPECT_EQ(message(), "");
  const LineExtractorNodeOptions o = readLineExtractorNodeOptions(pnh);
  EXPECT_EQ(o.settings.settings.extractor.segmentation.color, LaserColor::kRed);
  EXPECT_EQ(o.settings.settings.extractor.segmentation.min_signal, 40.0);
  // What the parameters changed, for the log.
  ASSERT_EQ(o.settings.changes.size(), 2u);
  EXPECT_NE(o.settings.changes[0].find("color"), std::string::npos) << o.settings.changes[0];
  EXPECT_NE(o.settings.changes[1].find("min_signal: 25 -> 40"), std::string::npos)
      << o.settings.changes[1];
}

// The ranges the node reads its settings with are the ones the reconfigure sliders offer.
TEST(LineExtractorOptions, SettingRangesAreTheReconfigureRanges) {
  const LineExtractorConfig& lo = LineExtractorConfig::__getMin__();
  const LineExtractorConfig& hi = LineExtractorConfig::__getMax__();
  const std::map<std::string, std::pair<double, double>> cfg{
      {"min_signal", {lo.min_signal, hi.min_signal}},
      {"high_pass_sigma_px", {lo.high_pass_sigma_px, hi.high_pass_sigma_px}},
      {"sample_step", {lo.sample_step, hi.sample_step}},
      {"sigma_px", {lo.sigma_px, hi.sigma_px}},
      {"min_strength", {lo.min_strength, hi.min_strength}},
      {"min_anisotropy", {lo.min_anisotropy, hi.min_anisotropy}},
      {"max_link_distance_px", {lo.max_link_distance_px, hi.max_link_distance_px}},
      {"max_link_angle_deg", {lo.max_link_angle_deg, hi.max_link_angle_deg}},
      {"min_points", {lo.min_points, hi.min_points}}};
  EXPECT_EQ(cfg, lineExtractorTunableRanges());
}

TEST(LineExtractorOptions, ReconfigureDefaultsAreTheCoreDefaults) {
  const LineExtractorConfig& d = LineExtractorConfig::__getDefault__();
  const LineExtractorOptions core;
  EXPECT_EQ(d.min_signal, core.segmentation.min_signal);
  EXPECT_EQ(d.high_pass_sigma_px, core.segmentation.high_pass_sigma_px);
  EXPECT_EQ(d.sample_step, core.segmentation.sample_step);
  EXPECT_EQ(d.sigma_px, core.steger.sigma_px);
  EXPECT_EQ(d.min_strength, core.steger.min_strength);
  EXPECT_EQ(d.min_anisotropy, core.steger.min_anisotropy);
  EXPECT_EQ(d.max_link_distance_px, core.steger.max_link_distance_px);
  EXPECT_EQ(d.max_link_angle_deg, core.steger.max_link_angle_deg);
  EXPECT_EQ(d.min_points, core.steger.min_points);
  // The core accepts the whole range the reconfigure sliders offer.
  LineExtractorConfig min = LineExtractorConfig::__getMin__();
  min.high_pass_sigma_px = 0.0;
  LineExtractorConfig max = LineExtractorConfig::__getMax__();
  LineExtractorOptions lo = core, hi = core;
  for (auto [config, options] : {std::make_pair(&min, &lo), std::make_pair(&max, &hi)}) {
    options->segmentation.min_signal = config->min_signal;
    options->segmentation.high_pass_sigma_px = config->high_pass_sigma_px;
    options->segmentation.sample_step = config->sample_step;
    options->steger.sigma_px = config->sigma_px;
    options->steger.min_strength = config->min_strength;
    options->steger.min_anisotropy = config->min_anisotropy;
    options->steger.max_link_distance_px = config->max_link_distance_px;
    options->steger.max_link_angle_deg = config->max_link_angle_deg;
    options->steger.min_points = config->min_points;
  }
  EXPECT_NO_THROW(LineExtractor{lo});
  EXPECT_NO_THROW(LineExtractor{hi});
}

TEST(LineExtractorOptions, CoercionRaisesANarrowHighPass) {
  LineExtractorOptions o;
  o.steger.sigma_px = 2.0;
  o.segmentation.high_pass_sigma_px = 0.0;
  EXPECT_EQ(coerceTunables(&o), "");  // off stays off
  o.segmentation.high_pass_sigma_px = 10.0;
  EXPECT_EQ(coerceTunables(&o), "");
  o.segmentation.high_pass_sigma_px = 1.0;
  EXPECT_NE(coerceTunables(&o), "");
  EXPECT_EQ(o.segmentation.high_pass_sigma_px, 6.0);
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_line_extractor");
  return RUN_ALL_TESTS();
}
