// Default topic names, relative so that a namespace or remap moves them all, in one place.
#pragma once

#include <string>

namespace scanner {
namespace topics {

constexpr char kImage[] = "camera/image_raw";          // sensor_msgs/Image
constexpr char kCameraInfo[] = "camera/camera_info";   // sensor_msgs/CameraInfo
constexpr char kJointStates[] = "joint_states";        // sensor_msgs/JointState, the encoder
constexpr char kTriggerEvents[] = "trigger_events";    // scanner/TriggerEvent
constexpr char kLaserState[] = "laser_state";          // scanner/LaserState
constexpr char kFrameTruth[] = "sim/frame_truth";      // scanner/FrameTruth
// Mobile mapping: the vehicle's navigation (a DVL/INS; also tf odom -> vehicle), and in the
// simulator the true pose at the same times.
constexpr char kNavOdometry[] = "nav/odometry";        // nav_msgs/Odometry, odom -> vehicle
constexpr char kNavTruth[] = "nav/truth";              // nav_msgs/Odometry, sim only
constexpr char kLaserLines[] = "laser_lines";          // scanner/LaserLine, one per frame
// sensor_msgs/Image bgr8: the frame with the detected lines drawn, computed only when subscribed
constexpr char kLineExtractorDebugImage[] = "line_extractor/debug_image";

constexpr char kFramePoints[] = "frame_points";      // sensor_msgs/PointCloud2, camera_optical, one per frame
constexpr char kCloud[] = "scan_cloud";              // sensor_msgs/PointCloud2, scanner_base, latched
constexpr char kScanProgress[] = "scan_progress";    // scanner/ScanProgress
constexpr char kScanPath[] = "scan_path";            // nav_msgs/Path, mobile: the base's poses used
constexpr char kSaveCloud[] = "save_cloud";          // service scanner/SaveCloud
constexpr char kCalibration[] = "calibration";       // std_msgs/String, latched: the YAML in use
// The settings of each stage (core/stage_settings.h), std_msgs/String YAML, latched.
constexpr char kScanSettings[] = "scan_settings";    // the accumulator's
constexpr char kLineExtractorSettings[] = "line_extractor_settings";
constexpr char kTriangulatorSettings[] = "triangulator_settings";
constexpr char kScanEnd[] = "scan_end";              // scanner/ScanEnd, latched (scan_end.h)
// std_msgs/String, latched: the stage's name, once its inputs are connected (stage_ready.h). One
// topic per stage: the stages of one process share a topic's latched message.
inline std::string stageReadyTopic(const std::string& stage) { return "scan_stage_ready/" + stage; }

// The simulated serial links to the firmware inside scanner_sim (std_msgs/UInt8MultiArray):
// sim/device/<channel>/to_device and .../from_device, channel one of kDeviceChannels.
constexpr const char* kDeviceChannels[] = {"trigger", "laser", "joint"};  // firmware Channel order
inline std::string simDeviceTopic(int channel, bool to_device) {
  return std::string("sim/device/") + kDeviceChannels[channel] +
         (to_device ? "/to_device" : "/from_device");
}
constexpr char kJointCommand[] = "joint_command";      // scanner/JointCommand
constexpr char kLaserSettings[] = "laser_settings";    // scanner/LaserSettings, latched

constexpr char kJointName[] = "scanner_joint";

// Frame ids (docs/design.md, "Frames").
constexpr char kBaseFrame[] = "scanner_base";
constexpr char kRotorFrame[] = "scanner_rotor";
constexpr char kCameraFrame[] = "camera_optical";

}  // namespace topics
}  // namespace scanner
