# The simulator's AprilGrid for camera calibration at 1-2 m in water: 7 x 5 tag36h11 tags of
# 90 mm, gaps of 0.3 tag sizes (0.79 m x 0.56 m of tags; with its white margin 0.85 m x 0.61 m).
# A Kalibr target file, read as it is (config/scenes/calib_tank.yaml shows it).
target_type: 'aprilgrid'
tagFamily: 'tag36h11'
tagCols: 7
tagRows: 5
tagSize: 0.09
tagSpacing: 0.3
