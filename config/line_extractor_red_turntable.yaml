# Line extractor options for the red-laser turntable photos in ../shared/data/real/
# (stripe_on_checkerboard, turntable_vase: one camera, 1152x768 PNG), tuned on them with
# test/core/test_line_extraction_real.cpp. Keys: see line_extractor.yaml; absent ones default.
segmentation:
  color: red
  # The laser's red excess peaks at 80..115 grey levels; the wood, the tape and the clay vase are
  # red-ish too (up to ~50), which the high-pass removes: about 45 regions are searched a frame
  # instead of 125, and the red fringes that chromatic aberration puts along the board's dark /
  # bright edges (excess 10..20) are no longer searched.
  min_signal: 30.0
  high_pass_sigma_px: 6.0
steger:
  # The line's profile is about 2 px (sigma) wide on the dark squares and up to 4 px where it
  # saturates on the white ones, with a flat top; sigma 2 holds that top as one ridge (sigma 1.5
  # breaks the line there) and weakens the 1.5 px wide fringes more than the line.
  sigma_px: 2.0
  min_strength: 2.0
