// Offline reconstruction straight from a bag of the raw topics, in one process: the same core code
// the nodes run (frame pairing, line extraction, triangulation, encoder track, accumulation),
// in the same order and with the same settings, so that the cloud is the one the live scan made.
// The bag's chunks (uncompressed or LZ4) are read and decoded here on their own threads, in file
// order; line extraction runs on several threads; everything after it runs in frame order.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "scanner/core/calibration.h"
#include "scanner/core/frame_pairing.h"
#include "scanner/core/coded_decoding.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/scan_cloud.h"
#include "scanner/core/triangulation.h"
#include "scanner/ros/scan_settings.h"

namespace scanner {

struct BagReconstructionOptions {
  std::string bag_path;
  std::string calibration_path;              // "": the calibration recorded in the bag
  std::optional<double> revolutions;         // unset: the recorded scan_settings' (else 1)
  int threads = 2;                           // line extraction threads
  LineExtractorOptions extractor;            // the line extractor node's defaults
  CodedLineExtractorOptions coded;           // the same, when the calibration's projector is coded
  FramePairingOptions pairing;
  TriangulationOptions triangulation;
};

struct BagReconstructionResult {
  std::vector<ScanPoint> points;  // scanner_base
  Calibration calibration;
  ScanSettings settings;
  uint64_t images = 0, triggers = 0, encoder_samples = 0;
  uint64_t frames = 0;            // placed (those at a standstill included)
  uint64_t standstill = 0;        // placed, but every point repeated a view (standstill_deg)
  uint64_t unknown_laser = 0;     // frames without a trigger: placed without points
  uint64_t undecoded = 0;         // centres of lines whose sheet was not decoded (coded projector)
  uint64_t dropped = 0;           // no encoder angle, duplicate
  uint64_t before_encoder = 0;    // taken before the first encoder sample: left out
  double scan_duration_s = 0;     // first to last accumulated frame, in the bag's time
  double read_s = 0;              // wall time reading and decoding the bag's messages
  double process_s = 0;           // wall time extracting, triangulating, accumulating
  bool complete = false;          // the requested revolutions were all there
  // What went wrong, in words a user can act on; the points before it are kept.
  std::string problem;
};

// A calibration from a YAML file, or with "bag:PATH" the one recorded in a bag's /calibration.
// Throws ConfigError or std::runtime_error naming the file and what is wrong.
Calibration loadCalibrationSource(const std::string& source);
// Likewise the accumulator settings: a YAML file, or "bag:PATH" for a bag's /scan_settings.
ScanSettings loadScanSettingsSource(const std::string& source);

// Progress: frames done, frames in the bag.
using ReconstructionProgress = std::function<void(uint64_t done, uint64_t total)>;

// Reconstructs the bag. Throws std::runtime_error (naming the bag, the topic or the key) when
// nothing can be reconstructed: the bag cannot be opened, a topic it needs is missing, no
// calibration. Damage found later (a corrupted chunk, a laser or image size the calibration does
// not know) ends the reconstruction with result.problem set and the points made so far.
BagReconstructionResult reconstructBag(const BagReconstructionOptions& options,
                                       const ReconstructionProgress& progress = {});

}  // namespace scanner
