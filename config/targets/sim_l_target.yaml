# The simulator's L target for the laser planes: two AprilGrids of 6 x 4 tag36h11 tags of 80 mm
# (gaps 0.3 tag sizes) folded at 90 degrees, so that one laser line crosses two planes.
# Target frame: board 0 (the wall) is its x-y plane, printed face towards +z, tags from y = 0 up;
# board 1 (the floor) lies along the wall's bottom edge (y = -0.024, its white margin) and
# reaches towards +z, printed face up (+y). Board 1's x runs along -x, so both boards' tags share
# x from 0 to 0.6 m. ids 0-23 on the wall, 24-47 on the floor.
target_type: 'apriltag_l_target'
tagFamily: 'tag36h11'
boards:
  - {tagCols: 6, tagRows: 4, tagSize: 0.08, tagSpacing: 0.3, firstTagId: 0,
     translation: [0, 0, 0], rpy_deg: [0, 0, 0]}
  - {tagCols: 6, tagRows: 4, tagSize: 0.08, tagSpacing: 0.3, firstTagId: 24,
     translation: [0.6, -0.024, 0.024], rpy_deg: [90, 0, 180]}
