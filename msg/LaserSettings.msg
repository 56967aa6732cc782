# What laser_controller has set the lasers to do (latched; republished on every change and at 1 Hz).
# The LaserState topic, by contrast, says what the lasers emitted in one exposure.
std_msgs/Header header
bool enabled               # the controller wants the lasers armed
bool armed                 # the device reports them armed (false after a fault until re-armed)
string fault               # the last fault the device reported ("" when none)
int32[] laser_ids          # every laser wired to an output, in id order
float32[] power_percent    # per laser_ids entry, PWM 0..100: its output's (lasers on one output share it)
uint32 schedule_steps      # the schedule repeats every this many trigger pulses
uint32[] schedule_step     # with schedule_laser_ids: laser schedule_laser_ids[i] fires in step
int32[] schedule_laser_ids #   schedule_step[i]; a step with no entry is a frame with every laser off
