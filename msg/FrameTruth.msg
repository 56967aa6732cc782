# Simulator ground truth for one rendered frame. header.stamp: start of the exposure.
std_msgs/Header header
uint64 sequence
float64 joint_angle_rad       # the true joint angle at the middle of the exposure
float64 encoder_angle_rad     # what the encoder reported nearest that time (quantised, noisy)
int32[] laser_ids_on
