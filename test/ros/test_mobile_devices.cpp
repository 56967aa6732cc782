// rostest: mobile_scan.launch sim:=false against the emulated microcontroller
// (mobile_devices.test): the joint held and swung as asked, then taken over by an operator's
// command; the navigation relayed from the vehicle's topic.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include "scanner/JointCommand.h"
#include "scanner/core/geometry.h"
#include "scanner/ros/joint_driver_node.h"
#include "scanner/ros/topics.h"
#include "../support/ros_spin.h"

namespace scanner {
namespace {

using test_support::spinUntil;

// The nodes subscribed to a topic, from the master.
std::vector<std::string> subscribersOf(const std::string& topic) {
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  std::vector<std::string> nodes;
  if (!ros::master::execute("getSystemState", request, response, payload, false)) return nodes;
  XmlRpc::XmlRpcValue& subscribers = payload[1];
  for (int i = 0; i < subscribers.size(); ++i) {
    if (static_cast<std::string>(subscribers[i][0]) != topic) continue;
    for (int j = 0; j < subscribers[i][1].size(); ++j) {
      nodes.push_back(static_cast<std::string>(subscribers[i][1][j]));
    }
  }
  return nodes;
}

TEST(MobileDevices, TheJointIsHeldThenSwungAndTheNavigationIsRelayedFromTheVehiclesTopic) {
  ros::NodeHandle nh;
  std::vector<sensor_msgs::JointState> joints;
  ros::Subscriber sub = nh.subscribe<sensor_msgs::JointState>(
      topics::kJointStates, 5000,
      [&](const sensor_msgs::JointState::ConstPtr& m) { joints.push_back(*m); });
  const auto deg = [&](size_t i) { return radToDeg(joints[i].position[0]); };
  // To the held angle (30 deg), at rest there.
  ASSERT_TRUE(spinUntil([&] {
    return !joints.empty() && std::abs(deg(joints.size() - 1) - 30.0) < 0.2 &&
           joints.back().velocity[0] == 0.0;
  }, 40.0)) << "the joint never came to rest at 30 deg; last "
            << (joints.empty() ? std::string("no joint_states") : std::to_string(deg(joints.size() - 1)));
  // Then out to 50 deg and back to 30, at the swing's 20 deg/s.
  const size_t at_hold = joints.size();
  bool out = false;
  ASSERT_TRUE(spinUntil([&] {
    if (!out && deg(joints.size() - 1) > 49.8) out = true;
    return out && deg(joints.size() - 1) < 30.2;
  }, 20.0)) << "the joint did not swing to 50 deg and back; at " << deg(joints.size() - 1);
  double lo = 1e9, hi = -1e9;
  for (size_t i = at_hold; i < joints.size(); ++i) {
    lo = std::min(lo, deg(i));
    hi = std::max(hi, deg(i));
  }
  EXPECT_NEAR(lo, 30.0, 0.3);
  EXPECT_NEAR(hi, 50.0, 0.3);
  // The speed through the middle of the swing, out.
  size_t a = 0, b = 0;
  for (size_t i = at_hold; i < joints.size(); ++i) {
    if (!a && deg(i) >= 35.0) a = i;
    if (a && !b && deg(i) >= 45.0) b = i;
  }
  ASSERT_TRUE(a && b);
  const double speed = (deg(b) - deg(a)) / (joints[b].header.stamp - joints[a].header.stamp).toSec();
  std::printf("swing: %.2f to %.2f deg, %.2f deg/s through its middle (20 asked)\n", lo, hi, speed);
  EXPECT_NEAR(speed, 20.0, 1.0);

  // An operator's command takes the joint over: it goes where sent and the swing does not resume.
  ros::Publisher command = nh.advertise<JointCommand>(topics::kJointCommand, 1, true);
  JointCommand to;
  to.mode = JointCommand::POSITION;
  to.position_rad = degToRad(10.0);
  command.publish(to);
  ASSERT_TRUE(spinUntil([&] {
    return std::abs(deg(joints.size() - 1) - 10.0) < 0.2 && joints.back().velocity[0] == 0.0;
  }, 10.0)) << "the joint did not go to the operator's 10 deg; at " << deg(joints.size() - 1);
  const size_t at_ten = joints.size();
  spinUntil([] { return false; }, 3.0);
  double farthest = 0.0;
  for (size_t i = at_ten; i < joints.size(); ++i) farthest = std::max(farthest, std::abs(deg(i) - 10.0));
  EXPECT_LT(farthest, 0.2) << "the swing resumed after the operator's command";

  // The vehicle's navigation is relayed onto nav/odometry, which the accumulator (in the nodelet
  // manager) reads and a bag records.
  const std::vector<std::string> relay = subscribersOf("/vehicle/odometry");
  EXPECT_NE(std::find(relay.begin(), relay.end(), "/navigation_relay"), relay.end());
  const std::vector<std::string> nav = subscribersOf("/nav/odometry");
  EXPECT_NE(std::find(nav.begin(), nav.end(), "/scanner_manager"), nav.end())
      << "nothing in the scanner's manager subscribes to /nav/odometry";
  std::vector<nav_msgs::Odometry> relayed;
  ros::Subscriber heard = nh.subscribe<nav_msgs::Odometry>(
      "/nav/odometry", 10, [&](const nav_msgs::Odometry::ConstPtr& m) { relayed.push_back(*m); });
  ros::Publisher vehicle = nh.advertise<nav_msgs::Odometry>("/vehicle/odometry", 10);
  nav_msgs::Odometry sample;
  sample.header.frame_id = "odom";
  sample.child_frame_id = "base_link";
  sample.pose.pose.position.x = 1.25;
  sample.pose.pose.orientation.w = 1.0;
  ASSERT_TRUE(spinUntil([&] {
    sample.header.stamp = ros::Time::now();
    vehicle.publish(sample);
    return !relayed.empty();
  }, 10.0)) << "nothing came on /nav/odometry from /vehicle/odometry";
  EXPECT_EQ(relayed.front().child_frame_id, "base_link");
  EXPECT_DOUBLE_EQ(relayed.front().pose.pose.position.x, 1.25);
}


// The joint's hold and swing, asked for in ways it cannot do: each refused at start, the message
// naming the parameters. The options are read from a namespace of this test's own.
TEST(MobileDevices, AHoldOrSwingThatCannotBeDoneIsRefusedNamingItsParameters) {
  struct Case {
    const char* what;
    std::vector<std::pair<std::string, XmlRpc::XmlRpcValue>> params;
    const char* message;
  };
  const auto list = [](double a, double b) {
    XmlRpc::XmlRpcValue v;
    v[0] = a;
    v[1] = b;
    return v;
  };
  const std::vector<Case> cases = {
      {"a hold and a sweep", {{"hold_deg", 30.0}, {"sweep_speed_deg_s", 10.0}},
       "'sweep_speed_deg_s' turns it round: give one of them"},
      {"a swing without a hold", {{"swing_deg", 20.0}}, "give 'hold_deg' too"},
      {"a hold outside the limits", {{"hold_deg", 100.0}, {"position_limits_deg", list(-90, 90)}},
       "must lie within 'position_limits_deg'"},
      {"a swing past the limit", {{"hold_deg", 80.0}, {"swing_deg", 20.0},
                                   {"position_limits_deg", list(-90, 90)}},
       "must lie within 'position_limits_deg'"},
      {"a swing faster than the joint", {{"hold_deg", 0.0}, {"swing_deg", 20.0},
                                          {"swing_speed_deg_s", 300.0}, {"max_speed_deg_s", 60.0}},
       "'swing_speed_deg_s' exceeds 'max_speed_deg_s'"},
      {"a swing of a negative angle", {{"hold_deg", 0.0}, {"swing_deg", -5.0}}, "swing_deg"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string ns = "/joint_refusals_" + std::to_string(k++);
    ros::NodeHandle private_nh(ns);
    for (const auto& [name, value] : c.params) private_nh.setParam(name, value);
    try {
      readJointDriverOptions(private_nh);
      ADD_FAILURE() << c.what << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos)
          << c.what << ": " << e.what();
    }
    for (const auto& param : c.params) private_nh.deleteParam(param.first);
  }
  // And a hold and swing within the limits is taken.
  ros::NodeHandle good("/joint_refusals_good");
  good.setParam("hold_deg", 30.0);
  good.setParam("swing_deg", 20.0);
  good.setParam("position_limits_deg", list(-90, 90));
  const JointDriverOptions o = readJointDriverOptions(good);
  ASSERT_TRUE(o.hold_deg.has_value());
  EXPECT_DOUBLE_EQ(*o.hold_deg, 30.0);
  EXPECT_DOUBLE_EQ(o.swing_deg, 20.0);
}

}  // namespace
}  // namespace scanner

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_mobile_devices");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
