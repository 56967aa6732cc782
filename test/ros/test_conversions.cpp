// Round trips between core types and messages; no ROS master needed.
#include <gtest/gtest.h>

#include <algorithm>

#include <sensor_msgs/point_cloud2_iterator.h>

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

TEST(Conversions, PointCloud2RoundTripAndStandardReaders) {
  std::vector<ScanPoint> points(3);
  for (int i = 0; i < 3; ++i) {
    points[i] = {0.1f * i, -0.2f * i, 1.f + i, 7.f + i, 0.25f * i, i - 1, 100.0 + 0.05 * i};
  }
  std_msgs::Header header;
  header.frame_id = "scanner_base";
  header.stamp = ros::Time(100.0);
  const sensor_msgs::PointCloud2 msg = toPointCloud2(points, header);
  EXPECT_EQ(msg.width, 3u);
  EXPECT_EQ(msg.point_step, 32u);
  // What rviz and PCL read: the named fields through the standard iterators.
  sensor_msgs::PointCloud2ConstIterator<float> z(msg, "z"), intensity(msg, "intensity");
  sensor_msgs::PointCloud2ConstIterator<int32_t> laser(msg, "laser_id");
  sensor_msgs::PointCloud2ConstIterator<double> time(msg, "time");
  for (int i = 0; i < 3; ++i, ++z, ++intensity, ++laser, ++time) {
    EXPECT_EQ(*z, 1.f + i);
    EXPECT_EQ(*intensity, 7.f + i);
    EXPECT_EQ(*laser, i - 1);
    EXPECT_EQ(*time, 100.0 + 0.05 * i);
  }
  const auto back = fromPointCloud2(msg);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].y, points[2].y);
  EXPECT_EQ(back[2].quality, points[2].quality);

  BlockCloud blocks(2);
  for (const auto& p : points) blocks.append(p);
  const sensor_msgs::PointCloud2 every = toPointCloud2(blocks.snapshot(), header);
  EXPECT_EQ(every.data, msg.data);
  const sensor_msgs::PointCloud2 thinned = toPointCloud2(blocks.snapshot(), header, 2);
  ASSERT_EQ(thinned.width, 2u);
  EXPECT_EQ(fromPointCloud2(thinned)[1].z, points[2].z);
}

TEST(Conversions, ACloudOfAnotherLayoutIsRefusedNotMisread) {
  sensor_msgs::PointCloud2 msg = toPointCloud2(std::vector<ScanPoint>(2), std_msgs::Header());
  sensor_msgs::PointCloud2 renamed = msg;
  renamed.fields[3].name = "rgb";
  EXPECT_THROW(fromPointCloud2(renamed), std::invalid_argument);
  sensor_msgs::PointCloud2 short_data = msg;
  short_data.data.resize(40);
  EXPECT_THROW(fromPointCloud2(short_data), std::invalid_argument);
  sensor_msgs::PointCloud2 xyz = msg;
  xyz.fields.resize(3);
  EXPECT_THROW(fromPointCloud2(xyz), std::invalid_argument);
}

TEST(Conversions, LaserLineCentres) {
  LaserLine msg;
  msg.u = {1.f, 2.f};
  msg.v = {3.f, 4.f};
  msg.strength = {5.f, 6.f};
  msg.width = {0.5f, 0.7f};
  const auto centres = toLineCentres(msg);
  ASSERT_EQ(centres.size(), 2u);
  EXPECT_EQ(centres[1].v, 4.f);
  EXPECT_EQ(centres[1].width, 0.7f);
  msg.width.pop_back();
  EXPECT_THROW(toLineCentres(msg), std::invalid_argument);
}

// The coded projector's lines each carry their sheet: through the message, the trigger's lasers
// and the triangulation, each centre meets its own sheet's plane.
TEST(Conversions, CodedLinesKeepTheirSheetsToTheirPoints) {
  Calibration cal;
  cal.camera.width = 640;
  cal.camera.height = 480;
  cal.camera.fx = cal.camera.fy = 500;
  cal.camera.cx = 319.5;
  cal.camera.cy = 239.5;
  for (int id = 0; id < 3; ++id) {  // sheets x = 0.1 id + 0.15 (normal -x, d = x0)
    Laser l;
    l.id = id;
    l.plane.normal = Vector3(-1, 0, 0);
    l.plane.d = 0.1 * id + 0.15;
    cal.lasers.push_back(l);
  }
  LineDetections d;
  d.lines.resize(4);
  d.lines[0].points.push_back(LinePoint{400.f, 100.f, 10.f, 1.f});
  d.lines[1].points = {};                                          // empty: left out
  d.lines[2].points.push_back(LinePoint{450.f, 200.f, 10.f, 1.f});
  d.lines[2].points.push_back(LinePoint{460.f, 201.f, 10.f, 1.f});
  d.lines[3].points.push_back(LinePoint{500.f, 300.f, 10.f, 1.f});
  d.line_laser_ids = {2, 1, 0, -1};
  sensor_msgs::Image image;
  image.width = 640;
  image.height = 480;
  TriggerEvent trigger;
  trigger.laser_ids = {0, 1, 2};
  LaserLine msg = toFrameLaserLine(d, image, &trigger);
  EXPECT_EQ(msg.laser_id, -1);
  ASSERT_EQ(msg.line_laser_ids, (std::vector<int32_t>{2, 0, -1}));
  EXPECT_FALSE(lacksLaser(msg));

  const Triangulator triangulator(cal, TriangulationOptions());
  std::vector<ScanPoint> points;
  uint64_t undecoded = 0;
  const TriangulationStats stats = triangulateLaserLine(triangulator, msg, 0.0, &points, &undecoded);
  EXPECT_EQ(undecoded, 1u);
  ASSERT_EQ(points.size(), 3u);
  EXPECT_EQ(stats.points, 3u);
  for (const ScanPoint& p : points) {
    EXPECT_NEAR(p.x, p.laser_id == 2 ? 0.35 : 0.15, 1e-6) << "laser " << p.laser_id;
  }
  EXPECT_EQ(std::count_if(points.begin(), points.end(), [](const ScanPoint& p) {
              return p.laser_id == 0; }), 2);

  // A sheet the trigger did not fire made no line; no trigger lasers at all: none did.
  trigger.laser_ids = {0};
  msg = toFrameLaserLine(d, image, &trigger);
  EXPECT_EQ(msg.line_laser_ids, (std::vector<int32_t>{-1, 0, -1}));
  trigger.laser_ids.clear();
  msg = toFrameLaserLine(d, image, &trigger);
  EXPECT_EQ(msg.line_laser_ids, (std::vector<int32_t>{-1, -1, -1}));

  // A line index with no entry is a malformed message, not a guess.
  msg.line_laser_ids.pop_back();
  EXPECT_THROW(triangulateLaserLine(triangulator, msg, 0.0, &points, &undecoded),
               std::invalid_argument);
}

}  // namespace
}  // namespace scanner
