// The keys of the line extractor's options, read one way wherever they are written: its options
// files (segmentation: and steger: maps, config/line_extractor*.yaml), the coded decoder's file
// (config/coded_decoder*.yaml) and the flat settings a scan records (stage_settings.h). Each
// reader takes the keys it knows from `m` over the values in *out; the caller finishes `m`.
// Internal to the core library.
#pragma once

#include "scanner/core/coded_decoding.h"
#include "scanner/core/frame_pairing.h"
#include "scanner/core/line_extraction.h"
#include "scanner/core/yaml_strict.h"

namespace scanner {

// color, min_signal, high_pass_sigma_px, sample_step.
void readSegmentationKeys(StrictMap& m, SegmentationOptions* out);
// sigma_px, min_strength, min_anisotropy, max_link_distance_px, max_link_angle_deg, min_points.
void readStegerKeys(StrictMap& m, StegerOptions* out);
// max_latency_s, max_wait_s, trigger_queue_size, frame_queue_size.
void readPairingKeys(StrictMap& m, FramePairingOptions* out);
// decoder, row_step, hues_deg, min_saturation, max_hue_distance_deg, min_color_run, max_step_px,
// max_brightness_ratio, ambiguous_hue_deg, min_rows, min_agreement, edge_step_px, edge_strength_ratio,
// min_color_confidence, follow_hue_passes, follow_min_centres,
// follow_min_shift_deg, band_min_m, band_max_m.
void readCodedKeys(StrictMap& m, CodedLineExtractorOptions* out);

}  // namespace scanner
