#include "scanner/ros/conversions.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <sstream>
#include <stdexcept>

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/PointField.h>
#include <tf2_eigen/tf2_eigen.h>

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
  const bool per_line = !detections.line_laser_ids.empty();
  if (per_line && detections.line_laser_ids.size() != detections.lines.size()) {
    throw std::invalid_argument("LineDetections: line_laser_ids must hold one id per line");
  }
  uint32_t index = 0;
  for (size_t i = 0; i < detections.lines.size(); ++i) {
    const LinePolyline& line = detections.lines[i];
    if (line.points.empty()) continue;
    if (per_line) msg.line_laser_ids.push_back(detections.line_laser_ids[i]);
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

geometry_msgs::TransformStamped toTransformMsg(const Rigid3& a_T_b, const std::string& a,
                                               const std::string& b, const ros::Time& stamp) {
  geometry_msgs::TransformStamped t = tf2::eigenToTransform(a_T_b);
  t.header.frame_id = a;
  t.header.stamp = stamp;
  t.child_frame_id = b;
  return t;
}

Rigid3 toRigid3(const geometry_msgs::TransformStamped& msg) { return tf2::transformToEigen(msg); }

// Why an image message cannot be read as the matrix it claims to be; "" when it can.
std::string imageProblem(const sensor_msgs::Image& image) {
  if (image.width == 0 || image.height == 0) return "it is empty";
  int type = 0;
  try {
    type = cv_bridge::getCvType(image.encoding);
  } catch (const cv_bridge::Exception&) {
    return "its encoding '" + image.encoding +
           "' is unknown; set the camera driver to mono8, mono16, bgr8, rgb8, bgra8, rgba8, "
           "bgr16, rgb16 or a bayer_*8 / bayer_*16 encoding";
  }
  const size_t row_bytes = static_cast<size_t>(image.width) * CV_ELEM_SIZE(type);
  std::ostringstream why;
  if (image.step < row_bytes) {
    why << "its step " << image.step << " is less than width " << image.width << " times "
        << CV_ELEM_SIZE(type) << " bytes per " << image.encoding
        << " pixel; the camera driver fills the message wrongly";
  } else if (image.data.size() < static_cast<size_t>(image.step) * image.height) {
    why << "it holds " << image.data.size() << " bytes, but " << image.height << " rows of step "
        << image.step << " need " << static_cast<size_t>(image.step) * image.height
        << "; the camera driver fills the message wrongly";
  }
  return why.str();
}

// The message's pixels as a matrix, without a copy unless the byte order must be swapped. The
// matrix is only read (extract() takes it const).
cv::Mat toImageMatrix(const sensor_msgs::Image& image) {
  const int type = cv_bridge::getCvType(image.encoding);
  const cv::Mat view(static_cast<int>(image.height), static_cast<int>(image.width), type,
                     const_cast<uint8_t*>(image.data.data()), image.step);
  const bool host_big = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;
  if (CV_ELEM_SIZE1(type) != 2 || static_cast<bool>(image.is_bigendian) == host_big) return view;
  cv::Mat swapped = view.clone();
  for (int y = 0; y < swapped.rows; ++y) {
    uint16_t* row = swapped.ptr<uint16_t>(y);
    for (int x = 0; x < swapped.cols * swapped.channels(); ++x) {
      row[x] = static_cast<uint16_t>((row[x] >> 8) | (row[x] << 8));
    }
  }
  return swapped;
}

LaserLine toFrameLaserLine(const LineDetections& detections, const sensor_msgs::Image& image,
                           const TriggerEvent* trigger) {
  std_msgs::Header header;
  header.frame_id = image.header.frame_id;
  header.stamp = trigger ? trigger->header.stamp : image.header.stamp;
  int32_t laser_id = -1;
  if (trigger && trigger->laser_ids.size() == 1) laser_id = trigger->laser_ids[0];
  LaserLine msg = toLaserLineMsg(detections, header, trigger ? trigger->sequence : 0, laser_id,
                                 cv::Size(static_cast<int>(image.width),
                                          static_cast<int>(image.height)));
  if (trigger) msg.exposure_s = trigger->exposure_s;
  if (!msg.line_laser_ids.empty()) {
    // Each line's sheet is decoded from the image; a sheet the trigger says did not fire (a frame
    // with the lasers off) made no line.
    msg.laser_id = -1;
    for (int32_t& id : msg.line_laser_ids) {
      if (trigger && id >= 0 &&
          std::find(trigger->laser_ids.begin(), trigger->laser_ids.end(), id) ==
              trigger->laser_ids.end()) {
        id = -1;
      }
    }
  }
  return msg;
}

bool lacksLaser(const LaserLine& msg) {
  return msg.laser_id < 0 && msg.line_laser_ids.empty() && !msg.u.empty();
}

int32_t laserMissingFrom(const LaserLine& msg, const Calibration& calibration) {
  if (msg.laser_id >= 0 && calibration.laser(msg.laser_id) == nullptr) return msg.laser_id;
  for (int32_t id : msg.line_laser_ids) {
    if (id >= 0 && calibration.laser(id) == nullptr) return id;
  }
  return -1;
}

std::string frameCalibrationProblem(const LaserLine& msg, const Calibration& calibration,
                                    const std::string& calibration_name) {
  const Intrinsics& cam = calibration.camera;
  if (static_cast<int>(msg.image_width) != cam.width ||
      static_cast<int>(msg.image_height) != cam.height) {
    return "the frames are " + std::to_string(msg.image_width) + "x" +
           std::to_string(msg.image_height) + " images but the calibration '" + calibration_name +
           "' is for " + std::to_string(cam.width) + "x" + std::to_string(cam.height) +
           "; give the calibration of the camera that took them (or set the camera to the "
           "calibrated resolution, without binning or a region of interest)";
  }
  if (const int32_t missing = laserMissingFrom(msg, calibration); missing >= 0) {
    return "the frames' lines come from laser " + std::to_string(missing) +
           " but the calibration '" + calibration_name + "' has no such laser; give the "
           "projector's calibration (the line extractor's and the triangulator's must be the "
           "same), or fix the firing schedule";
  }
  return "";
}

TriangulationStats triangulateLaserLine(const Triangulator& triangulator, const LaserLine& msg,
                                        double time_s, std::vector<ScanPoint>* out,
                                        uint64_t* undecoded) {
  if (msg.line_laser_ids.empty()) {
    if (msg.laser_id < 0) return TriangulationStats();
    return triangulator.triangulate(msg.laser_id, toLineCentres(msg), time_s, out);
  }
  const std::vector<LineCentre> centres = toLineCentres(msg);
  if (msg.line_index.size() != centres.size()) {
    throw std::invalid_argument("LaserLine: line_index and u differ in length");
  }
  // The centres of each laser in turn (a frame's lines are few: one pass per laser present).
  std::map<int32_t, std::vector<LineCentre>> by_laser;
  for (size_t i = 0; i < centres.size(); ++i) {
    const uint32_t line = msg.line_index[i];
    if (line >= msg.line_laser_ids.size()) {
      throw std::invalid_argument("LaserLine: line_index " + std::to_string(line) +
                                  " has no entry in line_laser_ids (" +
                                  std::to_string(msg.line_laser_ids.size()) + " entries)");
    }
    const int32_t id = msg.line_laser_ids[line];
    if (id < 0) {
      if (undecoded) ++*undecoded;
      continue;
    }
    by_laser[id].push_back(centres[i]);
  }
  TriangulationStats stats;
  for (const auto& [id, laser_centres] : by_laser) {
    stats += triangulator.triangulate(id, laser_centres, time_s, out);
  }
  return stats;
}

ros::Time midExposure(const LaserLine& msg) {
  return msg.header.stamp + ros::Duration(msg.exposure_s / 2);
}

std::vector<LineCentre> toLineCentres(const LaserLine& msg) {
  const size_t n = msg.u.size();
  if (msg.v.size() != n || msg.strength.size() != n || msg.width.size() != n) {
    throw std::invalid_argument("LaserLine: u, v, strength and width differ in length");
  }
  std::vector<LineCentre> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = {msg.u[i], msg.v[i], msg.strength[i], msg.width[i]};
  return out;
}

namespace {

uint8_t pointFieldType(ScanPointField::Type type) {
  switch (type) {
    case ScanPointField::kFloat32: return sensor_msgs::PointField::FLOAT32;
    case ScanPointField::kInt32: return sensor_msgs::PointField::INT32;
    default: return sensor_msgs::PointField::FLOAT64;
  }
}

sensor_msgs::PointCloud2 cloudHeader(size_t n, const std_msgs::Header& header) {
  sensor_msgs::PointCloud2 msg;
  msg.header = header;
  msg.height = 1;
  msg.width = static_cast<uint32_t>(n);
  for (const ScanPointField& f : scanPointFields()) {
    sensor_msgs::PointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = pointFieldType(f.type);
    pf.count = 1;
    msg.fields.push_back(pf);
  }
  msg.is_bigendian = false;
  msg.point_step = sizeof(ScanPoint);
  msg.row_step = static_cast<uint32_t>(n * sizeof(ScanPoint));
  msg.is_dense = true;
  msg.data.resize(n * sizeof(ScanPoint));
  return msg;
}

}  // namespace

sensor_msgs::PointCloud2 toPointCloud2(const std::vector<ScanPoint>& points,
                                       const std_msgs::Header& header) {
  sensor_msgs::PointCloud2 msg = cloudHeader(points.size(), header);
  if (!points.empty()) std::memcpy(msg.data.data(), points.data(), msg.data.size());
  return msg;
}

sensor_msgs::PointCloud2 toPointCloud2(const BlockCloud::Snapshot& snapshot,
                                       const std_msgs::Header& header, size_t stride) {
  if (stride == 0) stride = 1;
  const size_t n = (snapshot.size + stride - 1) / stride;
  sensor_msgs::PointCloud2 msg = cloudHeader(n, header);
  uint8_t* out = msg.data.data();
  size_t i = 0;
  snapshot.forEach([&](const ScanPoint& p) {
    if (i++ % stride == 0) {
      std::memcpy(out, &p, sizeof(ScanPoint));
      out += sizeof(ScanPoint);
    }
  });
  return msg;
}

std::vector<ScanPoint> fromPointCloud2(const sensor_msgs::PointCloud2& msg) {
  auto bad = [](const std::string& what) {
    return std::invalid_argument("PointCloud2 is not a scanner cloud: " + what +
                                 " (the layout is toPointCloud2's, include/scanner/ros/"
                                 "conversions.h)");
  };
  const auto& fields = scanPointFields();
  if (msg.fields.size() != fields.size()) {
    throw bad(std::to_string(msg.fields.size()) + " fields, expected " +
              std::to_string(fields.size()));
  }
  for (size_t i = 0; i < fields.size(); ++i) {
    const auto& f = msg.fields[i];
    if (f.name != fields[i].name || f.offset != fields[i].offset ||
        f.datatype != pointFieldType(fields[i].type) || f.count != 1) {
      throw bad("field " + std::to_string(i) + " is '" + f.name + "' at offset " +
                std::to_string(f.offset) + ", expected '" + fields[i].name + "' at " +
                std::to_string(fields[i].offset));
    }
  }
  if (msg.is_bigendian) throw bad("big-endian data");
  if (msg.point_step != sizeof(ScanPoint)) throw bad("point_step " + std::to_string(msg.point_step));
  const size_t n = static_cast<size_t>(msg.width) * msg.height;
  if (msg.data.size() != n * sizeof(ScanPoint) ||
      msg.row_step != msg.width * sizeof(ScanPoint)) {
    throw bad("data of " + std::to_string(msg.data.size()) + " bytes for " + std::to_string(n) +
              " points");
  }
  std::vector<ScanPoint> points(n);
  if (n > 0) std::memcpy(points.data(), msg.data.data(), msg.data.size());
  return points;
}

}  // namespace scanner
