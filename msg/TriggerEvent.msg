# One camera trigger pulse. header.stamp is the start of the exposure in ROS time (not when the
# frame was received); header.seq is not used, `sequence` is.
std_msgs/Header header
uint64 sequence          # counts pulses from 0 since the trigger started
float64 exposure_s       # exposure length, seconds
int32[] laser_ids        # the lasers the schedule fires during this exposure; empty: all off
