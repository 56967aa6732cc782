# Calibration room for live calibration in the simulator (launch/calibrate_camera.launch): the
# simulator's AprilGrid printed six times round the scanner, 60 degrees apart, 1.9-3.0 m from the
# camera, tilted up to 35 degrees and shifted off the optical axis, so that one turn of the joint
# shows the camera the grid at many positions, sizes and tilts, as a person presenting a board
# would. Made by hand from azimuth, distance and tilts (see the git history for the script);
# every grid has the same tag ids, so at most one is used in a frame (two at once are ignored as
# duplicates and counted). Lit as config/scenes/calib_tank.yaml. scanner_base, metres.
medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]
  backscatter: 0.02
ambient: [0.2, 0.2, 0.2]

objects:
  - {name: floor, type: plane, point: [0, 0, -2.5], normal: [0, 0, 1], albedo: [0.25, 0.25, 0.25]}
  - {name: wall_xp, type: plane, point: [5, 0, 0], normal: [-1, 0, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: wall_xn, type: plane, point: [-5, 0, 0], normal: [1, 0, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: wall_yp, type: plane, point: [0, 5, 0], normal: [0, -1, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: wall_yn, type: plane, point: [0, -5, 0], normal: [0, 1, 0], albedo: [0.3, 0.32, 0.35]}
  - {name: grid_000, type: target, file: ../targets/sim_aprilgrid.yaml, translation: [2.1028, 0.6460, -0.8389], rpy_deg: [75.00, -0.00, -90.00]}
  - {name: grid_060, type: target, file: ../targets/sim_aprilgrid.yaml, translation: [1.1911, 2.8489, -0.7236], rpy_deg: [98.68, 4.98, -59.62]}
  - {name: grid_120, type: target, file: ../targets/sim_aprilgrid.yaml, translation: [-1.4454, 0.9592, -0.7382], rpy_deg: [46.78, 14.00, 44.43]}
  - {name: grid_180, type: target, file: ../targets/sim_aprilgrid.yaml, translation: [-2.6195, -0.3244, -1.3244], rpy_deg: [85.90, 2.87, 124.90]}
  - {name: grid_240, type: target, file: ../targets/sim_aprilgrid.yaml, translation: [-0.4547, -2.5054, -0.7525], rpy_deg: [57.60, -14.03, 129.09]}
  - {name: grid_300, type: target, file: ../targets/sim_aprilgrid.yaml, translation: [1.8503, -1.9249, -0.9586], rpy_deg: [109.72, -3.40, -140.59]}
