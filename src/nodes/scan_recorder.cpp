// scan_recorder: records a scan's raw topics, and the settings and calibration that shaped it,
// into one bag (rosbag's recorder), as part of the scan rather than beside it:
//   - the bag's folder is made, and checked to be writable, before anything records; when it
//     cannot be, the recorder says why and ends the scan (scan_end.h), so that no scan runs
//     unrecorded after asking to be recorded;
//   - a recorder that fails while recording (a full or failing disk) ends the scan too, loudly,
//     and the accumulator saves what it has;
//   - with exit_when_done it stops on its own at the scan's end: it waits a moment for the last
//     messages in flight, closes the bag and exits.
// Private parameters: output (the bag, required), compression (lz4 | none | bz2), topics (the
// list to record), exit_when_done. Exit status 0: recorded; 1: it could not record.
#include <rosbag/recorder.h>
#include <ros/ros.h>

#include <memory>
#include <string>
#include <vector>

#include "scanner/core/files.h"
#include "scanner/ros/params.h"
#include "scanner/ros/scan_end.h"

namespace {

constexpr char kName[] = "recorder";
// After the scan's end, how long messages still in flight (the last encoder samples, the latched
// end itself) are given to arrive before the bag is closed.
constexpr double kEndGrace_s = 1.0;
// After announcing that it cannot record: stay until no node has come to hear it for this long,
// at most the second.
constexpr double kHeardQuiet_s = 3.0;
constexpr double kHeardMax_s = 30.0;

struct RecorderNodeOptions {
  std::string output;
  rosbag::CompressionType compression = rosbag::compression::LZ4;
  std::vector<std::string> topics;
  bool exit_when_done = false;
};

RecorderNodeOptions readRecorderOptions(const ros::NodeHandle& private_nh) {
  scanner::ParamReader p(private_nh);
  RecorderNodeOptions o;
  o.output = p.required<std::string>("output");
  const std::string compression = p.optional<std::string>("compression", "lz4");
  if (compression == "lz4") {
    o.compression = rosbag::compression::LZ4;
  } else if (compression == "bz2") {
    o.compression = rosbag::compression::BZ2;
  } else if (compression == "none") {
    o.compression = rosbag::compression::Uncompressed;
  } else {
    throw std::invalid_argument("parameter 'compression' is '" + compression +
                                "'; use lz4, none or bz2");
  }
  o.topics = p.required<std::vector<std::string>>("topics");
  if (o.topics.empty()) throw std::invalid_argument("parameter 'topics' lists no topic");
  o.exit_when_done = p.optional<bool>(scanner::kExitWhenDoneParam, false);
  p.rejectUnknown();
  if (o.output.size() < 4 || o.output.compare(o.output.size() - 4, 4, ".bag") != 0) {
    o.output += ".bag";  // as rosbag names it
  }
  scanner::prepareOutputFile(o.output, "the bag");
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, kName);
  ros::NodeHandle nh, private_nh("~");
  RecorderNodeOptions options;
  ros::WallTimer close_timer;
  // Callbacks start with the recorder's spinner, once the options are read.
  scanner::ScanEndWatch end(nh, kName, [&](const scanner::ScanEnd&) {
    if (!options.exit_when_done) return;
    close_timer = nh.createWallTimer(
        ros::WallDuration(kEndGrace_s), [](const ros::WallTimerEvent&) { ros::requestShutdown(); },
        true);
  });
  try {
    options = readRecorderOptions(private_nh);
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM(kName << ": " << e.what() << "; the scan is not started unrecorded");
    end.announce(false, std::string("cannot record: ") + e.what());
    // The latched end reaches the others first: under load the stages loaded into the nodelet
    // manager subscribe seconds after this, and a recorder gone before them left them running.
    end.waitUntilHeard(kHeardQuiet_s, kHeardMax_s);
    return 1;
  }

  rosbag::RecorderOptions record;
  record.prefix = options.output;
  record.append_date = false;
  record.compression = options.compression;
  record.buffer_size = 1024u * 1024u * 1024u;
  record.topics = options.topics;
  record.quiet = true;
  ROS_INFO_STREAM(kName << ": recording " << options.topics.size() << " topics to "
                        << options.output);
  const int status = rosbag::Recorder(record).run();
  if (status != 0 && ros::ok()) {
    const std::string why = "the recording to " + options.output + " failed (see the error "
                            "above: a full or failing disk?); the scan stops with what it has";
    ROS_FATAL_STREAM(kName << ": " << why);
    end.announce(false, why);
    end.waitUntilHeard(kHeardQuiet_s, kHeardMax_s);
  }
  return status == 0 ? 0 : 1;
}
