# Two blocks of issue 16 standing on the white board of the coded-projector setup
# (coded_white_block.yaml), about 1000 mm from the camera in fresh water: a grey block (albedo
# 0.45; 100 mm long, 30 mm wide, standing 15 mm off the board) and an orange one (120 x 25 mm,
# standing 18 mm off it), both with their long side vertical. A sweep from 0 to 10.8 degrees
# carries the whole pattern over both. Their depth steps move a sheet's line in the image by
# about whole sheet spacings, so that a line on a block links on to another sheet's on the board.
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
  - name: grey_block         # 45 mm left of the board's centre (its local y)
    type: box
    center: [1.0060, 0.4023, -0.28]
    size: [0.015, 0.03, 0.10]
    rpy_deg: [0, 0, 6]
    albedo: [0.45, 0.45, 0.45]
  - name: orange_block       # 10 mm right of it
    type: box
    center: [1.0102, 0.3475, -0.28]
    size: [0.018, 0.025, 0.12]
    rpy_deg: [0, 0, 6]
    albedo: [0.85, 0.45, 0.08]
