// Offline reconstruction straight from a bag of the raw topics, in one process, composed of the
// pieces the nodes run: frames paired with trigger events (FrameTriggerQueue), each frame's
// extractor built from the settings (makeFrameLineExtractor), its lines checked against the
// calibration and triangulated (conversions.h), and placed at its joint angle (FramePlacer), in
// the order the recorder received the messages and with the settings the scan recorded unless
// overridden, so that the cloud is the one the live scan made. The bag is read by
// core/bag_file.h on its own threads; line extraction runs on several threads; everything after
// it runs in frame order.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "scanner/core/calibration.h"
#include "scanner/core/scan_accumulator.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/stage_settings.h"

namespace scanner {

struct BagReconstructionOptions {
  std::string bag_path;
  std::string calibration_path;  // "": the calibration recorded in the bag
  // Layers over each stage's recorded settings (a file, --set); a key the stage lacks is an error.
  std::vector<SettingsLayer> line_extractor, triangulator, accumulator;
  int threads = 2;               // line extraction threads
  // A mobile scan's mount (vehicle -> scanner_base), a file or bag:FILE; "": the one the bag
  // recorded in /tf_static.
  std::string mount_path;
};

struct BagReconstructionResult {
  std::vector<ScanPoint> points;  // scanner_base (a mobile scan: world_frame)
  std::vector<PlacedFrame> placed;  // the frames that made them (ScanAccumulator::frames)
  // A mobile scan (the recorded settings' world_frame): points and frames in world_frame, each
  // placed frame's base pose, the mount used, and the navigation's count.
  bool mobile = false;
  std::vector<PathPose> path;
  Rigid3 vehicle_T_base = Rigid3::Identity();
  std::string mount_origin;
  uint64_t navigation_samples = 0;
  uint64_t before_navigation = 0;  // frames before the first navigation sample: left out
  uint64_t navigation_late = 0;    // no navigation after them (it stopped): dropped
  uint64_t navigation_fault = 0;   // in a gap, jump or backwards stretch: dropped
  NavigationWatch::Counters navigation;
  Calibration calibration;
  std::string calibration_origin;  // "recorded in BAG" or the file given
  ResolvedSettings<LineExtractionSettings> line_extractor;
  ResolvedSettings<TriangulationOptions> triangulator;
  ResolvedSettings<AccumulatorSettings> accumulator;
  // What the user should know about the rebuild: stages whose settings the bag lacks (made
  // before they were recorded), settings changed while the scan ran.
  std::vector<std::string> notes;
  uint64_t images = 0, triggers = 0, encoder_samples = 0;
  uint64_t frames = 0;            // placed (those at a standstill included)
  uint64_t standstill = 0;        // placed, but every point repeated a view (standstill_deg)
  uint64_t unknown_laser = 0;     // frames without a trigger: placed without points
  uint64_t undecoded = 0;         // centres of lines whose sheet was not decoded (coded projector)
  uint64_t dropped = 0;           // no encoder angle, duplicate
  uint64_t before_encoder = 0;    // taken before the first encoder sample: left out
  double scan_duration_s = 0;     // first to last accumulated frame, in the bag's time
  double read_s = 0;              // wall time the main thread waited for the bag's messages
  double process_s = 0;           // wall time extracting, triangulating, accumulating
  bool complete = false;          // the requested revolutions were all there
  // What went wrong, in words a user can act on; the points before it are kept.
  std::string problem;
};

// Progress: bytes of the bag read, its size.
using ReconstructionProgress = std::function<void(uint64_t done, uint64_t total)>;

// Reconstructs the bag. Throws std::runtime_error (BagFileError, ConfigError: naming the bag, the
// topic or the key) when nothing can be reconstructed: the bag cannot be opened, a topic it needs
// is missing, no calibration, a bad override. Damage found later (a corrupted or cut-off chunk, a
// laser or image size the calibration does not know) ends the reconstruction with
// result.problem set and the points made so far.
BagReconstructionResult reconstructBag(const BagReconstructionOptions& options,
                                       const ReconstructionProgress& progress = {});

}  // namespace scanner
