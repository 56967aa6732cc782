# The coded-projector paper's first test, in the simulator: a white block (140 x 20 x 20 mm) on a
# white board about 1000 mm from the camera, in fresh water. With the joint at 6 degrees the
# camera (scanner_rotor [0.05, 0.25, 0], tilted 15 degrees down) looks at the block's middle, the
# board facing it; the scene stands there so that a sweep from 0 (10.8 degrees in the rostest)
# carries all 54 sheets of the 9-degree fan across the block.
# scanner_base coordinates, metres (docs/design.md, "The simulator").
medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]   # fresh, clear water
  backscatter: 0.02
ambient: [0.02, 0.03, 0.04]

objects:
  - {name: floor, type: plane, point: [0, 0, -1.2], normal: [0, 0, 1], albedo: [0.35, 0.33, 0.30]}
  - name: white_board
    type: box
    center: [1.0281, 0.3594, -0.28]
    size: [0.02, 0.60, 0.50]
    rpy_deg: [0, 0, 6]
    albedo: [0.85, 0.85, 0.85]
  - name: white_block        # standing on the board, its long side vertical
    type: box
    center: [1.0061, 0.3772, -0.28]
    size: [0.02, 0.02, 0.14]
    rpy_deg: [0, 0, 6]
    albedo: [0.85, 0.85, 0.85]
