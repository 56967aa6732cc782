# Three grey blocks on a white board about 850 mm from the camera, in fresh water (issue 16's block
# scenes: albedos 0.1 to 0.9, 15 to 30 mm wide, standing 10 to 40 mm off the board).
# scanner_base coordinates, metres (docs/design.md, "The simulator"). The board faces the camera
# with the joint at 6 degrees, 0.85 times as far as the paper's (coded_white_block.yaml); each block
# stands on it with its long side vertical, its size [standing off the board, width, length].
# test_coded_projector (OwnBlocksOnBoards) sees them in four frames a twentieth of a degree apart.
medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]   # fresh, clear water
  backscatter: 0.02
ambient: [0.02, 0.03, 0.04]

objects:
  - {name: floor, type: plane, point: [0, 0, -1.2], normal: [0, 0, 1], albedo: [0.35, 0.33, 0.30]}
  - name: white_board
    type: box
    center: [0.8774, 0.3436, -0.2380]
    size: [0.02, 0.71, 0.53]
    rpy_deg: [0, 0, 6]
    albedo: [0.85, 0.85, 0.85]
  - name: dark_block          # albedo 0.1, 15 mm wide, 10 mm off the board, 100 mm long
    type: box
    center: [0.8604, 0.3619, -0.2380]
    size: [0.01, 0.015, 0.1]
    rpy_deg: [0, 0, 6]
    albedo: [0.1, 0.1, 0.1]
  - name: grey_block          # albedo 0.5, 25 mm wide, 25 mm off the board, 120 mm long
    type: box
    center: [0.8577, 0.3163, -0.2380]
    size: [0.025, 0.025, 0.12]
    rpy_deg: [0, 0, 6]
    albedo: [0.5, 0.5, 0.5]
  - name: bright_block          # albedo 0.9, 30 mm wide, 40 mm off the board, 100 mm long
    type: box
    center: [0.8560, 0.2609, -0.2380]
    size: [0.04, 0.03, 0.1]
    rpy_deg: [0, 0, 6]
    albedo: [0.9, 0.9, 0.9]
