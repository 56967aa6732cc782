# The scan is over (latched on scan_end, include/scanner/ros/scan_end.h): the accumulator says so
# once the cloud is saved; any node of the scan says so when it cannot go on. Nodes started with
# exit_when_done then stop on their own, leaving their device safe first.
std_msgs/Header header   # stamp: when it was said (ROS time)
bool complete            # the requested revolutions were all scanned
string node              # the node that ended it
string reason            # why, for the log: the scan's summary, or what went wrong and the fix
