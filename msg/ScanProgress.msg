# How far the 360-degree scan has come; published by the accumulator as frames are added.
std_msgs/Header header   # stamp: the newest frame's exposure; frame_id: the cloud's frame
float64 fraction         # of the requested revolutions, 0..1 (0 when it turns for ever)
float64 turned_rad       # joint angle turned since the first frame
uint64 points            # in the accumulated cloud
uint64 frames            # frames accumulated
uint64 dropped_frames    # frames that could not be placed (no encoder angle, no tf, bad data)
bool complete            # the requested revolutions are done
