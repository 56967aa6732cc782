# What the lasers physically emitted during one exposure (or, from laser_controller, what they are
# set to do). header.stamp: start of the exposure.
std_msgs/Header header
uint64 sequence          # the trigger sequence of the frame this state belongs to
int32[] laser_ids        # every laser of the projector
bool[] on                # on[i]: laser_ids[i] emitted
float32[] power_percent  # PWM power of each laser, 0..100
