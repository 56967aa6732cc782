// Shared by the rostest nodes: spinning the callback queue until a condition holds.
#pragma once

#include <ros/ros.h>

namespace scanner {
namespace test_support {

// Spins the global callback queue until `done()` is true or the wall-clock timeout passes;
// returns done(). Wall time, because simulated time stands still while the simulator renders.
template <typename Done>
bool spinUntil(Done done, double timeout_wall_s) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_wall_s);
  while (ros::ok() && !done() && ros::WallTime::now() < deadline) {
    ros::spinOnce();
    ros::WallDuration(0.005).sleep();
  }
  return done();
}

}  // namespace test_support
}  // namespace scanner
