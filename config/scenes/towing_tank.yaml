# A towing tank for mobile mapping (issue 17): 13 m long, the scanner towed along x from 0 to 8 m
# at the water line (sim/trajectory.h, config/trajectories/towing_tank_linear.yaml), looking to
# its left (+y) at a wall 2 m away and the objects between. Heights follow the camera's view
# (tilted 15 degrees down, about +-11.5 degrees vertical in water): at horizontal range R it
# sees z from about -0.07 R to -0.47 R. Between x = 4.8 and 5.8 m the wall opens onto a side basin
# whose floor and far wall lie beyond the lasers' reach: a stretch with nothing to overlap.
# The scene's frame is odom (x along the tank, z up), metres; the schema is in docs/design.md,
# "The simulator".

medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]   # fresh, clear water
  backscatter: 0.02
ambient: [0.02, 0.03, 0.04]

objects:
  # The tank: its floor 1.2 m below the water line (a slab, so that the side basin has none),
  # the scanned wall in two parts either side of the opening, the far side and the ends.
  - {name: floor, type: box, center: [4.5, -0.5, -1.25], size: [13.0, 5.0, 0.1], albedo: [0.35, 0.33, 0.30]}
  - {name: wall_left_a, type: box, center: [1.4, 2.05, -0.6], size: [6.8, 0.1, 1.4], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_left_b, type: box, center: [8.4, 2.05, -0.6], size: [5.2, 0.1, 1.4], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_right, type: plane, point: [0, -3.0, 0], normal: [0, 1, 0], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_start, type: plane, point: [-2.0, 0, 0], normal: [1, 0, 0], albedo: [0.55, 0.6, 0.65]}
  - {name: wall_end, type: plane, point: [11.0, 0, 0], normal: [-1, 0, 0], albedo: [0.55, 0.6, 0.65]}

  # Along the path, 1 to 2 m to the left.
  - name: pipe               # a pipe lying along the tank, 1.5 m out
    type: cylinder
    center: [1.75, 1.5, -0.55]
    axis: [1, 0, 0]
    radius: 0.08
    length: 2.5
    albedo: [0.7, 0.45, 0.2]
  - name: crate              # 1.2 m out
    type: box
    center: [3.6, 1.2, -0.35]
    size: [0.5, 0.3, 0.3]
    rpy_deg: [0, 0, 25]
    albedo: [0.6, 0.6, 0.55]
  - name: ball               # against the wall
    type: sphere
    center: [6.6, 1.75, -0.6]
    radius: 0.2
    albedo: [0.8, 0.25, 0.2]
  - name: timber             # a beam leaning on the wall
    type: box
    center: [8.6, 1.8, -0.6]
    size: [1.2, 0.12, 0.12]
    rpy_deg: [0, 20, 0]
    albedo: [0.5, 0.38, 0.25]
