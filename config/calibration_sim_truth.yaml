# scanner calibration (docs/design.md, "The calibration file"); metres, radians, pixels.
camera:
  width: 1920
  height: 1200
  fx: 2133.1058020477817
  fy: 2133.1058020477817
  cx: 959.5
  cy: 599.5
  distortion_model: plumb_bob
  distortion: [0, 0, 0, 0, 0]
port:
  type: flat
  normal: [0, 0, 1]
  distance_m: 0.01
  thickness_m: 0.012
  refractive_index_air: 1
  refractive_index_port: 1.49
  refractive_index_water: 1.333
lasers:
  - id: 0
    name: laser_a
    color: green
    wavelength_nm: 525
    plane:
      normal: [-0.69631062382279141, 0.69631062382279141, -0.17407765595569785]
      d: 0.3481553119113957
  - id: 1
    name: laser_b
    color: green
    wavelength_nm: 525
    plane:
      normal: [-0.69631062382279141, -0.69631062382279141, -0.17407765595569785]
      d: 0.3481553119113957
rotor_T_camera:
  translation: [0.050000000000000003, 0.25, 0]
  quaternion_xyzw: [0.56098552679693103, -0.56098552679693092, 0.43045933457687935, -0.43045933457687935]
encoder_offset_rad: 0
