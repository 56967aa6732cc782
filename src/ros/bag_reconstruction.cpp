#include "scanner/ros/bag_reconstruction.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <memory>
#include <set>
#include <stdexcept>
#include <thread>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include "scanner/TriggerEvent.h"
#include "scanner/core/encoder_track.h"
#include "scanner/core/geometry.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/topics.h"

namespace scanner {

namespace {

// Topic names as recorded: the nodes' relative names resolved in the root namespace.
std::string rooted(const char* name) { return std::string("/") + name; }

std::optional<std::string> firstString(rosbag::Bag& bag, const std::string& topic) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    if (auto s = m.instantiate<std_msgs::String>()) return s->data;
  }
  return std::nullopt;
}

struct Frame {
  sensor_msgs::ImageConstPtr image;
  TriggerEvent::ConstPtr trigger;
  LineDetections detections;
  std::string problem;  // the image cannot be read
};

}  // namespace

BagReconstructionResult reconstructBag(const BagReconstructionOptions& options,
                                       const ReconstructionProgress& progress) {
  BagReconstructionResult result;
  const std::string& path = options.bag_path;
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot read bag '" + path + "': " + e.what() +
                             "; if the recording was cut off (the recorder was killed), "
                             "`rosbag reindex " + path + "` makes it readable again");
  }
  const std::string image_topic = rooted(topics::kImage),
                    trigger_topic = rooted(topics::kTriggerEvents),
                    joint_topic = rooted(topics::kJointStates);
  {
    rosbag::View all(bag);
    std::set<std::string> present;
    for (const auto* c : all.getConnections()) present.insert(c->topic);
    std::string missing;
    for (const std::string& t : {image_topic, trigger_topic, joint_topic}) {
      if (!present.count(t)) missing += (missing.empty() ? "" : ", ") + t;
    }
    if (!missing.empty()) {
      throw std::runtime_error("bag '" + path + "' has no " + missing +
                               "; record the raw topics (rotate_scan.launch record:=FILE records "
                               "them all)");
    }
  }

  // Calibration and settings: the recorded ones unless given.
  if (!options.calibration_path.empty()) {
    result.calibration = loadCalibration(options.calibration_path);
  } else if (auto text = firstString(bag, rooted(topics::kCalibration))) {
    result.calibration = parseCalibration(*text, path + " (topic /calibration)");
  } else {
    throw std::runtime_error("bag '" + path + "' holds no /calibration (it was recorded without "
                             "the accumulator running); give one with --calibration FILE");
  }
  if (auto text = firstString(bag, rooted(topics::kScanSettings))) {
    result.settings = parseScanSettings(*text, path + " (topic /scan_settings)");
  }
  if (options.revolutions) result.settings.accumulator.revolutions = *options.revolutions;
  const Calibration& cal = result.calibration;

  // The encoder, read with the frames in one pass: all of it is kept, offline nothing is forgotten.
  EncoderTrackOptions track_options = result.settings.encoder;
  track_options.history_s = 1e12;
  EncoderTrack track(track_options);

  // The rotor-to-camera mount as the accumulator node has it: through tf's message.
  const Rigid3 rotor_T_camera = toRigid3(toTransformMsg(cal.rotor_T_camera, "rotor", "camera",
                                                        ros::Time(0)));
  const LineExtractor extractor(options.extractor);
  const Triangulator triangulator(cal, options.triangulation);
  ScanAccumulator accumulator(result.settings.accumulator);
  FramePairing pairing(options.pairing);
  std::deque<TriggerEvent::ConstPtr> recent_triggers;  // ids first_trigger_id..
  uint64_t first_trigger_id = 0, next_frame_id = 0;
  std::map<uint64_t, sensor_msgs::ImageConstPtr> waiting;
  std::deque<Frame> ready;
  std::deque<double> recent_stamps;
  bool have_first = false, stop = false;
  double first_s = 0, last_s = 0;

  auto takeDecided = [&](const std::vector<PairedFrame>& decided) {
    for (const PairedFrame& d : decided) {
      const auto image = waiting.find(d.frame.id);
      if (image == waiting.end()) continue;
      Frame f;
      f.image = image->second;
      waiting.erase(image);
      if (d.trigger && d.trigger->id >= first_trigger_id &&
          d.trigger->id - first_trigger_id < recent_triggers.size()) {
        f.trigger = recent_triggers[d.trigger->id - first_trigger_id];
      }
      ready.push_back(std::move(f));
    }
  };

  // Extracts the ready frames on the threads, then places them in order.
  // Triangulated frames wait here for the encoder samples after them, as in the accumulator.
  struct Placement {
    double time_s;
    std::vector<ScanPoint> points;
  };
  std::deque<Placement> to_place;
  auto placeReady = [&](bool all) {
    while (!to_place.empty() && !result.complete) {
      const Placement& p = to_place.front();
      const double t = p.time_s;
      const EncoderTrack::Query q = track.at(t);
      if (q.status == EncoderTrack::Status::kWait && !all) return;
      // As the accumulator node: duplicates and frames without an encoder angle are dropped.
      if (std::find(recent_stamps.begin(), recent_stamps.end(), t) != recent_stamps.end() ||
          q.status != EncoderTrack::Status::kOk) {
        ++result.dropped;
        to_place.pop_front();
        continue;
      }
      const double joint = q.angle_rad - cal.encoder_offset_rad;
      accumulator.addFrame(p.points, rotationAboutZ(joint) * rotor_T_camera, joint);
      recent_stamps.push_back(t);
      if (recent_stamps.size() > 256) recent_stamps.pop_front();
      if (!have_first) {
        have_first = true;
        first_s = t;
      }
      last_s = t;
      ++result.frames;
      to_place.pop_front();
      if (accumulator.progress().complete) {
        result.complete = true;
        stop = true;
      }
    }
  };
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a) {
    return std::chrono::duration<double>(Clock::now() - a).count();
  };
  auto processReady = [&](bool all) {
    const auto started = Clock::now();
    const size_t batch = static_cast<size_t>(std::max(1, options.threads)) * 4;
    while (!stop && (ready.size() >= batch || (all && !ready.empty()))) {
      const size_t n = std::min(batch, ready.size());
      std::vector<std::thread> workers;
      const int threads = std::max(1, options.threads);
      for (int w = 0; w < threads; ++w) {
        workers.emplace_back([&, w] {
          for (size_t i = static_cast<size_t>(w); i < n; i += static_cast<size_t>(threads)) {
            Frame& f = ready[i];
            f.problem = imageProblem(*f.image);
            if (!f.problem.empty()) continue;
            try {
              f.detections = extractor.extract(toImageMatrix(*f.image), f.image->encoding);
            } catch (const std::invalid_argument& e) {
              f.problem = e.what();
            }
          }
        });
      }
      for (auto& w : workers) w.join();
      for (size_t i = 0; i < n && !stop; ++i) {
        const Frame& f = ready[i];
        const sensor_msgs::Image& image = *f.image;
        if (static_cast<int>(image.width) != cal.camera.width ||
            static_cast<int>(image.height) != cal.camera.height) {
          result.problem = "the bag's images are " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " but the calibration is for " +
                           std::to_string(cal.camera.width) + "x" +
                           std::to_string(cal.camera.height) +
                           "; give the calibration of the camera that recorded it";
          stop = true;
          break;
        }
        if (!f.problem.empty()) continue;  // the line extractor drops such images too
        std_msgs::Header header;
        header.frame_id = image.header.frame_id;
        header.stamp = image.header.stamp;
        uint64_t sequence = 0;
        int32_t laser_id = -1;
        if (f.trigger) {
          header.stamp = f.trigger->header.stamp;
          sequence = f.trigger->sequence;
          if (f.trigger->laser_ids.size() == 1) laser_id = f.trigger->laser_ids[0];
        }
        LaserLine lines = toLaserLineMsg(f.detections, header, sequence, laser_id,
                                         cv::Size(image.width, image.height));
        if (f.trigger) lines.exposure_s = f.trigger->exposure_s;
        if (laser_id >= 0 && cal.laser(laser_id) == nullptr) {
          result.problem = "the bag's frames come from laser " + std::to_string(laser_id) +
                           " but the calibration has no such laser; give the projector's "
                           "calibration";
          stop = true;
          break;
        }
        const ros::Time mid = midExposure(lines);
        Placement p;
        p.time_s = mid.toSec();
        if (laser_id >= 0) {
          triangulator.triangulate(laser_id, toLineCentres(lines), p.time_s, &p.points);
        } else {
          ++result.unknown_laser;
        }
        to_place.push_back(std::move(p));
      }
      placeReady(false);
      ready.erase(ready.begin(), ready.begin() + static_cast<std::ptrdiff_t>(n));
      if (progress) progress(result.frames + result.dropped, result.images);
    }
    result.process_s += seconds(started);
  };

  // Pass 2: images and triggers in the order they arrived.
  try {
    rosbag::View count_view(bag, rosbag::TopicQuery(image_topic));
    result.images = count_view.size();
    rosbag::View view(bag, rosbag::TopicQuery(
                               std::vector<std::string>{image_topic, trigger_topic, joint_topic}));
    auto read_started = Clock::now();
    for (const rosbag::MessageInstance& m : view) {
      if (stop) break;
      result.read_s += seconds(read_started);
      if (m.getTopic() == joint_topic) {
        const auto js = m.instantiate<sensor_msgs::JointState>();
        if (!js) continue;
        const auto it = std::find(js->name.begin(), js->name.end(), result.settings.joint_name);
        if (it == js->name.end() || js->position.size() < js->name.size()) continue;
        track.add(js->header.stamp.toSec(),
                  js->position[static_cast<size_t>(it - js->name.begin())]);
        ++result.encoder_samples;
        placeReady(false);
      } else if (m.getTopic() == trigger_topic) {
        const auto trigger = m.instantiate<TriggerEvent>();
        if (!trigger) continue;
        ++result.triggers;
        const uint64_t id = first_trigger_id + recent_triggers.size();
        recent_triggers.push_back(trigger);
        while (recent_triggers.size() > options.pairing.max_triggers) {
          recent_triggers.pop_front();
          ++first_trigger_id;
        }
        takeDecided(pairing.addTrigger(
            TriggerRecord{id, trigger->header.stamp.toSec(), trigger->sequence}));
      } else {
        const auto decode_started = Clock::now();
        const auto image = m.instantiate<sensor_msgs::Image>();
        result.read_s += seconds(decode_started);
        if (!image) continue;
        const uint64_t id = next_frame_id++;
        waiting.emplace(id, image);
        const double now_s = m.getTime().toSec();
        takeDecided(pairing.addFrame(FrameRecord{id, image->header.stamp.toSec(), now_s}));
        takeDecided(pairing.expire(now_s));
      }
      processReady(false);
      read_started = Clock::now();
    }
  } catch (const rosbag::BagException& e) {
    result.problem = std::string("the bag is damaged after ") + std::to_string(result.frames) +
                     " frames: " + e.what() + "; the cloud holds the frames before it";
  }
  if (!stop) takeDecided(pairing.flush());
  processReady(true);
  placeReady(true);
  if (result.encoder_samples == 0 && result.problem.empty()) {
    result.problem = "the bag has no joint states for joint '" + result.settings.joint_name +
                     "': no frame could be placed";
  }

  const auto snapshot = accumulator.snapshot();
  result.points = snapshot.flatten();
  result.scan_duration_s = have_first ? last_s - first_s : 0.0;
  return result;
}

}  // namespace scanner
