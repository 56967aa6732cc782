# Kalibr's aprilgrid as used for the EuRoC MAV camera calibration: 6 x 6 tag36h11 tags of 88 mm,
# gaps of 0.3 tag sizes. A Kalibr target file, read as it is.
target_type: 'aprilgrid'
tagCols: 6
tagRows: 6
tagSize: 0.088
tagSpacing: 0.3
