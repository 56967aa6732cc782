// The triangulator node: points from known pixels, and a stop with a message for lines that do
// not belong to the calibration.
#include <gtest/gtest.h>

#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include "scanner/LaserLine.h"
#include "scanner/ScanEnd.h"
#include "scanner/core/calibration.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/topics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

bool nodeRunning(const std::string& name) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = name;
  return ros::master::execute("lookupNode", args, result, payload, false) &&
         static_cast<int>(result[0]) == 1;
}

class TriangulatorNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string path;
    ASSERT_TRUE(ros::NodeHandle("~").getParam("calibration", path));
    calibration_ = loadCalibration(path);
  }
  ros::Publisher linesPublisher(const std::string& ns) {
    ros::Publisher pub = nh_.advertise<LaserLine>(ns + "/" + topics::kLaserLines, 10);
    EXPECT_TRUE(test_support::spinUntil([&] { return pub.getNumSubscribers() > 0; }, 20.0));
    return pub;
  }
  LaserLine lineOf(int laser_id, const std::vector<Point3>& points) const {
    LaserLine msg;
    msg.header.frame_id = "camera_optical";
    msg.header.stamp = ros::Time(100.0);
    msg.exposure_s = 0.0004;
    msg.laser_id = laser_id;
    msg.image_width = calibration_.camera.width;
    msg.image_height = calibration_.camera.height;
    const CameraModel camera = calibration_.cameraModel();
    for (const Point3& p : points) {
      const Pixel px = *camera.project(p);
      msg.u.push_back(static_cast<float>(px.x()));
      msg.v.push_back(static_cast<float>(px.y()));
      msg.strength.push_back(30.f);
      msg.width.push_back(1.f);
      msg.line_index.push_back(0);
    }
    return msg;
  }
  ros::NodeHandle nh_;
  Calibration calibration_;
};

TEST_F(TriangulatorNodeTest, PointsFromLinesAndAStopForLinesOfAnotherCamera) {
  const Laser& laser = calibration_.lasers[1];
  std::vector<Point3> truth;
  for (int i = 0; i < 20; ++i) {
    const Point3 p(-0.1 + 0.01 * i, 0.05, 1.2 + 0.05 * i);
    truth.push_back(p - laser.plane.signedDistance(p) * laser.plane.normal);
  }
  sensor_msgs::PointCloud2::ConstPtr cloud;
  auto sub = nh_.subscribe<sensor_msgs::PointCloud2>(
      std::string("good/") + topics::kFramePoints, 10,
      [&](const sensor_msgs::PointCloud2::ConstPtr& c) { cloud = c; });
  ros::Publisher good = linesPublisher("good");
  ASSERT_TRUE(test_support::spinUntil([&] { return sub.getNumPublishers() > 0; }, 20.0));
  good.publish(lineOf(laser.id, truth));
  ASSERT_TRUE(test_support::spinUntil([&] { return cloud != nullptr; }, 10.0));
  // Stamped at mid-exposure.
  EXPECT_NEAR(cloud->header.stamp.toSec(), 100.0002, 1e-9);
  const auto points = fromPointCloud2(*cloud);
  ASSERT_EQ(points.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_NEAR((Point3(points[i].x, points[i].y, points[i].z) - truth[i]).norm(), 0.0, 1e-5);
    EXPECT_EQ(points[i].laser_id, laser.id);
  }
  // A line of unknown laser gives an empty cloud (the frame still counts downstream).
  cloud.reset();
  good.publish(lineOf(-1, truth));
  ASSERT_TRUE(test_support::spinUntil([&] { return cloud != nullptr; }, 10.0));
  EXPECT_EQ(cloud->width, 0u);
  EXPECT_TRUE(nodeRunning("/good/triangulator"));

  // Lines from 640x480 images: not the calibrated camera. The scan ends, saying why, and the
  // node stops.
  ScanEnd::ConstPtr size_end;
  ros::Subscriber size_end_sub = nh_.subscribe<ScanEnd>(
      "/size/scan_end", 1, [&](const ScanEnd::ConstPtr& e) { size_end = e; });
  ros::Publisher size = linesPublisher("size");
  LaserLine small = lineOf(laser.id, truth);
  small.image_width = 640;
  small.image_height = 480;
  size.publish(small);
  // Lines from a laser the calibration lacks. The node stops.
  ros::Publisher unknown = linesPublisher("laser");
  unknown.publish(lineOf(5, truth));
  EXPECT_TRUE(test_support::spinUntil(
      [] { return !nodeRunning("/size/triangulator") && !nodeRunning("/laser/triangulator"); },
      15.0));
  ASSERT_TRUE(size_end != nullptr);
  EXPECT_FALSE(size_end->complete);
  EXPECT_EQ(size_end->node, "triangulator");
  EXPECT_NE(size_end->reason.find("640x480"), std::string::npos) << size_end->reason;
  EXPECT_TRUE(nodeRunning("/good/triangulator"));
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_triangulator");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
