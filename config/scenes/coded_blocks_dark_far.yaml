# Three grey blocks on a dark board about 1450 mm from the camera, in fresh water (issue 16's block
# scenes: albedos 0.3 to 0.9, 15 to 40 mm wide, standing 15 to 40 mm off the board).
# scanner_base coordinates, metres (docs/design.md, "The simulator"). The board faces the camera
# with the joint at 6 degrees, 1.45 times as far as the paper's (coded_white_block.yaml); each block
# stands on it with its long side vertical, its size [standing off the board, width, length].
# test_coded_projector (OwnBlocksOnBoards) sees them in four frames a twentieth of a degree apart.
medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]   # fresh, clear water
  backscatter: 0.02
ambient: [0.02, 0.03, 0.04]

objects:
  - {name: floor, type: plane, point: [0, 0, -1.2], normal: [0, 0, 1], albedo: [0.35, 0.33, 0.30]}
  - name: dark_board
    type: box
    center: [1.4801, 0.4069, -0.4060]
    size: [0.02, 1.07, 0.82]
    rpy_deg: [0, 0, 6]
    albedo: [0.12, 0.12, 0.12]
  - name: bright_block          # albedo 0.9, 20 mm wide, 15 mm off the board, 120 mm long
    type: box
    center: [1.4230, 0.7830, -0.4060]
    size: [0.015, 0.02, 0.12]
    rpy_deg: [0, 0, 6]
    albedo: [0.9, 0.9, 0.9]
  - name: grey_block          # albedo 0.3, 40 mm wide, 30 mm off the board, 140 mm long
    type: box
    center: [1.4239, 0.7027, -0.4060]
    size: [0.03, 0.04, 0.14]
    rpy_deg: [0, 0, 6]
    albedo: [0.3, 0.3, 0.3]
  - name: pale_block          # albedo 0.6, 15 mm wide, 40 mm off the board, 100 mm long
    type: box
    center: [1.4283, 0.6126, -0.4060]
    size: [0.04, 0.015, 0.1]
    rpy_deg: [0, 0, 6]
    albedo: [0.6, 0.6, 0.6]
