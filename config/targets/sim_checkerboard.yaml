# The simulator's checkerboard: 9 x 6 inner corners of 70 mm squares (10 x 7 squares, 0.70 m x
# 0.49 m, and a white margin of one square). Kalibr's checkerboard format.
target_type: 'checkerboard'
targetCols: 9
targetRows: 6
colSpacingMeters: 0.070
rowSpacingMeters: 0.070
