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

LaserLine toLaserLineMsg(const LineDetections& detections, const std_msgs::Header& header,
                         uint64_t sequence, int32_t laser_id, const cv::Size& image_size) {
  LaserLine msg;
  msg.header = header;
  msg.sequence = sequence;
  msg.laser_id = laser_id;
  msg.image_width = static_cast<uint32_t>(image_size.width);
  msg.image_height = static_cast<uint32_t>(image_size.height);
  size_t n = 0;
  for (const LinePolyline& line : detections.lines) n += line.points.size();
  msg.u.reserve(n);
  msg.v.reserve(n);
  msg.strength.reserve(n);
  msg.width.reserve(n);
  msg.line_index.reserve(n);
  uint32_t index = 0;
  for (const LinePolyline& line : detections.lines) {
    if (line.points.empty()) continue;
    for (const LinePoint& p : line.points) {
      msg.u.push_back(p.u);
      msg.v.push_back(p.v);
      msg.strength.push_back(p.strength);
      msg.width.push_back(p.width);
      msg.line_index.push_back(index);
    }
    ++index;
  }
  return msg;
}

std::vector<LinePolyline> fromLaserLineMsg(const LaserLine& msg) {
  const size_t n = msg.u.size();
  if (msg.v.size() != n || msg.strength.size() != n || msg.width.size() != n ||
      msg.line_index.size() != n) {
    throw std::invalid_argument("LaserLine: u, v, strength, width and line_index must have the "
                                "same length (see msg/LaserLine.msg)");
  }
  std::vector<LinePolyline> lines;
  for (size_t i = 0; i < n; ++i) {
    if (i > 0 && msg.line_index[i] < msg.line_index[i - 1]) {
      throw std::invalid_argument("LaserLine: line_index must not decrease; the points of one "
                                  "polyline are consecutive (see msg/LaserLine.msg)");
    }
    if (lines.empty() || msg.line_index[i] != msg.line_index[i - 1]) lines.emplace_back();
    LinePoint p;
    p.u = msg.u[i];
    p.v = msg.v[i];
    p.strength = msg.strength[i];
    p.width = msg.width[i];
    lines.back().points.push_back(p);
  }
  return lines;
}

}  // namespace scanner
