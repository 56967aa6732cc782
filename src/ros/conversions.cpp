#include "scanner/ros/conversions.h"

#include <stdexcept>

namespace scanner {

sensor_msgs::CameraInfo toCameraInfo(const Intrinsics& in, const std::string& frame_id,
                                     const ros::Time& stamp) {
  sensor_msgs::CameraInfo info;
  info.header.frame_id = frame_id;
  info.header.stamp = stamp;
  info.width = static_cast<uint32_t>(in.width);
  info.height = static_cast<uint32_t>(in.height);
  info.distortion_model = "plumb_bob";
  info.D.assign(in.distortion.begin(), in.distortion.end());
  info.K = {in.fx, 0.0, in.cx, 0.0, in.fy, in.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {in.fx, 0.0, in.cx, 0.0, 0.0, in.fy, in.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

Intrinsics toIntrinsics(const sensor_msgs::CameraInfo& info) {
  if (info.distortion_model != "plumb_bob" || info.D.size() != 5) {
    throw std::invalid_argument("camera_info: distortion model '" + info.distortion_model +
                                "' with " + std::to_string(info.D.size()) +
                                " coefficients; only plumb_bob with 5 is supported");
  }
  if (info.K[0] <= 0.0 || info.K[4] <= 0.0 || info.K[8] != 1.0) {
    throw std::invalid_argument("camera_info: K is not a valid camera matrix");
  }
  Intrinsics in;
  in.width = static_cast<int>(info.width);
  in.height = static_cast<int>(info.height);
  in.fx = info.K[0];
  in.cx = info.K[2];
  in.fy = info.K[4];
  in.cy = info.K[5];
  for (int i = 0; i < 5; ++i) in.distortion[i] = info.D[i];
  return in;
}

}  // namespace scanner
