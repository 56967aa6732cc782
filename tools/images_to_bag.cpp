// images_to_bag: a bag of the raw topics from a folder of images and a CSV of joint angles, so
// that image sequences from other scanners (a turntable, a step-and-shoot rig) are reconstructed
// by the same code (reconstruct_bag, offline_reconstruct.launch).
//
//   rosrun scanner images_to_bag --images DIR --csv FILE -o BAG [--calibration FILE]
//          [--laser-id N] [--frame-rate HZ] [--exposure-s S] [--negate-angles] [--lz4]
//
// CSV: a header row naming the columns, then one row per image: `image` (file name in DIR) and
// the joint angle as `joint_angle_rad`, `angle_rad` or `joint_angle_deg`; optional
// `exposure_start_s` (s; else frames are 1 / frame-rate apart), `exposure_s` and `laser_id`.
// With --negate-angles the angle is the object's (a turntable turns the object, which is the
// scanner turning the other way). Each frame gets a trigger event (the laser), and the encoder a
// sample at its mid-exposure; the bag's scan_settings say to use all frames with plain
// interpolation, and --calibration is recorded as the bag's calibration.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <rosbag/bag.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include "scanner/TriggerEvent.h"
#include "scanner/core/calibration.h"
#include "scanner/core/detection_drawing.h"
#include "scanner/core/geometry.h"
#include "scanner/core/stage_settings.h"
#include "scanner/ros/topics.h"
#include "tool_args.h"

namespace {

struct Row {
  std::string image;
  double angle_rad = 0;
  double start_s = -1;
  double exposure_s = -1;
  int laser_id = -1;
};

[[noreturn]] void fail(const std::string& what) {
  std::cerr << "images_to_bag: " << what << "\n";
  std::exit(2);
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    cell.erase(0, cell.find_first_not_of(" \t\r"));
    cell.erase(cell.find_last_not_of(" \t\r") + 1);
    out.push_back(cell);
  }
  return out;
}

std::vector<Row> readCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("cannot open CSV '" + path + "'");
  std::string line;
  if (!std::getline(in, line)) fail("CSV '" + path + "' is empty");
  const std::vector<std::string> header = splitCsv(line);
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  if (!col.count("image")) fail("CSV '" + path + "' has no 'image' column (header: " + line + ")");
  std::string angle_col;
  double angle_scale = 1.0;
  for (const char* c : {"joint_angle_rad", "angle_rad", "joint_angle_deg"}) {
    if (col.count(c)) {
      angle_col = c;
      angle_scale = std::string(c) == "joint_angle_deg" ? scanner::kPi / 180.0 : 1.0;
      break;
    }
  }
  if (angle_col.empty()) {
    fail("CSV '" + path + "' has no angle column: name it joint_angle_rad, angle_rad or "
         "joint_angle_deg (header: " + line + ")");
  }
  std::vector<Row> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = splitCsv(line);
    auto cell = [&](const std::string& name) -> std::string {
      const auto it = col.find(name);
      if (it == col.end()) return "";
      if (it->second >= cells.size()) {
        fail("CSV '" + path + "' line " + std::to_string(line_no) + " has no '" + name + "'");
      }
      return cells[it->second];
    };
    auto number = [&](const std::string& name) {
      const std::string v = cell(name);
      try {
        size_t used = 0;
        const double d = std::stod(v, &used);
        if (used != v.size()) throw std::invalid_argument(v);
        return d;
      } catch (const std::exception&) {
        fail("CSV '" + path + "' line " + std::to_string(line_no) + ": '" + name + "' is '" + v +
             "', not a number");
      }
    };
    Row r;
    r.image = cell("image");
    r.angle_rad = number(angle_col) * angle_scale;
    if (col.count("exposure_start_s")) r.start_s = number("exposure_start_s");
    if (col.count("exposure_s")) r.exposure_s = number("exposure_s");
    if (col.count("laser_id")) r.laser_id = static_cast<int>(number("laser_id"));
    rows.push_back(r);
  }
  if (rows.empty()) fail("CSV '" + path + "' lists no images");
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace scanner;
  const tools::ToolArgs args(
      argc, argv,
      "usage: images_to_bag --images DIR --csv FILE -o BAG [--calibration FILE] [--laser-id N]\n"
      "         [--frame-rate HZ] [--exposure-s S] [--negate-angles] [--lz4]\n",
      {"negate-angles", "lz4"},
      {"images", "csv", "output", "calibration", "laser-id", "frame-rate", "exposure-s"},
      {{"-o", "output"}});
  if (!args.positional().empty()) args.fail("unexpected " + args.positional()[0]);
  const std::string images_dir = args.get("images"), csv = args.get("csv"),
                    output = args.get("output"), calibration_path = args.get("calibration", "");
  const int laser_id = args.integer("laser-id", 0, 0, 1 << 20);
  const double frame_rate = args.number("frame-rate", 10.0, 1e-3, 1e4);
  const double exposure_s = args.number("exposure-s", 0.001, 1e-6, 0.04);
  const bool negate = args.has("negate-angles"), lz4 = args.has("lz4");
  ros::Time::init();
  std::vector<Row> rows = readCsv(csv);
  std::optional<Calibration> calibration;
  if (!calibration_path.empty()) {
    try {
      calibration = loadCalibration(calibration_path);
    } catch (const std::exception& e) {
      fail(e.what());
    }
  }
  // Times: given, or a steady rate from 1 s (ROS time 0 means "unset").
  for (size_t i = 0; i < rows.size(); ++i) {
    Row& r = rows[i];
    if (r.start_s < 0) r.start_s = 1.0 + static_cast<double>(i) / frame_rate;
    if (r.exposure_s < 0) r.exposure_s = exposure_s;
    if (r.laser_id < 0) r.laser_id = laser_id;
    if (negate) r.angle_rad = -r.angle_rad;
    if (i > 0 && r.start_s <= rows[i - 1].start_s) {
      fail("exposure_start_s must increase from row to row (row " + std::to_string(i + 2) + ")");
    }
    if (calibration && calibration->laser(r.laser_id) == nullptr) {
      fail("row " + std::to_string(i + 2) + " names laser " + std::to_string(r.laser_id) +
           ", which the calibration '" + calibration_path + "' lacks");
    }
  }
  double max_spacing = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    max_spacing = std::max(max_spacing, rows[i].start_s - rows[i - 1].start_s);
  }

  rosbag::Bag bag;
  try {
    bag.open(output, rosbag::bagmode::Write);
    if (lz4) bag.setCompression(rosbag::compression::LZ4);
  } catch (const rosbag::BagException& e) {
    fail("cannot write '" + output + "': " + e.what());
  }
  const std::string root = "/";
  const ros::Time t0(rows.front().start_s);
  AccumulatorSettings settings = defaultAccumulatorSettings();
  settings.accumulator.revolutions = 0;  // every frame
  settings.encoder.smoothing_window_s = 0;
  settings.encoder.max_gap_s = std::max(0.05, 2.0 * max_spacing);
  std_msgs::String text;
  text.data = toYaml(settings);
  bag.write(root + topics::kScanSettings, t0, text);
  if (calibration) {
    text.data = calibrationToYaml(*calibration);
    bag.write(root + topics::kCalibration, t0, text);
  }
  size_t written = 0;
  cv::Size size;
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    const std::string file = (std::filesystem::path(images_dir) / r.image).string();
    cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
    if (image.empty()) fail("cannot read image '" + file + "' (row " + std::to_string(i + 2) + ")");
    std::string encoding;
    try {
      encoding = fileImageEncoding(&image);
    } catch (const std::exception& e) {
      fail("image '" + file + "' " + e.what());
    }
    if (i == 0) size = image.size();
    if (image.size() != size) {
      fail("image '" + file + "' is " + std::to_string(image.cols) + "x" +
           std::to_string(image.rows) + ", the first was " + std::to_string(size.width) + "x" +
           std::to_string(size.height));
    }
    const ros::Time start(r.start_s);
    const ros::Time mid = start + ros::Duration(r.exposure_s / 2);
    // The encoder reads the angle at mid-exposure (and once more just after, so that the frame
    // is bracketed whatever comes next).
    sensor_msgs::JointState js;
    js.name = {topics::kJointName};
    js.header.stamp = mid;
    js.position = {r.angle_rad};
    bag.write(root + topics::kJointStates, mid, js);
    TriggerEvent trigger;
    trigger.header.stamp = start;
    trigger.sequence = i;
    trigger.exposure_s = r.exposure_s;
    trigger.laser_ids = {r.laser_id};
    bag.write(root + topics::kTriggerEvents, start, trigger);
    std_msgs::Header header;
    header.stamp = start + ros::Duration(r.exposure_s);
    header.frame_id = topics::kCameraFrame;
    bag.write(root + topics::kImage, header.stamp,
              *cv_bridge::CvImage(header, encoding, image).toImageMsg());
    ++written;
  }
  // A last encoder sample after the last frame, at the same angle.
  sensor_msgs::JointState js;
  js.name = {topics::kJointName};
  js.header.stamp = ros::Time(rows.back().start_s + rows.back().exposure_s + 0.001);
  js.position = {rows.back().angle_rad};
  bag.write(root + topics::kJointStates, js.header.stamp, js);
  bag.close();
  std::printf("images_to_bag: %zu frames (%dx%d) to %s%s\n", written, size.width, size.height,
              output.c_str(), calibration ? "" : "; no calibration recorded: give reconstruct_bag "
                                                 "--calibration");
  if (calibration && (calibration->camera.width != size.width ||
                      calibration->camera.height != size.height)) {
    std::fprintf(stderr, "images_to_bag: warning: the images are %dx%d but the calibration is for "
                         "%dx%d\n", size.width, size.height, calibration->camera.width,
                 calibration->camera.height);
  }
  return 0;
}
