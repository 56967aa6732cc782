# Line extractor options for the green-laser desktop scanner's photos in ../shared/data/real/
# (green_laser_desktop/laser_calib: 640x480 JPEG, a hand-held chessboard), tuned on them with
# test/core/test_line_extraction_real.cpp. Keys: see line_extractor.yaml; absent ones default.
segmentation:
  color: green
  # On the white board the line is nearly white (the camera clips it and JPEG keeps colour at
  # half resolution): its green excess is only 10..15 grey levels above the board's, so the
  # threshold must be low. Nothing else in these rooms is as green.
  min_signal: 8.0
steger:
  # The line is about 1.5 px (profile sigma) wide; sigma 2 averages over JPEG's 8x8 blocks.
  sigma_px: 2.0
  # The faint line on the white board has strength 1.2..3; the colour fringes of the board's
  # dark frame about 1.5 (a few short pieces get through, 0.3 % of the points).
  min_strength: 1.0
