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
# 1 m, 237 at 2 m: test_coded_projector HueAgainstRange), so set these for the range scanned.
# A colour left out keeps its nominal hue (red 0, yellow 60, green 120, cyan 180, blue 240,
# magenta 300).
hues_deg: {red: 4.1, yellow: 55.6, green: 135.7, cyan: 180.0, blue: 232.9, magenta: 253.9}
# A centre whose high-passed colour is greyer than this (HSV saturation) has no colour.
min_saturation: 0.25
# A centre farther than this in hue from every expected hue has no colour.
max_hue_distance_deg: 30.0
