// Round trips between core types and messages; no ROS master needed.
#include <gtest/gtest.h>

#include "scanner/ros/conversions.h"

namespace scanner {
namespace {

TEST(Conversions, IntrinsicsCameraInfoRoundTrip) {
  Intrinsics in;
  in.width = 1920;
  in.height = 1200;
  in.fx = 2133.1;
  in.fy = 2134.2;
  in.cx = 961.4;
  in.cy = 598.7;
  in.distortion = {-0.1, 0.02, 1e-4, -2e-4, 0.003};
  const sensor_msgs::CameraInfo info = toCameraInfo(in, "camera_optical", ros::Time(5.0));
  EXPECT_EQ(info.header.frame_id, "camera_optical");
  EXPECT_EQ(info.P[0], in.fx);
  EXPECT_EQ(info.P[6], in.cy);
  const Intrinsics back = toIntrinsics(info);
  EXPECT_EQ(back.width, in.width);
  EXPECT_EQ(back.height, in.height);
  EXPECT_EQ(back.fx, in.fx);
  EXPECT_EQ(back.fy, in.fy);
  EXPECT_EQ(back.cx, in.cx);
  EXPECT_EQ(back.cy, in.cy);
  EXPECT_EQ(back.distortion, in.distortion);
}

TEST(Conversions, RejectsOtherDistortionModels) {
  sensor_msgs::CameraInfo info = toCameraInfo(Intrinsics{640, 480, 500, 500, 320, 240, {}}, "c",
                                              ros::Time(1.0));
  info.distortion_model = "equidistant";
  info.D.resize(4);
  EXPECT_THROW(toIntrinsics(info), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
