# Towing-tank test scene in turbid water: the objects of tank_clear.yaml (keep them in step;
# test_scene checks that they match) in silty water, the hard case for line extraction: strong
# attenuation in every channel (the far targets are barely lit), heavy backscatter and little
# ambient light.
# scanner_base coordinates (z up along the joint axis), metres; the schema is in docs/design.md,
# "The simulator".

medium:
  type: water
  attenuation_per_m: [1.00, 0.60, 0.80]   # Lambert-Beer beta for R, G, B, 1/m
  backscatter: 0.30
ambient: [0.005, 0.008, 0.008]

objects:
  # The tank: floor and four walls, facing inward.
  - {name: floor, type: plane, point: [0, 0, -1.2], normal: [0, 0, 1], albedo: [0.35, 0.33, 0.30]}
  - {name: wall_xp, type: plane, point: [4.5, 0, 0], normal: [-1, 0, 0], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_xn, type: plane, point: [-4.5, 0, 0], normal: [1, 0, 0], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_yp, type: plane, point: [0, 4.0, 0], normal: [0, -1, 0], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_yn, type: plane, point: [0, -4.0, 0], normal: [0, 1, 0], albedo: [0.55, 0.6, 0.65]}

  # About 1 m range (visible heights -0.07 .. -0.47 m).
  - name: red_block          # azimuth 0 deg
    type: box
    center: [1.0, 0.0, -0.27]
    size: [0.12, 0.20, 0.10]
    rpy_deg: [0, 0, 20]
    albedo: [0.85, 0.12, 0.10]
  - name: white_sphere       # azimuth 90 deg
    type: sphere
    center: [0.0, 1.0, -0.27]
    radius: 0.10
    albedo: [0.85, 0.85, 0.85]
  - name: yellow_post        # azimuth 200 deg, vertical
    type: cylinder
    center: [-0.940, -0.342, -0.27]
    axis: [0, 0, 1]
    radius: 0.05
    length: 0.35
    albedo: [0.85, 0.75, 0.15]
  - name: blue_step          # azimuth 320 deg
    type: box
    center: [0.766, -0.643, -0.30]
    size: [0.16, 0.16, 0.08]
    rpy_deg: [0, 0, -40]
    albedo: [0.15, 0.30, 0.80]

  # About 2 m range (visible heights -0.14 .. -0.94 m).
  - name: orange_sphere      # azimuth 40 deg
    type: sphere
    center: [1.532, 1.286, -0.55]
    radius: 0.15
    albedo: [0.90, 0.50, 0.15]
  - name: grey_pipe          # azimuth 135 deg, horizontal and across the line of sight
    type: cylinder
    center: [-1.414, 1.414, -0.60]
    axis: [1, 1, 0]
    radius: 0.08
    length: 0.60
    albedo: [0.55, 0.55, 0.55]
  - name: green_block        # azimuth 240 deg
    type: box
    center: [-1.0, -1.732, -0.55]
    size: [0.30, 0.20, 0.25]
    rpy_deg: [0, 0, 15]
    albedo: [0.20, 0.75, 0.25]
  - name: purple_plate       # azimuth 345 deg, thin, facing the scanner and tilted back
    type: box
    center: [1.932, -0.518, -0.50]
    size: [0.03, 0.30, 0.20]
    rpy_deg: [0, 20, -15]
    albedo: [0.60, 0.25, 0.70]
  - name: amphora            # azimuth 295 deg, 2.6 m, standing on the floor, 0.4 m tall
    type: mesh
    file: models/amphora.ply # millimetres
    scale: 0.001
    translation: [1.099, -2.356, -1.2]
    rpy_deg: [0, 0, 0]
    albedo: [0.70, 0.40, 0.25]

  # About 3.5 m range (visible heights -0.25 .. -1.2 m, down to the floor).
  - name: ivory_column       # azimuth 60 deg, standing on the floor
    type: cylinder
    center: [1.750, 3.031, -0.90]
    axis: [0, 0, 1]
    radius: 0.12
    length: 0.60
    albedo: [0.90, 0.85, 0.70]
  - name: dark_sphere        # azimuth 120 deg, resting on the floor, a weak target
    type: sphere
    center: [-1.750, 3.031, -1.0]
    radius: 0.20
    albedo: [0.06, 0.06, 0.07]
  - name: magenta_buoy       # azimuth 180 deg
    type: sphere
    center: [-3.5, 0.0, -0.80]
    radius: 0.25
    albedo: [0.85, 0.20, 0.60]
  - name: cyan_crate         # azimuth 270 deg, on the floor
    type: box
    center: [0.0, -3.5, -1.0]
    size: [0.50, 0.40, 0.40]
    rpy_deg: [0, 0, 10]
    albedo: [0.20, 0.70, 0.75]
