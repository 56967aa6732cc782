# Line extractor options for the red ring laser in pipes in ../shared/data/real/pipe_ring_laser
# (960x720 PNG frames from compressed video, RGBA), tuned on them with
# test/core/test_line_extraction_real.cpp. Keys: see line_extractor.yaml; absent ones default.
segmentation:
  color: red
  # The ring's far (upper) side is very faint: a red excess of 6..12 grey levels over a black
  # background.
  min_signal: 8.0
  # Removes the smooth glow of the lit frames, where the pipe wall itself is yellow.
  high_pass_sigma_px: 4.0
steger:
  # The ring is about 1.5 px wide, but the video's block artefacts put short ridges beside it;
  # sigma 2 smooths them and keeps the faint side's strength (0.8..2) above the threshold.
  sigma_px: 2.0
  min_strength: 0.8
  # The artefacts link into straight pieces of 10..17 centres.
  min_points: 15
