# The chessboard of ../shared/data/real/green_laser_desktop: 8 x 6 inner corners, 40 mm squares.
target_type: 'checkerboard'
targetCols: 8
targetRows: 6
colSpacingMeters: 0.040
rowSpacingMeters: 0.040
