# The simulated scanner: the reference unit of docs/design.md ("The instrument").
# Frames: camera_optical (z forward, x right, y down) and scanner_rotor (z along the joint axis).
camera:                       # FLIR Blackfly 2.3 MP colour (Sony IMX249) with a 12.5 mm lens
  width: 1920
  height: 1200
  pixel_pitch_um: 5.86
  focal_length_mm: 12.5
  principal_point: [959.5, 599.5]
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]   # plumb_bob k1 k2 p1 p2 k3
  f_number: 2.8
port:                         # flat acrylic port in front of the lens
  type: flat
  normal: [0.0, 0.0, 1.0]
  distance_m: 0.010
  thickness_m: 0.012
  refractive_index_air: 1.0
  refractive_index_port: 1.49   # the water's index comes from the scene's medium
mount:                        # camera_optical on scanner_rotor
  camera_position_m: [0.05, 0.25, 0.0]    # the 0.5 m bar is centred on the joint axis
  camera_tilt_deg: 15                      # looking down
  camera_yaw_deg: 0
  camera_roll_deg: 0
projector:                    # cross-line projector at the other end of the bar
  position_m: [0.5, 0.0, 0.0]  # fan apex in camera_optical
  aim_point_m: [0.0, 0.0, 2.0] # the fans' centres cross on the optical axis 2 m out
  lasers:
    - id: 0
      name: laser_a
      color: green
      wavelength_nm: 525
      line_angle_deg: 45       # the line's angle from the camera's vertical axis
      fan_angle_deg: 32        # in water
      sheet_sigma_mm: 0.6      # Gaussian sigma of the sheet's thickness
      power_mw: 500
      channel_response: [0.04, 0.65, 0.18]   # IMX249 R, G, B quantum efficiency at 525 nm
    - id: 1
      name: laser_b
      color: green
      wavelength_nm: 525
      line_angle_deg: -45
      fan_angle_deg: 32
      sheet_sigma_mm: 0.6
      power_mw: 500
      channel_response: [0.04, 0.65, 0.18]
sensor:
  exposure_us: 400
  gain_db: 0
  full_well_e: 33000
  read_noise_e: 7
  bit_depth: 8
  speckle_contrast: 0.0
encoder:                      # absolute encoder on the joint
  bits: 12
  noise_rad: 0.0003
  latency_s: 0.002
  rate_hz: 200
  offset_rad: 0.0
render:
  supersampling: 3            # samples per pixel side where a laser sheet is seen
  texture_supersampling: 4    # samples per pixel side where a target's print changes
