# The simulated scanner with the coded multi-line projector (docs/design.md, "The instrument"): the
# reference unit's camera, port, mount, sensor and encoder (sim_rig.yaml).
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
projector:                    # the coded multi-line projector at the other end of the bar
  position_m: [0.5, 0.0, 0.0]  # fan apex in camera_optical
  aim_point_m: [0.0, 0.0, 1.0] # the middle of the pattern on the optical axis 1 m out
  coded:
    pattern: paper             # 54 sheets in 6 colours, every window of 3 unique (color_code.h)
    sheets: 54
    first_angle_deg: -5.4      # the sheets' angles about the aim, evenly spaced (the paper's range)
    last_angle_deg: 3.5
    fan_angle_deg: 40          # in water, along the sheet
    sheet_sigma_mm: 0.4
    power_mw: 100              # per sheet
    colors:                    # wavelength and IMX249 R, G, B quantum efficiency of each colour
      red: {wavelength_nm: 638, channel_response: [0.60, 0.06, 0.02]}
      yellow: {wavelength_nm: 589, channel_response: [0.45, 0.42, 0.04]}
      green: {wavelength_nm: 520, channel_response: [0.04, 0.65, 0.20]}
      cyan: {wavelength_nm: 488, channel_response: [0.03, 0.45, 0.45]}
      blue: {wavelength_nm: 450, channel_response: [0.03, 0.10, 0.62]}
      magenta: {wavelength_nm: 544, channel_response: [0.31, 0.08, 0.32], mixed: true}  # red + blue diodes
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
