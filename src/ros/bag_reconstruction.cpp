#include "scanner/ros/bag_reconstruction.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <iomanip>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <boost/make_shared.hpp>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <tf2/buffer_core.h>

#include "scanner/TriggerEvent.h"
#include "scanner/core/bag_file.h"
#include "scanner/core/frame_pairing.h"
#include "scanner/core/frame_placement.h"
#include "scanner/ros/conversions.h"
#include "scanner/ros/recorded_scan.h"
#include "scanner/ros/topics.h"
#include "scanner/ros/world_pose.h"

namespace scanner {
namespace {

using Clock = std::chrono::steady_clock;
// A mobile scan's frame is placed once the navigation is this far past it (see the lookup), at
// most half of the time a frame may wait.
constexpr double kHindsight_s = 1.0;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Topic names as recorded: the nodes' relative names resolved in the root namespace.
std::string rooted(const char* name) { return std::string("/") + name; }

// What the stream hands on: one of the messages the reconstruction reads.
struct Message {
  enum Kind { kImage, kTrigger, kJoint, kOdometry, kSettings } kind;
  sensor_msgs::ImageConstPtr image;
  TriggerEvent::ConstPtr trigger;
  sensor_msgs::JointStateConstPtr joint;
  nav_msgs::OdometryConstPtr odometry;
  std::string text;  // kSettings
};

template <class Msg>
boost::shared_ptr<Msg> deserialise(const uint8_t* data, uint32_t size) {
  auto m = boost::make_shared<Msg>();
  ros::serialization::IStream stream(const_cast<uint8_t*>(data), size);
  ros::serialization::deserialize(stream, *m);
  return m;
}

// An image the same way, but its pixels copied once: ROS's deserialiser sizes the vector first,
// which zero-fills it, and then copies (a revolution's bag holds 2.6 GB of pixels).
template <>
boost::shared_ptr<sensor_msgs::Image> deserialise(const uint8_t* data, uint32_t size) {
  auto m = boost::make_shared<sensor_msgs::Image>();
  ros::serialization::IStream stream(const_cast<uint8_t*>(data), size);
  stream.next(m->header);
  stream.next(m->height);
  stream.next(m->width);
  stream.next(m->encoding);
  stream.next(m->is_bigendian);
  stream.next(m->step);
  uint32_t bytes = 0;
  stream.next(bytes);
  const uint8_t* pixels = stream.advance(bytes);  // throws when the message is shorter
  m->data.assign(pixels, pixels + bytes);
  return m;
}

// A frame on its way through: the image and its trigger, then its lines.
struct Frame {
  sensor_msgs::ImageConstPtr image;
  TriggerEvent::ConstPtr trigger;  // null: none matched
  double arrival_s = 0;            // when the recorder received the image
  LineDetections detections;
  std::string problem;             // the image cannot be read
};

// The messages the reconstruction reads, deserialised on the stream's threads; null for others.
std::shared_ptr<void> decodeMessage(const BagConnection& c, const uint8_t* data, uint32_t size) {
  static const std::set<std::string> settings_topics{rooted(topics::kLineExtractorSettings),
                                                     rooted(topics::kTriangulatorSettings),
                                                     rooted(topics::kScanSettings)};
  auto m = std::make_shared<Message>();
  if (c.topic == rooted(topics::kImage)) {
    m->kind = Message::kImage;
    m->image = deserialise<sensor_msgs::Image>(data, size);
  } else if (c.topic == rooted(topics::kTriggerEvents)) {
    m->kind = Message::kTrigger;
    m->trigger = deserialise<TriggerEvent>(data, size);
  } else if (c.topic == rooted(topics::kJointStates)) {
    m->kind = Message::kJoint;
    m->joint = deserialise<sensor_msgs::JointState>(data, size);
  } else if (c.topic == rooted(topics::kNavOdometry)) {
    m->kind = Message::kOdometry;
    m->odometry = deserialise<nav_msgs::Odometry>(data, size);
  } else if (settings_topics.count(c.topic)) {
    m->kind = Message::kSettings;
    m->text = stringMessage(std::vector<uint8_t>(data, data + size));
  } else {
    return nullptr;
  }
  return m;
}

// "the settings on /x changed while the scan ran, at T s (a: 1 -> 2): ...", or "" when the text
// is the first one seen on the topic or the same as it.
std::string settingsChangeNote(const std::string& topic, double time_s, const std::string& text,
                               std::map<std::string, std::string>* first) {
  const auto seen = first->emplace(topic, text);
  if (seen.second || seen.first->second == text) return "";
  std::ostringstream note;
  note << "the settings on " << topic << " changed while the scan ran, at " << std::fixed
       << std::setprecision(3) << time_s << " s (";
  const auto changes = settingsChanges(seen.first->second, text);
  for (size_t i = 0; i < changes.size(); ++i) note << (i ? "; " : "") << changes[i];
  note << "): the rebuild uses the first ones throughout";
  seen.first->second = text;
  return note.str();
}

// The settings of each stage: the recorded ones (or the defaults, said so), with the options'
// layers over them.
void resolveStages(const BagReconstructionOptions& options, const RecordedScan& recorded,
                   BagReconstructionResult* r) {
  auto note = [&](const std::optional<SettingsLayer>& layer, const char* topic) {
    if (!layer) r->notes.push_back(missingSettingsNote(options.bag_path, topic));
  };
  note(recorded.line_extractor, topics::kLineExtractorSettings);
  note(recorded.triangulator, topics::kTriangulatorSettings);
  note(recorded.accumulator, topics::kScanSettings);
  const LineExtractionSettings extraction = defaultLineExtractionSettings(r->calibration.projector);
  r->line_extractor = resolveSettings(extraction, recorded.line_extractor, extraction,
                                      options.line_extractor, &readLineExtractionSettings);
  const TriangulationOptions triangulation;
  r->triangulator = resolveSettings(triangulation, recorded.triangulator, triangulation,
                                    options.triangulator, &readTriangulationSettings);
  r->accumulator = resolveSettings(defaultAccumulatorSettings(), recorded.accumulator,
                                   accumulatorSettingsBeforeRecording(), options.accumulator,
                                   &readAccumulatorSettings);
}

}  // namespace

BagReconstructionResult reconstructBag(const BagReconstructionOptions& options,
                                       const ReconstructionProgress& progress) {
  BagReconstructionResult result;
  const std::string& path = options.bag_path;
  const std::string image_topic = rooted(topics::kImage),
                    trigger_topic = rooted(topics::kTriggerEvents),
                    joint_topic = rooted(topics::kJointStates);
  const std::string odometry_topic = rooted(topics::kNavOdometry);
  // A complete bag says what it holds; one cut off is read for whatever it has.
  std::optional<std::set<std::string>> indexed;
  if (const auto connections = indexedBagConnections(path)) {
    std::set<std::string>& present = indexed.emplace();
    for (const BagConnection& c : *connections) present.insert(c.topic);
    std::string missing;
    for (const std::string& t : {image_topic, trigger_topic, joint_topic}) {
      if (!present.count(t)) missing += (missing.empty() ? "" : ", ") + t;
    }
    if (!missing.empty()) {
      throw BagFileError("bag '" + path + "' has no " + missing +
                         "; record the raw topics (rotate_scan.launch record:=FILE records "
                         "them all)");
    }
  }

  // The calibration and the settings: the recorded ones unless given.
  const RecordedScan recorded = readRecordedScan(path);
  if (!options.calibration_path.empty()) {
    result.calibration = loadCalibration(options.calibration_path);
    result.calibration_origin = options.calibration_path;
  } else if (recorded.calibration) {
    result.calibration = parseCalibration(recorded.calibration->yaml, recorded.calibration->source);
    result.calibration_origin = "recorded in " + recorded.calibration->source;
  } else {
    throw BagFileError("bag '" + path + "' holds no /calibration (it was recorded without the "
                       "accumulator running); give one with --calibration FILE");
  }
  resolveStages(options, recorded, &result);
  const Calibration& cal = result.calibration;
  const AccumulatorSettings& accumulation = result.accumulator.settings;

  // A moving base: the frames placed in world_frame from the navigation the bag recorded (its
  // poses into tf2, as the accumulator does with odometry_tf) and the mount.
  const std::string& world_frame = accumulation.world_frame;
  result.mobile = !world_frame.empty();
  tf2::BufferCore tf;
  NavigationWatch navigation(accumulation.navigation);
  std::string navigation_error;
  bool draining = false;  // the bag has ended: the frames still waiting are decided
  if (!result.mobile && indexed && indexed->count(odometry_topic)) {
    result.notes.push_back(
        "bag '" + path + "' holds " + odometry_topic + " but its settings place the frames in " +
        topics::kBaseFrame + " (a static scan): a mobile scan recorded before the settings "
        "recorded world_frame is rebuilt as one with --set accumulator.world_frame=odom");
  }
  if (!result.mobile && !options.mount_path.empty()) {
    throw BagFileError("a mount (" + options.mount_path + ") is for a mobile scan, but bag '" +
                       path + "' is of a static one (its accumulator placed the frames in " +
                       topics::kBaseFrame + "); leave the mount out, or place the frames on a " +
                       "moving base with --set accumulator.world_frame=odom");
  }
  if (result.mobile) {
    if (indexed && !indexed->count(odometry_topic)) {
      throw BagFileError("bag '" + path + "' is of a mobile scan (its accumulator placed the "
                         "frames in " + world_frame + ") but holds no " + odometry_topic +
                         ": without the navigation no frame has a pose; record it too "
                         "(mobile_scan.launch record:=FILE records it)");
    }
    // The given mount, or the one the bag recorded (its error says to give one).
    const std::string mount_source = options.mount_path.empty() ? "bag:" + path
                                                                : options.mount_path;
    result.vehicle_T_base =
        loadMountSource(mount_source, accumulation.vehicle_frame, topics::kBaseFrame);
    result.mount_origin = options.mount_path.empty() ? "recorded in " + path + " (/tf_static)"
                                                     : options.mount_path;
    tf.setTransform(toTransformMsg(result.vehicle_T_base, accumulation.vehicle_frame,
                                   topics::kBaseFrame, ros::Time(0)),
                    "mount", /*is_static=*/true);
  }

  // The pieces the nodes run, composed as the nodes compose them.
  const std::unique_ptr<const FrameLineExtractor> extractor =
      makeFrameLineExtractor(cal, result.line_extractor.settings);
  const Triangulator triangulator(cal, result.triangulator.settings);
  FrameTriggerQueue<std::shared_ptr<Frame>, TriggerEvent::ConstPtr> pairing(
      result.line_extractor.settings.pairing);
  // The rotor-to-camera mount as the accumulator node has it: through tf's message.
  const Rigid3 rotor_T_camera =
      toRigid3(toTransformMsg(cal.rotor_T_camera, "rotor", "camera", ros::Time(0)));
  FramePlacer placer(
      accumulation, cal.encoder_offset_rad,
      [&](const std::string&) { return std::optional<Rigid3>(rotor_T_camera); },
      result.mobile ? FramePlacer::WorldLookup([&](double time_s) {
        // With hindsight: a frame waits until the navigation has run kHindsight_s past it (or
        // the bag has ended), so that a sample stamped back into its stretch soon after, which
        // a live scan may learn of only once it has placed the frame, leaves it out here, and
        // how the frames are batched does not decide it (a sample stamped back by more than
        // that still may).
        if (!draining && !navigation.empty() &&
            navigation.newestStamp() <
                time_s + std::min(kHindsight_s, 0.5 * accumulation.max_wait_s)) {
          return WorldPose{WorldPose::Status::kWait, Rigid3::Identity()};
        }
        return lookupWorldPose(navigation, tf, world_frame, topics::kBaseFrame, time_s,
                               odometry_topic, &navigation_error);
      })
                    : FramePlacer::WorldLookup());

  std::deque<std::shared_ptr<Frame>> ready;  // paired, in frame order, waiting for extraction
  bool stop = false, have_first = false;
  double first_s = 0, last_s = 0, now_s = 0;
  auto account = [&](const std::vector<FramePlacement>& placed) {
    for (const FramePlacement& p : placed) {
      if (p.outcome != FrameOutcome::kPlaced) continue;
      if (!have_first) first_s = p.time_s;
      have_first = true;
      last_s = p.time_s;
    }
    if (placer.progress().complete) stop = true;
  };
  auto takeDecided = [&](auto decided) {
    for (auto& d : decided) {
      d.frame->trigger = d.trigger;
      ready.push_back(std::move(d.frame));
    }
  };

  // Extracts the ready frames on the threads, then triangulates and places them in order.
  auto processReady = [&](bool all) {
    const auto started = Clock::now();
    const int threads = std::max(1, options.threads);
    const size_t batch = static_cast<size_t>(threads) * 4;
    while (!stop && (ready.size() >= batch || (all && !ready.empty()))) {
      const size_t n = std::min(batch, ready.size());
      std::vector<std::thread> workers;
      for (int w = 0; w < threads; ++w) {
        workers.emplace_back([&, w] {
          for (size_t i = static_cast<size_t>(w); i < n; i += static_cast<size_t>(threads)) {
            Frame& f = *ready[i];
            f.problem = imageProblem(*f.image);
            if (!f.problem.empty()) continue;
            try {
              f.detections = extractor->extract(toImageMatrix(*f.image), f.image->encoding);
            } catch (const std::invalid_argument& e) {
              f.problem = e.what();
            }
          }
        });
      }
      for (auto& w : workers) w.join();
      for (size_t i = 0; i < n && !stop; ++i) {
        const Frame& f = *ready[i];
        if (!f.problem.empty()) continue;  // the line extractor drops such images too
        const LaserLine lines = toFrameLaserLine(f.detections, *f.image, f.trigger.get());
        const std::string mismatch = frameCalibrationProblem(lines, cal, result.calibration_origin);
        if (!mismatch.empty()) {
          result.problem = mismatch;
          stop = true;
          break;
        }
        const double t = midExposure(lines).toSec();
        std::vector<ScanPoint> points;
        if (lacksLaser(lines)) ++result.unknown_laser;
        triangulateLaserLine(triangulator, lines, t, &points, &result.undecoded);
        if (const auto refused = placer.addFrame(t, f.arrival_s, lines.header.frame_id,
                                                 std::move(points))) {
          account({*refused});
        }
        account(placer.process(now_s));
      }
      ready.erase(ready.begin(), ready.begin() + static_cast<std::ptrdiff_t>(n));
    }
    result.process_s += secondsSince(started);
  };

  // One pass in the order the messages were recorded; they are deserialised on the stream's
  // threads.
  BagMessageStream stream(path, [](const BagConnection& c, double, const uint8_t* data,
                                   uint32_t size) { return decodeMessage(c, data, size); });
  std::map<std::string, std::string> first_settings;  // topic -> its first text
  const std::string& joint_name = accumulation.joint_name;
  double waited_s = 0;
  for (;;) {
    BagMessageStream::Item item;
    const auto waiting = Clock::now();
    const bool more = !stop && stream.next(&item);
    waited_s += secondsSince(waiting);
    if (!more) break;
    now_s = item.time_s;
    const Message& m = *std::static_pointer_cast<Message>(item.value);
    if (m.kind == Message::kJoint) {
      const auto it = std::find(m.joint->name.begin(), m.joint->name.end(), joint_name);
      if (it == m.joint->name.end() || m.joint->position.size() < m.joint->name.size()) continue;
      placer.addEncoderSample(m.joint->header.stamp.toSec(),
                              m.joint->position[static_cast<size_t>(it - m.joint->name.begin())]);
      ++result.encoder_samples;
      account(placer.process(now_s));
    } else if (m.kind == Message::kOdometry) {
      if (!result.mobile) continue;
      if (result.navigation_samples == 0) {
        const std::string frames = odometryFramesProblem(*m.odometry, world_frame,
                                                         accumulation.vehicle_frame);
        if (!frames.empty()) result.notes.push_back(frames);
      }
      ++result.navigation_samples;
      addOdometry(*m.odometry, &navigation, &tf);
      account(placer.process(now_s));
    } else if (m.kind == Message::kTrigger) {
      ++result.triggers;
      takeDecided(pairing.addTrigger(m.trigger, m.trigger->header.stamp.toSec(),
                                     m.trigger->sequence));
    } else if (m.kind == Message::kImage) {
      ++result.images;
      auto frame = std::make_shared<Frame>();
      frame->image = m.image;
      frame->arrival_s = item.time_s;
      takeDecided(pairing.addFrame(frame, m.image->header.stamp.toSec(), item.time_s));
    } else {
      const std::string note =
          settingsChangeNote(item.connection->topic, item.time_s, m.text, &first_settings);
      if (!note.empty()) result.notes.push_back(note);
    }
    processReady(false);
    if (progress) progress(stream.bytesRead(), stream.fileSize());
  }
  result.read_s = waited_s;
  if (!stop) takeDecided(pairing.flush());
  processReady(true);
  draining = true;
  account(placer.process(now_s, /*final=*/true));
  const std::string damage = stream.problem();
  if (!damage.empty() && result.problem.empty()) {
    result.problem = damage + "; the cloud holds the frames before it";
  }
  if (result.mobile && result.navigation_samples == 0 && result.problem.empty()) {
    result.problem = "the bag has no navigation on " + odometry_topic + ": no frame could be "
                     "placed in " + world_frame;
  }
  if (result.mobile && placer.path().empty() && result.problem.empty()) {
    result.problem = "no frame could be placed in " + world_frame + " from the navigation" +
                     (navigation_error.empty() ? std::string() : " (" + navigation_error + ")");
  }
  if (result.encoder_samples == 0 && result.problem.empty()) {
    result.problem = "the bag has no joint states for joint '" + joint_name +
                     "': no frame could be placed";
  }

  const FramePlacementCounters& c = placer.counters();
  const AccumulationProgress p = placer.progress();
  result.frames = p.frames;
  result.standstill = p.repeated_frames;
  result.dropped = c.dropped();
  result.before_encoder = c.before_encoder;
  result.before_navigation = c.before_navigation;
  result.navigation_late = c.navigation_late;
  result.navigation_fault = c.navigation_fault;
  result.navigation = navigation.counters();
  result.path = placer.path();
  result.complete = p.complete;
  result.points = placer.accumulator().snapshot().flatten();
  result.placed = placer.accumulator().frames();
  result.scan_duration_s = have_first ? last_s - first_s : 0.0;
  return result;
}

}  // namespace scanner
