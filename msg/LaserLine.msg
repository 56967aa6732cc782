# The sub-pixel centres of the laser line(s) that one laser made in one camera frame.
# header.stamp: the start of the exposure (from the matching trigger event; the image's own stamp
# when no trigger is known). header.frame_id: the camera's optical frame.
std_msgs/Header header
uint64 sequence          # the trigger sequence of the frame (0 when unknown)
float64 exposure_s       # exposure length from the trigger event, s (0 when unknown)
int32 laser_id           # the laser that made the lines; -1 when unknown, or when line_laser_ids
                         # gives it per line
uint32 image_width
uint32 image_height
# Per centre point, all of the same length. u, v: pixels, OpenCV convention ((0, 0) is the
# centre of the top-left pixel). strength: -(second derivative across the line), 8-bit grey
# levels per px^2. width: the line's Gaussian sigma across it, px. line_index: which linked
# polyline of this frame the point belongs to (points of one polyline are consecutive, in order).
float32[] u
float32[] v
float32[] strength
float32[] width
uint32[] line_index
# The coded projector, whose sheets all fire in one frame: the laser (sheet) id of each polyline,
# indexed by line_index; -1 for a line that was not decoded. Empty: every line is laser_id's.
int32[] line_laser_ids
