// Conversions between core types and ROS messages; names say the direction.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>
#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <opencv2/core/mat.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>

#include "scanner/LaserLine.h"
#include "scanner/TriggerEvent.h"
#include "scanner/core/camera_model.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/triangulation.h"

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
// The detections of one camera frame as its LaserLine: with the trigger that exposed it, the
// trigger's exposure start as stamp, its sequence and exposure, and its laser when it fired
// exactly one (several in one exposure, coded mode, or none: -1); without one, the image's stamp
// and laser -1. The line extractor node and the offline reconstruction both make them here.
LaserLine toFrameLaserLine(const LineDetections& detections, const sensor_msgs::Image& image,
                           const TriggerEvent* trigger);
// The polylines of a LaserLine (u, v, strength, width; normals zero). Throws
// std::invalid_argument when its arrays differ in length or line_index is not non-decreasing.
std::vector<LinePolyline> fromLaserLineMsg(const LaserLine& msg);

// a_T_b as the tf message from frame a (parent) to frame b (child).
geometry_msgs::TransformStamped toTransformMsg(const Rigid3& a_T_b, const std::string& a,
                                               const std::string& b, const ros::Time& stamp);
// The transform of a tf message (parent_T_child).
Rigid3 toRigid3(const geometry_msgs::TransformStamped& msg);

// Why an image message cannot be read as the matrix it claims to be; "" when it can.
std::string imageProblem(const sensor_msgs::Image& image);
// The message's pixels as a matrix of its encoding's type, without a copy unless the byte order
// must be swapped; only to be read. Call imageProblem() first.
cv::Mat toImageMatrix(const sensor_msgs::Image& image);

// True when the frame has centres but no laser is known for them (laser_id -1 and no
// line_laser_ids): it can give no points.
bool lacksLaser(const LaserLine& msg);
// The first laser a frame's lines name (laser_id or an entry of line_laser_ids) that the
// calibration lacks, or -1 when it has every one.
int32_t laserMissingFrom(const LaserLine& msg, const Calibration& calibration);
// Why a frame's lines cannot belong to this calibration (`calibration_name` names it): another
// image size, or a laser it lacks; "" when they can. The triangulator node and the offline
// reconstruction both stop on it.
std::string frameCalibrationProblem(const LaserLine& msg, const Calibration& calibration,
                                    const std::string& calibration_name);
// The points of one frame: each centre through the plane of its laser (laser_id, or its line's
// entry of line_laser_ids), appended to *out. Centres of an undecoded line (-1) give none and are
// counted in *undecoded (may be null); a frame of unknown laser gives none. Throws
// std::invalid_argument for a malformed message or a laser the calibration lacks.
TriangulationStats triangulateLaserLine(const Triangulator& triangulator, const LaserLine& msg,
                                        double time_s, std::vector<ScanPoint>* out,
                                        uint64_t* undecoded);

// The middle of a frame's exposure: the moment its points are placed at.
ros::Time midExposure(const LaserLine& msg);

// The centres of a LaserLine for the triangulator. Throws std::invalid_argument when its arrays
// differ in length.
std::vector<LineCentre> toLineCentres(const LaserLine& msg);

// Points as an unorganised PointCloud2 (height 1, little-endian, dense) with the fields of
// ScanPoint: x y z intensity quality (float32), laser_id (int32), time (float64).
sensor_msgs::PointCloud2 toPointCloud2(const std::vector<ScanPoint>& points,
                                       const std_msgs::Header& header);
// The same from a snapshot of a growing cloud, keeping every `stride`-th point (1: all).
sensor_msgs::PointCloud2 toPointCloud2(const BlockCloud::Snapshot& snapshot,
                                       const std_msgs::Header& header, size_t stride = 1);
// Points from a PointCloud2 with exactly the layout toPointCloud2 writes. Throws
// std::invalid_argument naming what differs (a field, its offset or type, the point step, the
// data size), so a cloud from another source is refused rather than misread.
std::vector<ScanPoint> fromPointCloud2(const sensor_msgs::PointCloud2& msg);

}  // namespace scanner
