#include "scanner/ros/world_pose.h"

#include <nav_msgs/Odometry.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>

#include "scanner/ros/conversions.h"

namespace scanner {

WorldPose lookupWorldPose(const NavigationWatch& navigation, const tf2::BufferCore& tf,
                          const std::string& world_frame, const std::string& base_frame,
                          double time_s, const std::string& navigation_topic, std::string* why) {
  WorldPose w;
  switch (navigation.at(time_s)) {
    case NavigationWatch::Query::kWait:
      w.status = WorldPose::Status::kWait;
      *why = navigation.empty() ? "no navigation has come on " + navigation_topic
                                : "the newest navigation sample is at " +
                                      std::to_string(navigation.newestStamp()) + " s";
      return w;
    case NavigationWatch::Query::kBefore:
      w.status = WorldPose::Status::kBefore;
      return w;
    case NavigationWatch::Query::kFault:
      w.status = WorldPose::Status::kFault;
      *why = navigation.faultAt(time_s);
      return w;
    case NavigationWatch::Query::kOk:
      break;
  }
  try {
    w.world_T_base = toRigid3(tf.lookupTransform(world_frame, base_frame, ros::Time(time_s)));
  } catch (const tf2::TransformException& e) {
    // The odometry has come, its tf not yet (it is on its way), or the mount is not known yet.
    w.status = WorldPose::Status::kWait;
    *why = e.what();
  }
  return w;
}

NavigationWatch::Sample addOdometry(const nav_msgs::Odometry& odometry,
                                    NavigationWatch* navigation, tf2::BufferCore* tf) {
  const auto& p = odometry.pose.pose.position;
  const NavigationWatch::Sample s =
      navigation->add(odometry.header.stamp.toSec(), Point3(p.x, p.y, p.z));
  if (tf && s != NavigationWatch::Sample::kBackwards && s != NavigationWatch::Sample::kDuplicate) {
    geometry_msgs::TransformStamped t;
    t.header = odometry.header;
    t.child_frame_id = odometry.child_frame_id;
    t.transform.translation.x = p.x;
    t.transform.translation.y = p.y;
    t.transform.translation.z = p.z;
    t.transform.rotation = odometry.pose.pose.orientation;
    tf->setTransform(t, "nav/odometry");
  }
  return s;
}

std::string odometryFramesProblem(const nav_msgs::Odometry& odometry,
                                  const std::string& world_frame,
                                  const std::string& vehicle_frame) {
  if (odometry.header.frame_id == world_frame && odometry.child_frame_id == vehicle_frame) return "";
  return "the navigation's odometry is of " + odometry.header.frame_id + " -> " +
         odometry.child_frame_id + ", but the frames are placed in " + world_frame + " from " +
         vehicle_frame + ": set the accumulator's world_frame and vehicle_frame to the "
         "navigation's frames";
}

}  // namespace scanner
