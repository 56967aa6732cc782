# Calibration tank: clear water lit for calibration, and the simulator's AprilGrid held 1.5 m in
# front of the camera at joint angle 0 (centred on the optical axis, facing the camera, tags
# upright in the image). render_calibration_views moves the target per view (FrameSpec::
# target_poses) or replaces it with another (--target).
# Ambient 0.2 brings the grid's white (albedo 0.8) at 1.5 m to about 60 % of full scale in the
# image's centre with the rig's 400 us exposure, and the black (0.04) to 3 %.
# scanner_base coordinates (z up along the joint axis), metres; the schema is in docs/design.md,
# "The simulator".
medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]   # Lambert-Beer beta for R, G, B, 1/m
  backscatter: 0.02
ambient: [0.2, 0.2, 0.2]

objects:
  # A 10 m x 10 m tank, 2.5 m deep below the scanner; grey, darker than the target's white.
  - {name: floor, type: plane, point: [0, 0, -2.5], normal: [0, 0, 1], albedo: [0.25, 0.25, 0.25]}
  - {name: wall_xp, type: plane, point: [5, 0, 0], normal: [-1, 0, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: wall_xn, type: plane, point: [-5, 0, 0], normal: [1, 0, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: wall_yp, type: plane, point: [0, 5, 0], normal: [0, -1, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: wall_yn, type: plane, point: [0, -5, 0], normal: [0, 1, 0], albedo: [0.3, 0.32, 0.35]}
  # The camera sits at (0.05, 0.25, 0) looking along +x, 15 degrees down: the grid's target frame
  # (its first tag's bottom-left corner) is put where its centre meets the optical axis 1.5 m out.
  - name: aprilgrid
    type: target
    file: ../targets/sim_aprilgrid.yaml
    translation: [1.4267, 0.646, -0.6577]
    rpy_deg: [75, 0, -90]
    white: [0.8, 0.8, 0.8]
    black: [0.04, 0.04, 0.04]
