// Conversions between core types and ROS messages; names say the direction.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>
#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <std_msgs/Header.h>

#include "scanner/LaserLine.h"
#include "scanner/core/camera_model.h"
#include "scanner/core/line_extraction.h"

namespace scanner {

// The pinhole part of the intrinsics as camera_info (plumb_bob), in `frame_id`.
sensor_msgs::CameraInfo toCameraInfo(const Intrinsics& intrinsics, const std::string& frame_id,
                                     const ros::Time& stamp);
// Intrinsics from camera_info; throws std::invalid_argument for a model other than plumb_bob or
// a malformed matrix.
Intrinsics toIntrinsics(const sensor_msgs::CameraInfo& info);

// The detections of one frame as a LaserLine: header as given (stamp: exposure start), the
// trigger sequence (0 when unknown), laser_id (-1 when unknown) and the image size. Polylines
// without points are left out, so line_index counts the non-empty ones from 0. Normals are not
// carried.
LaserLine toLaserLineMsg(const LineDetections& detections, const std_msgs::Header& header,
                         uint64_t sequence, int32_t laser_id, const cv::Size& image_size);
// The polylines of a LaserLine (u, v, strength, width; normals zero). Throws
// std::invalid_argument when its arrays differ in length or line_index is not non-decreasing.
std::vector<LinePolyline> fromLaserLineMsg(const LaserLine& msg);

}  // namespace scanner
