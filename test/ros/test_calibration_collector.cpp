// The calibration_collector in the simulator: it keeps views as the joint turns past the six
// grids of calib_room.yaml, shows them on its debug image, counts a bad image with its reason,
// and on ~calibrate writes a camera_info YAML whose focal length is the in-water one.
#include <fstream>
#include <sstream>

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>

#include "scanner/core/camera_calibration.h"
#include "scanner/ros/topics.h"
#include "scanner/sim/rig.h"
#include "../support/diagnostics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

TEST(CalibrationCollector, KeepsViewsShowsThemAndSolves) {
  ros::NodeHandle nh, pnh("~");
  std::string output_dir, rig_path;
  ASSERT_TRUE(pnh.getParam("output_dir", output_dir));
  ASSERT_TRUE(pnh.getParam("rig", rig_path));
  test_support::DiagnosticsCollector diagnostics(nh);
  sensor_msgs::Image debug;
  bool got_debug = false;
  ros::Subscriber sub = nh.subscribe<sensor_msgs::Image>(
      "calibration_collector/debug_image", 2, [&](const sensor_msgs::ImageConstPtr& m) {
        debug = *m;
        got_debug = true;
      });
  // A debug image with corners on it: the first grid comes into view a few seconds in.
  ASSERT_TRUE(test_support::spinUntil([&] { return got_debug && ros::Time::now().toSec() > 3.5; }, 120.0))
      << "no debug image from the collector";
  EXPECT_EQ(debug.encoding, "bgr8");
  EXPECT_EQ(debug.width, 1920u);
  EXPECT_EQ(debug.height, 1200u);
  // Kept for a person to look at.
  cv::imwrite(output_dir + "/debug_image.png", cv_bridge::toCvCopy(debug, "bgr8")->image);

  // A float image is not a camera image: counted, with its reason, never silently dropped.
  ros::Publisher bad = nh.advertise<sensor_msgs::Image>(topics::kImage, 1);
  ASSERT_TRUE(test_support::spinUntil([&] { return bad.getNumSubscribers() > 0; }, 20.0));
  sensor_msgs::Image image;
  image.width = 8;
  image.height = 8;
  image.encoding = "32FC1";
  image.step = 32;
  image.data.resize(256);
  for (int i = 0; i < 5; ++i) {
    bad.publish(image);
    test_support::spinUntil([] { return false; }, 0.2);
  }

  // The revolution (18 s of simulated time at 20 deg/s) passes every grid: the simulator says
  // when it is done, and the collector has a moment for the last frames it was sent.
  ros::ServiceClient calibrate =
      nh.serviceClient<std_srvs::Trigger>("calibration_collector/calibrate");
  ASSERT_TRUE(calibrate.waitForExistence(ros::Duration(30.0)));
  ASSERT_TRUE(test_support::spinUntil(
      [&] {
        const auto it = diagnostics.statuses().find("scanner_sim: simulation");
        return it != diagnostics.statuses().end() && it->second.message == "done";
      },
      180.0))
      << "the simulator did not finish its revolution";
  test_support::spinUntil([] { return false; }, 3.0);
  std_srvs::Trigger call;
  ASSERT_TRUE(calibrate.call(call));
  EXPECT_TRUE(call.response.success) << call.response.message;

  const Intrinsics k = loadCameraInfoYaml(output_dir + "/camera.yaml");
  const sim::RigConfig rig = sim::loadRig(rig_path);
  // The seed's in-water pinhole from the grids in water: its distortion takes the refraction's
  // growth towards the edge, so its focal length is the paraxial one, n_water * f_air (measured
  // 2844.7 px against 2843.4).
  const double paraxial = 1.333 * rig.camera.fx;
  EXPECT_NEAR(k.fx, paraxial, 0.002 * paraxial);
  EXPECT_NEAR(k.fy, paraxial, 0.002 * paraxial);
  EXPECT_GT(k.distortion[0], 0.3);  // the pincushion that refraction at a flat port makes
  EXPECT_NEAR(k.cx, rig.camera.cx, 2.0);
  EXPECT_NEAR(k.cy, rig.camera.cy, 2.0);

  std::ifstream report_file(output_dir + "/report.txt");
  std::stringstream report;
  report << report_file.rdbuf();
  EXPECT_NE(report.str().find("not kept, unsupported image"), std::string::npos) << report.str();
  EXPECT_NE(report.str().find("views used"), std::string::npos) << report.str();
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_calibration_collector");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
