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

TEST(Conversions, LaserLineRoundTrip) {
  LineDetections detections;
  for (int l = 0; l < 3; ++l) {
    LinePolyline line;
    for (int i = 0; i < 5 + 7 * l; ++i) {
      LinePoint p;
      p.u = 100.25f + i + 0.1f * l;
      p.v = 50.5f - 0.3f * i + 200.0f * l;
      p.strength = 10.0f + i;
      p.width = 1.5f + 0.01f * i;
      p.normal_u = 0.6f;
      p.normal_v = 0.8f;
      line.points.push_back(p);
    }
    detections.lines.push_back(line);
    if (l == 0) detections.lines.emplace_back();  // an empty polyline is left out
  }
  std_msgs::Header header;
  header.stamp = ros::Time(12, 345678901);
  header.frame_id = "camera_optical";
  const LaserLine msg = toLaserLineMsg(detections, header, 77, 1, cv::Size(1920, 1200));
  EXPECT_EQ(msg.header.stamp, header.stamp);
  EXPECT_EQ(msg.header.frame_id, "camera_optical");
  EXPECT_EQ(msg.sequence, 77u);
  EXPECT_EQ(msg.laser_id, 1);
  EXPECT_EQ(msg.image_width, 1920u);
  EXPECT_EQ(msg.image_height, 1200u);
  ASSERT_EQ(msg.u.size(), 5u + 12u + 19u);
  EXPECT_EQ(msg.line_index.back(), 2u);

  const std::vector<LinePolyline> back = fromLaserLineMsg(msg);
  ASSERT_EQ(back.size(), 3u);
  size_t expected_line = 0;
  for (const LinePolyline& original : detections.lines) {
    if (original.points.empty()) continue;
    const LinePolyline& line = back[expected_line++];
    ASSERT_EQ(line.points.size(), original.points.size());
    for (size_t i = 0; i < line.points.size(); ++i) {
      EXPECT_EQ(line.points[i].u, original.points[i].u);
      EXPECT_EQ(line.points[i].v, original.points[i].v);
      EXPECT_EQ(line.points[i].strength, original.points[i].strength);
      EXPECT_EQ(line.points[i].width, original.points[i].width);
    }
  }

  LaserLine broken = msg;
  broken.width.pop_back();
  EXPECT_THROW(fromLaserLineMsg(broken), std::invalid_argument);
  broken = msg;
  std::swap(broken.line_index.front(), broken.line_index.back());
  EXPECT_THROW(fromLaserLineMsg(broken), std::invalid_argument);
}

}  // namespace
}  // namespace scanner
