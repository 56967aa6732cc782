// Conversions between core types and ROS messages; names say the direction.
#pragma once

#include <string>

#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>

#include "scanner/core/camera_model.h"

namespace scanner {

// The pinhole part of the intrinsics as camera_info (plumb_bob), in `frame_id`.
sensor_msgs::CameraInfo toCameraInfo(const Intrinsics& intrinsics, const std::string& frame_id,
                                     const ros::Time& stamp);
// Intrinsics from camera_info; throws std::invalid_argument for a model other than plumb_bob or
// a malformed matrix.
Intrinsics toIntrinsics(const sensor_msgs::CameraInfo& info);

}  // namespace scanner
