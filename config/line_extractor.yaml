# Line extractor options (include/scanner/core/line_extraction.h), read by
# loadLineExtractorOptions and by `extract_lines --config`. Every key is optional; the values
# below are the defaults. An unknown key is an error.
segmentation:
  # Laser colour: green | red | blue | white. The laser signal is the laser's channel minus the
  # mean of the other two (white, and every mono image: the brightness).
  color: green
  # Least laser signal, in 8-bit grey levels (16-bit images are scaled to 8 bits), of a pixel
  # that may hold the line; only tiles holding one are searched.
  min_signal: 25.0
  # Sigma (px) of a Gaussian blur subtracted from the signal before the threshold, which
  # removes smooth background light; 0 turns it off.
  high_pass_sigma_px: 0.0
  # Every step-th row and column is tested (1..8); a line a few pixels wide is not missed.
  sample_step: 2
steger:
  # Scale of the Gaussian derivatives, px: about the line's width (profile sigma) / sqrt(3).
  sigma_px: 1.5
  # Least -(second derivative) across the line at a centre, 8-bit grey levels per px^2.
  min_strength: 2.0
  # The Hessian's strong eigenvalue must exceed the other by this factor (rejects blobs, corners).
  min_anisotropy: 2.0
  # Linking: greatest distance (px, 1..10) and turn of the normal (degrees, (0, 90]) between
  # consecutive centres of one line.
  max_link_distance_px: 2.5
  max_link_angle_deg: 35.0
  # Lines of fewer centres are dropped.
  min_points: 10
