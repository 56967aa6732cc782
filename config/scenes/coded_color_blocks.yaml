# The coded-projector paper's second test, in the simulator: red, green, blue, yellow and black
# blocks (140 x 20 x 20 mm each) side by side on a grey board about 1000 mm from the camera, in
# fresh water. The blocks' colours match laser colours: their own sheets come back bright, the
# others dim. Geometry as coded_white_block.yaml. scanner_base coordinates, metres.
medium:
  type: water
  attenuation_per_m: [0.45, 0.07, 0.05]   # fresh, clear water
  backscatter: 0.02
ambient: [0.02, 0.03, 0.04]

objects:
  - {name: floor, type: plane, point: [0, 0, -1.2], normal: [0, 0, 1], albedo: [0.35, 0.33, 0.30]}
  - name: grey_board
    type: box
    center: [1.0281, 0.3594, -0.28]
    size: [0.02, 0.60, 0.50]
    rpy_deg: [0, 0, 6]
    albedo: [0.45, 0.45, 0.45]
  - {name: red_block, type: box, center: [0.9998, 0.4369, -0.28], size: [0.02, 0.02, 0.14], rpy_deg: [0, 0, 6], albedo: [0.80, 0.08, 0.06]}
  - {name: green_block, type: box, center: [1.0029, 0.4071, -0.28], size: [0.02, 0.02, 0.14], rpy_deg: [0, 0, 6], albedo: [0.08, 0.70, 0.10]}
  - {name: blue_block, type: box, center: [1.0061, 0.3772, -0.28], size: [0.02, 0.02, 0.14], rpy_deg: [0, 0, 6], albedo: [0.06, 0.10, 0.75]}
  - {name: yellow_block, type: box, center: [1.0092, 0.3474, -0.28], size: [0.02, 0.02, 0.14], rpy_deg: [0, 0, 6], albedo: [0.80, 0.75, 0.08]}
  - {name: black_block, type: box, center: [1.0124, 0.3176, -0.28], size: [0.02, 0.02, 0.14], rpy_deg: [0, 0, 6], albedo: [0.03, 0.03, 0.03]}
