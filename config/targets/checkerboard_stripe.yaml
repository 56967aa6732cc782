# The checkerboard of ../shared/data/real/stripe_on_checkerboard: 11 x 7 inner corners, squares
# 21.167 mm wide (along the 11) and 21.125 mm high. Kalibr's checkerboard format.
target_type: 'checkerboard'
targetCols: 11
targetRows: 7
colSpacingMeters: 0.021167
rowSpacingMeters: 0.021125
