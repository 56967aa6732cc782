# The coded projector's decoder options in the simulator (core/line_extraction_config.h,
# loadCodedLineExtractorOptions): the line extractor's coded_config parameter (launch/
# line_extractor.launch), reconstruct_bag --coded-config. Every key is optional.
# Which decoder gives each line its sheet: dp (dynamic programming over each image row, the
# default) or paper (the coded-projector paper's colour windows).
decoder: dp
# The hue (degrees) each laser colour has in this camera's images where the pattern is aimed (1 m
# out, fresh water): the simulated IMX249's R, G, B responses to each colour (sim_rig_coded.yaml,
# channel_response; sensorHueDeg). One wavelength keeps its hue at every range; the magenta of a
# red and a blue diode turns towards blue as the water takes its red (284 deg at the port, 254 at
# 1 m, 237 at 2 m: test_coded_projector HueAgainstRange). The decoder follows the range: each
# frame is decoded with these, then each colour's hue is moved to the median hue of the centres
# decoded as its sheets (a colour with fewer than follow_min_centres of them, or a move under
# follow_min_shift_deg, stays) and the frame decoded again, up to follow_hue_passes times (0
# holds them as given).
# follow_hue_passes: 2
# follow_min_centres: 100
# follow_min_shift_deg: 1.0
# A colour left out keeps its nominal hue (red 0, yellow 60, green 120, cyan 180, blue 240,
# magenta 300).
hues_deg: {red: 4.1, yellow: 55.6, green: 135.7, cyan: 180.0, blue: 232.9, magenta: 253.9}
# A centre whose high-passed colour is greyer than this (HSV saturation) has no colour.
min_saturation: 0.25
# A centre farther than this in hue from every expected hue has no colour.
max_hue_distance_deg: 30.0
# Depth edges (the defaults, core/coded_extraction.h and coded_decoding.h): a linked line is cut
# where its centres change colour for this many centres in a row, where it steps sideways by
# more than max_step_px, and where its brightness changes by more than max_brightness_ratio.
# min_color_run: 3
# max_step_px: 1.0
# max_brightness_ratio: 1.4
# A line whose median hue is within ambiguous_hue_deg of being as near a second colour's hue as
# its own may be either (magenta turns towards blue with range): it is decoded only where the
# pattern has one place for its run. 0: every line is its nearest colour.
# ambiguous_hue_deg: 8.0
# A piece of a line is decoded when min_rows of its decoded rows in a row give it one sheet and
# that sheet has min_agreement of them; it is cut again where its rows' sheet changes and the
# line steps by edge_step_px or changes brightness by edge_strength_ratio there. A line whose
# colour has less than min_color_confidence of its centres' weight is read as of no colour.
# min_rows: 3
# min_agreement: 0.667
# edge_step_px: 0.15
# edge_strength_ratio: 1.4
# min_color_confidence: 0.6
# The working range (metres from the camera): a line can only be a sheet whose light falls
# within it along the line's pixel ray.
# band_min_m: 0.4
# band_max_m: 3.0
